"""Battery wear: the share of the cells' life a run uses, from cycle ageing and calendar ageing.

Cycle ageing (Miner's rule over rainflow cycles). The state-of-charge trace of a run is split into cycles
by rainflow counting (ASTM E1049-85, section 5.4.4, by the ``rainflow`` package: a tested counter, not one
of our own); each full cycle counts 1, each residual half cycle 0.5, and its depth ``d`` is its SOC range
(SOC is stored energy over capacity, so a depth of 1 is the whole capacity in and out). A cycle of depth
``d`` uses the share ``f / N(d)`` of the cycle life, where

* ``N(d) = N_ref d^-k`` (``cycles_to_end_of_life``) is the Woehler curve of the cells: ``N_ref`` full
  cycles (``d = 1``) to the end of life at the reference C-rate, and the exponent ``k`` says how much
  gentler shallow cycles are per stored kWh (``k = 1``: every kWh moved wears the same, ``k > 1``: shallow
  cycles wear less per kWh);
* ``f = 1 + s max(C - C_ref, 0)`` (``c_rate_factor``) is the C-rate factor: at rates above the reference
  one every cycle wears more (the cell heats, the electrodes are loaded unevenly), linearly in the excess
  rate, which is as much as two figures of the cell's public data can fix (``cases/SOURCES.md#battery-ageing``).
  The C-rate ``C`` is the rate of change of SOC per hour (stored power over the capacity); a cycle's ``f``
  is the mean of ``f`` over the samples between its two reversals, weighted by the SOC each moves.

The run's cycle wear is the sum over its cycles. Equivalent full cycles are the stored energy moved in and
out over twice the capacity (the SOC trace's total variation over 2, which is also the sum of the rainflow
cycles' counts times depths); the throughput is that energy in kWh.

Calendar ageing: standing or working, the cells reach their end of life after ``calendar_life_s``, linearly
in time (the LTO anode forms no growing surface film, so the square-root-of-time fade of graphite cells is
not assumed). Cycle and calendar wear add up (linear superposition, the usual first model of the two), so
the life in years at ``n`` runs a year whose cycle wear is ``w`` each is ``1 / (n w + 1 / L_cal)``.

Temperature is not modelled: the figures are those of the datasheets at 25 degC.

``wear_rate_proxy_per_s`` is a convex, differentiable stand-in for the optimisers (a rate per second of the
stored power), which the rainflow figure of a run checks.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
import rainflow

from sim import xp_numba as xp
from sim.backend import equation
from sim.units import S_PER_H, S_PER_YEAR

SMOOTH_PER_H = 1e-3                  # the proxy's default smoothing of |C| and of the excess rate [1/h]: 0.001 C


def cycles_to_end_of_life(dod, p):
    """``N(d) = N_ref d^-k``: cycles of depth ``dod`` [-] (0 < d <= 1) the cells take to their end of life
    at the reference C-rate. ``p``: ``sim.cases.params.BatteryAgeingParams``. Works on arrays."""
    return p.cycles_to_eol * np.power(dod, -p.dod_exponent)


def c_rate_factor(c_per_h, p):
    """``1 + s max(|C| - C_ref, 0)``: how many times a cycle at the C-rate ``c_per_h`` [1/h] wears the cells
    as one at the reference rate. Works on arrays."""
    return 1.0 + p.c_rate_slope_h * np.maximum(np.abs(c_per_h) - p.c_rate_ref_per_h, 0.0)


class Cycles(NamedTuple):
    """Rainflow cycles of a SOC trace (ASTM E1049-85): depth [-], count (1 or 0.5), and the trace indices of
    the two reversals that bound each."""
    depth: np.ndarray
    count: np.ndarray
    start: np.ndarray
    end: np.ndarray


def rainflow_cycles(soc) -> Cycles:
    """The rainflow cycles of the SOC trace ``soc`` [-] (``rainflow.extract_cycles``). Only the reversals
    matter to the count, so the trace is thinned to them first (the package walks the trace in Python)."""
    soc = np.asarray(soc, dtype=float)
    keep = _reversal_indices(soc)
    out = list(rainflow.extract_cycles(soc[keep])) if keep.size > 1 else []
    if not out:
        return Cycles(np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
    rng, _, count, i0, i1 = (np.asarray(c) for c in zip(*out, strict=True))
    return Cycles(rng.astype(float), count.astype(float), keep[i0.astype(np.int64)], keep[i1.astype(np.int64)])


def _reversal_indices(x):
    """Indices of the first and last sample and of every sample where the trace turns (the last sample of
    each flat stretch at a turn, as ``rainflow.reversals`` takes it), in order."""
    if x.size < 2:
        return np.arange(x.size)
    change = np.flatnonzero(np.diff(x) != 0.0)          # steps that move: from change[j] to change[j] + 1
    if change.size == 0:
        return np.array([0, x.size - 1])
    step = np.sign(np.diff(x)[change])
    turns = change[1:][step[1:] != step[:-1]]           # the sample a turning step starts from
    return np.unique(np.concatenate(([0], turns, [x.size - 1])))


class CycleWear(NamedTuple):
    """What the cycles of a run did to the cells."""
    wear_share: float              # share of the cycle life used [-] (Miner's sum)
    equivalent_full_cycles: float  # stored energy moved in and out over twice the capacity [-]
    max_depth: float               # the deepest rainflow cycle [-]
    cycles: float                  # rainflow cycles counted (half cycles as 0.5)


def cycle_wear(t_s, soc, p) -> CycleWear:
    """The cycle wear of a SOC trace ``soc`` [-] sampled at the times ``t_s`` [s] (module docstring)."""
    t_s, soc = np.asarray(t_s, dtype=float), np.asarray(soc, dtype=float)
    if soc.size < 2:
        return CycleWear(0.0, 0.0, 0.0, 0.0)
    moved = np.abs(np.diff(soc))                                      # SOC each step moves
    rate = moved / np.maximum(np.diff(t_s), 1e-9) * S_PER_H           # C-rate of each step [1/h]
    weighted = np.concatenate(([0.0], np.cumsum(moved * c_rate_factor(rate, p))))
    total = np.concatenate(([0.0], np.cumsum(moved)))
    cyc = rainflow_cycles(soc)
    if cyc.depth.size == 0:
        return CycleWear(0.0, float(total[-1]) / 2.0, 0.0, 0.0)
    span = total[cyc.end] - total[cyc.start]
    factor = np.where(span > 0.0, (weighted[cyc.end] - weighted[cyc.start]) / np.where(span > 0.0, span, 1.0), 1.0)
    deep = cyc.depth > 0.0
    share = float(np.sum(cyc.count[deep] * factor[deep] / cycles_to_end_of_life(cyc.depth[deep], p)))
    return CycleWear(share, float(total[-1]) / 2.0, float(np.max(cyc.depth)), float(np.sum(cyc.count)))


def calendar_wear_share(duration_s, p):
    """The share of the calendar life that ``duration_s`` [s] uses [-]."""
    return duration_s / p.calendar_life_s


def life_years(cycle_share_per_run, runs_per_year, p):
    """The cells' life [years] at ``runs_per_year`` runs a year, each using ``cycle_share_per_run`` of the
    cycle life, with calendar ageing all year: ``1 / (n w + 1 / L_cal)``."""
    per_year = runs_per_year * cycle_share_per_run + calendar_wear_share(S_PER_YEAR, p)
    return 1.0 / per_year


@equation
def wear_rate_proxy_per_s(p_stored_W, capacity_J, p, smooth_per_h):
    """A convex, differentiable stand-in for the cycle wear [share of the life per second] at the stored power
    ``p_stored_W`` [W] (either sign) of a battery of ``capacity_J`` [J]: the wear of the energy moved at
    depth 1, ``|C| / (2 N_ref) (1 + s max(|C| - C_ref, 0))`` per hour, with ``|C|`` and the max smoothed
    over ``smooth_per_h`` [1/h] (``sqrt(x^2 + e^2) - e``: below ``|C|`` by at most ``e``; ``SMOOTH_PER_H``
    where nothing needs it smoother, a gradient solver a larger one, its curvature at 0 being ``1 / e``). Per stored kWh it is the rainflow figure of full cycles; shallower cycles wear
    less than it by ``d^(k-1)`` (``k`` > 1), which an optimiser using it does not see (the rainflow count
    of its replay does). Convex: both factors are convex, non-negative and non-decreasing in ``|C|``.

    Examples
    --------
    An hour at 1 C moves the capacity once, half a full cycle: 1 / (2 x 20 000) = 2.5e-5 of the life (less
    the smoothing's 0.1 %); at 5 C, five times that and the C-rate factor 1 + 0.16 x 4 = 1.64: 2.05e-4.

    >>> p = P(cycles_to_eol=20000.0, c_rate_ref_per_h=1.0, c_rate_slope_h=0.16)
    >>> c_J = 3.6e9                                               # a 1000 kWh battery
    >>> round(wear_rate_proxy_per_s(c_J / 3600.0, c_J, p, SMOOTH_PER_H) * 3600.0, 7), round(wear_rate_proxy_per_s(-5 * c_J / 3600.0, c_J, p, SMOOTH_PER_H) * 3600.0, 6)
    (2.5e-05, 0.000205)
    """
    c = p_stored_W / capacity_J * S_PER_H
    c_abs = xp.sqrt(c * c + smooth_per_h * smooth_per_h) - smooth_per_h
    x = c_abs - p.c_rate_ref_per_h
    excess = 0.5 * (x + xp.sqrt(x * x + smooth_per_h * smooth_per_h))
    return c_abs / (2.0 * p.cycles_to_eol * S_PER_H) * (1.0 + p.c_rate_slope_h * excess)
