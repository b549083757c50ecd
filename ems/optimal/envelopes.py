"""A valid lower estimate of the generator set's fuel against its DC output, for the lower bound
(``ems.optimal.bound``).

``fuel_dc_curve`` gives, on a grid of DC powers ``P``, a value at or below the least steady fuel rate with
which the generator set delivers ``P`` at ANY engine speed in [idle, top] (not only on the operating line,
so that the bound does not depend on how the engine controller moves the speed):

    F(P) = min over omega of fuel(omega, T(omega, P)),

``T`` the generator torque for the output ``P / eta_rect`` at ``omega`` (eqs. 29-31 inverted,
``sim.components.generator.torque_for_power_Nm``) and ``fuel`` the engine's map (Fig. 10, bilinear).
Nothing is sampled without a proof that the samples bound the curve from below between them
(``fuel_dc_curve``). ``lines`` turns the samples into the lines of their lower convex envelope, which are
below F everywhere on [0, P_max].

Results are keyed by value (the engine's and the generator's parameters, the plant step) in a bounded
cache: the curve takes about a second to build and every bound of a comparison needs it.
"""
from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import numpy as np

from ems.optimal.casadi_plant import lower_convex_hull
from sim import xp_numpy
from sim.backend import on
from sim.components import engine as eng_eq
from sim.components import generator as gen_eq

SPEEDS = 1201    # speed grid of the minimum over speeds (with the map's own speeds added)
POWERS = 4001    # DC power grid
LINES = 48       # lines kept of the envelope


class FuelLines(NamedTuple):
    """``fuel >= a_j + c_j P_dc`` for every DC power in [0, p_max] of a running generator set."""
    a: np.ndarray          # [kg/s]
    c: np.ndarray          # [kg/J]
    p_max_W: float         # the largest steady DC power at any speed within the full-load torque
    idle_kgps: float       # the estimate at zero output (the least no-load fuel over speeds)


def max_torque_from_Nm(eng, omega, delta):
    """An upper estimate of the largest full-load torque (eq. 2) at any speed from ``omega - delta`` up to the
    top of ``omega`` [N m]. Eq. 2 limits the torque at the step's START speed; an engine that gained speed in
    the step started at most ``delta`` slower (its torque, hence its speed gain, is within the full-load
    torque), one that lost speed started faster.

    Eq. 2 is ``min(L(omega), P_cap / omega)``, ``L`` the map's curve (piecewise linear with its kinks at the
    map's speeds) and the cap falling with speed. On a cell of a grid that holds the map's speeds, ``L`` is
    linear, so at most the larger of its ends, and the cap at most its value at the cell's left end: the
    least of the two bounds eq. 2 on the cell. The estimate for ``omega_i`` is the largest such bound over
    the cells from the one holding ``omega_i - delta`` up."""
    lo, hi = max(float(omega[0]) - delta, 0.0), float(omega[-1])
    w_map = eng.maxtrq_speed_radps
    fine = np.union1d(np.linspace(lo, hi, 8 * len(omega)), w_map[(w_map > lo) & (w_map < hi)])
    curve = np.interp(fine, w_map, eng.maxtrq_Nm)                 # L: eq. 2's interp1 (clamped at the ends)
    cap = eng.full_load_power_cap_W / np.maximum(fine, 1.0)      # eq. 2's cap (its floor at 1 rad/s)
    eq2 = on(eng_eq.max_torque_Nm, xp_numpy)(fine, eng)
    if not np.allclose(np.minimum(curve, cap), eq2, rtol=1e-12, atol=0.0):
        raise ValueError("max_torque_from_Nm no longer mirrors eq. 2 (sim.components.engine.max_torque_Nm)")
    cell = np.minimum(np.maximum(curve[:-1], curve[1:]), cap[:-1])   # eq. 2 on [fine[k], fine[k+1]] is below
    above = np.maximum.accumulate(cell[::-1])[::-1]                  # max over cells k and up
    k = np.clip(np.searchsorted(fine, omega - delta, side="right") - 1, 0, len(cell) - 1)
    return above[k]


def generator_floors(gen, w_lo, w_hi):
    """``(A, B, C)`` with ``A + B |M| + C M^2`` at most the generator's loss at every speed in
    ``[w_lo, w_hi]`` (arrays) and every torque (``sim.components.generator.loss_coefficients``, term by term):
    the friction and windage and the iron loss's speed factor rise with speed (taken at ``w_lo``); the flux
    falls with speed and is at most 1 (taken at ``w_hi`` in ``A``; ``1 / phi^2 >= 1`` in ``C``); ``B`` does
    not depend on speed. Equal to the equation's coefficients where ``w_lo == w_hi`` and the flux is the
    rated one (checked, so that a change of the equation cannot pass unseen)."""
    coeff = on(gen_eq.loss_coefficients, xp_numpy)
    phi_hi = on(gen_eq.flux_pu, xp_numpy)(w_hi, gen)
    field_n = 1.0 + 2.0 * gen.reactance_pu * gen.rated_sin_phi + gen.reactance_pu ** 2
    ex = gen.excitation_loss_W / field_n
    m_n = gen.rated_torque_Nm
    wl = w_lo / gen.rated_speed_radps
    a = gen.noload_loss_W * wl + gen.iron_loss_W * phi_hi ** 2 * wl ** gen.iron_speed_exponent + ex * phi_hi ** 2
    b = ex * 2.0 * gen.reactance_pu * gen.rated_sin_phi / m_n
    c = (gen.joule_loss_W + ex * gen.reactance_pu ** 2) / m_n ** 2
    probe = np.asarray(w_lo, dtype=float)
    rated = on(gen_eq.flux_pu, xp_numpy)(probe, gen) >= 1.0
    a_eq, b_eq, c_eq = coeff(probe, gen)
    a_fl = gen.noload_loss_W * wl + gen.iron_loss_W * wl ** gen.iron_speed_exponent + ex
    if not (np.allclose(a_fl[rated], np.broadcast_to(a_eq, probe.shape)[rated], rtol=1e-12)
            and np.allclose(b, b_eq, rtol=1e-12) and np.allclose(c, np.broadcast_to(c_eq, probe.shape)[rated], rtol=1e-12)):
        raise ValueError("generator_floors no longer mirrors sim.components.generator.loss_coefficients")
    return a, b, c


def _below_idle_is_no_better(gen, w_idle):
    """Below idle speed (the map clamped at its lowest speed) the generator's torque for an output is at least
    its torque at idle: with the rated flux there, ``T' = (A' - T) / (omega - B - 2 C T)`` with the
    denominator positive on the root taken, and ``T >= A / omega >= A'`` when ``E_0 >= (k - 1) P_fe w^k``
    (``E_0`` the no-load field loss, ``w = omega / omega_n``; the terms of ``A / omega - A'``), which holds
    below idle if it holds at idle."""
    field_n = 1.0 + 2.0 * gen.reactance_pu * gen.rated_sin_phi + gen.reactance_pu ** 2
    w = w_idle / gen.rated_speed_radps
    flux_ok = float(on(gen_eq.flux_pu, xp_numpy)(w_idle, gen)) >= 1.0
    return flux_ok and gen.excitation_loss_W / field_n >= (gen.iron_speed_exponent - 1.0) * gen.iron_loss_W * w ** (
        gen.iron_speed_exponent) - 1e-12


def fuel_dc_curve(eng, gen, dt_s, speeds=SPEEDS, powers=POWERS):
    """``(P_dc [W] grid, lower estimate of F [kg/s] at each)``, valid between the grid points as a staircase.

    Proof. (1) Between two grid speeds ``omega_i < omega_{i+1}`` the generator's loss is at least
    ``A + B |T| + C T^2`` with the segment's floors (``generator_floors``), so its torque for the output
    ``P_ac >= 0`` (``T omega = P_ac + loss``, ``T > 0``) satisfies ``C T^2 - (omega_{i+1} - B) T + P_ac + A
    <= 0`` (``omega <= omega_{i+1}``): it is at least ``T_lo``, the smaller root of that quadratic, and no
    torque delivers ``P_ac`` on the segment if the quadratic has no root. (For eq. 29, the PMSG, ``T_lo`` is
    the torque at ``omega_{i+1}`` with the no-load loss taken at ``omega_i``; the torque of eq. 29 falls with
    speed, but that of a wound-field alternator, whose iron loss rises faster than speed, may rise at low
    output, so the proof no longer rests on it.) The fuel rises with torque (every cell of the map has a
    positive torque slope; checked) so the fuel on the segment is at least ``fuel(omega, T_lo)``, which is
    linear in ``omega`` within a cell of the bilinear map: its least value on the segment is at one of its
    ends, because the map's own speeds are grid speeds. (2) A segment can hold a step only if ``T_lo`` is
    within the full-load torque reachable at its lower end (``max_torque_from_Nm``, an upper estimate of
    eq. 2 over every start speed the step may have had, the rated-power cap included), so the others are
    left out. (3) F rises with P (``T_lo`` rises with P, and fewer segments are feasible), so on
    ``[P_k, P_{k+1}]`` it is at least its value at ``P_k``: the grid values, each taken as the least of
    itself and its left neighbour, are the corners of a staircase below F, and the convex envelope of the
    corners is below the staircase. A speed below idle is no better: the map is clamped at its lowest speed
    and the torque there is at least the torque at idle (``_below_idle_is_no_better``; checked)."""
    w_map = eng.fuel_speed_radps
    if np.any(np.diff(eng.fuel_rate_kgps, axis=1) <= 0.0):
        raise ValueError("the engine's fuel map does not rise with torque everywhere: the bound's "
                         "estimate of the generator set needs it to")
    if not _below_idle_is_no_better(gen, eng.idle_speed_radps):
        raise ValueError("the generator's torque below idle speed may be below its torque at idle: the bound's "
                         "estimate of the generator set needs it not to be")
    omega = np.union1d(np.linspace(eng.idle_speed_radps, eng.max_speed_radps, speeds),
                       w_map[(w_map > eng.idle_speed_radps) & (w_map < eng.max_speed_radps)])
    delta = float(np.max(eng.maxtrq_Nm)) * dt_s / (2.0 * eng.inertia_kgm2)
    m_reach = max_torque_from_Nm(eng, omega[:-1], delta)
    a_lo, b_lo, c_lo = generator_floors(gen, omega[:-1], omega[1:])
    lin = omega[1:] - b_lo
    fuel = on(eng_eq.fuel_rate_kgps, xp_numpy)
    p_top = float(np.max(on(gen_eq.rectifier_dc_power_W, xp_numpy)(
        on(gen_eq.electric_power_W, xp_numpy)(omega, on(eng_eq.max_torque_Nm, xp_numpy)(omega, eng), gen), gen)))
    p = np.linspace(0.0, p_top, powers)
    low = np.full(powers, np.inf)
    for k in range(0, powers, 250):
        pk = p[k:k + 250, None]
        q = on(gen_eq.rectifier_ac_power_W, xp_numpy)(pk, gen) + a_lo[None, :]
        disc = lin[None, :] ** 2 - 4.0 * c_lo * q
        t_lo = 2.0 * q / (lin[None, :] + np.sqrt(np.maximum(disc, 0.0)))      # the segment's least torque
        seg = np.minimum(fuel(omega[None, :-1], t_lo, 1.0, eng), fuel(omega[None, 1:], t_lo, 1.0, eng))
        seg = np.where((disc >= 0.0) & (t_lo <= m_reach[None, :]), seg, np.inf)
        low[k:k + 250] = seg.min(axis=1)
    ok = np.isfinite(low)
    p, low = p[ok], low[ok]
    return p, np.minimum(low, np.concatenate([low[:1], low[:-1]]))


def lines(x, y, n_lines=LINES):
    """``(a, c)``: lines of the lower convex envelope of the points (a subset of its segments: still below)."""
    keep = lower_convex_hull(x, y)
    xv, yv = x[keep], y[keep]
    slopes = np.diff(yv) / np.diff(xv)
    pick = np.unique(np.round(np.linspace(0, len(slopes) - 1, min(n_lines, len(slopes)))).astype(int))
    return (yv[:-1] - slopes * xv[:-1])[pick], slopes[pick]


def fuel_lines(vehicle, dt_s: float) -> FuelLines:
    """The fuel estimate of ``vehicle``'s generator set for a plant step of ``dt_s`` [s], as lines."""
    return _fuel_lines(_Key(vehicle.engine), _Key(vehicle.generator), float(dt_s))


@lru_cache(maxsize=16)
def _fuel_lines(eng_k, gen_k, dt_s):
    p, f = fuel_dc_curve(eng_k.params, gen_k.params, dt_s)
    a, c = lines(p, f)
    return FuelLines(a, c, float(p[-1]), float(f[0]))


class _Key:
    """A parameter NamedTuple hashed by value (arrays by their bytes), for the cache."""

    def __init__(self, params):
        self.params = params
        self._items = tuple((k, v.tobytes() if isinstance(v, np.ndarray) else v) for k, v in params._asdict().items())
        self._h = hash(self._items)

    def __hash__(self):
        return self._h

    def __eq__(self, other):
        return isinstance(other, _Key) and self._items == other._items
