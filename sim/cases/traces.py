"""A measured-looking speed trace made from a simulated run: the run's speed, grade, hauled mass and curve
radius sampled every second, with the imperfections a measured shift has.

No measured trace of a whole shift ships with the project (``cases/duties/trace_example.csv`` is ten synthetic
minutes), so the optimisers and controllers are tested on one made from a duty's run (``trace_from_run``):

* **noise** on the speed while moving: a bounded random walk (at most ``noise_kmh`` away from the run's
  speed, at most a tenth of it per sample), as a measured cruise wanders; zero exactly at a standstill, as a
  speed sensor reads it; never negative;
* **pauses**: standing still longer than the duty did, ``(after_s, duration_s)`` inserted at the first
  standstill at or after ``after_s`` of the run, the later samples shifted (a wait for a signal, a late
  shunter);
* **mass changes**: the hauled mass of the run at each sample (the duty's couplings and uncouplings), in the
  trace's convention (wagons only, ``mass_t``), scaled per movement by a random factor within
  ``mass_spread`` (a measured train's mass is known to a few per cent).

The grade is the run's effective grade in the direction of travel; the curve radius is the run's at the last
logged step at or before each sample (a radius is not interpolated). ``write_trace`` writes the CSV that
``sim.cases.duties.load_duty`` reads (header ``time_s,speed_kmh,grade_permille,mass_t,curve_radius_m``).
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from sim.units import KMH_PER_MPS


def sampled(result, every_s: float = 1.0):
    """The run's (time [s], speed [km/h], grade [per mille], hauled mass [t], curve radius [m]) every ``every_s``
    from 0 to the duty's end (not the recharge after it)."""
    s = result.series
    t_end = float(result.summary()["duration_s"])
    t = np.arange(0.0, t_end + 1e-9, every_s)
    t_run = np.concatenate([[0.0], s["t_s"]])

    def at(name, first):
        return np.interp(t, t_run, np.concatenate([[first], s[name]]))
    v = at("v_mps", 0.0) * KMH_PER_MPS
    moving = np.interp(t, t_run, np.concatenate([[0.0], np.asarray(s["v_mps"]) > 0.0]))
    v = np.where(moving > 0.0, v, 0.0)
    mass = np.asarray(s["mass_kg"]) - result.vehicle.loco.mass_kg
    hauled_t = np.interp(t, t_run, np.concatenate([[mass[0]], mass])) / 1000.0
    grade = at("grade_permille", 0.0)
    # the radius of the step that ends at or after the sample (its value holds over that step)
    k = np.minimum(np.searchsorted(np.asarray(s["t_s"]), t, side="left"), len(s["t_s"]) - 1)
    radius = np.asarray(s["curve_radius_m"])[k]
    return t, v, grade, np.maximum(hauled_t, 0.0), radius


def with_noise(v_kmh, rng, noise_kmh: float):
    """``v_kmh`` with a bounded random walk while moving (module docstring)."""
    walk = np.zeros(len(v_kmh))
    for k in range(1, len(v_kmh)):
        walk[k] = np.clip(walk[k - 1] + rng.uniform(-0.1, 0.1) * noise_kmh, -noise_kmh, noise_kmh)
    return np.where(v_kmh > 0.0, np.maximum(v_kmh + walk, 0.05), 0.0)


def with_pauses(columns, pauses, every_s: float):
    """The sampled ``columns`` (time first) with standstills of ``duration_s`` inserted at the first sample
    at or after each ``after_s`` where the speed (second column) is zero."""
    t, v = columns[0], columns[1]
    cut, extra = [], []
    for after_s, duration_s in sorted(pauses):
        standing = np.flatnonzero((t >= after_s) & (v == 0.0))
        if standing.size:
            cut.append(int(standing[0]))
            extra.append(int(round(duration_s / every_s)))
    out = [np.asarray(c) for c in columns[1:]]
    for k, m in sorted(zip(cut, extra, strict=True), reverse=True):
        out = [np.concatenate([c[:k], np.repeat(c[k], m), c[k:]]) for c in out]
    return [np.arange(len(out[0])) * every_s, *out]


def scaled_masses(mass_t, rng, spread: float):
    """Each run of equal hauled mass scaled by its own factor in [1 - spread, 1 + spread]."""
    out = np.asarray(mass_t, dtype=float).copy()
    edges = np.flatnonzero(np.diff(out) != 0.0) + 1
    for a, b in zip(np.r_[0, edges], np.r_[edges, len(out)], strict=True):
        out[a:b] *= 1.0 + rng.uniform(-spread, spread)
    return out


def trace_from_run(result, *, seed: int = 0, noise_kmh: float = 0.4, pauses=(), mass_spread: float = 0.05,
                   every_s: float = 1.0):
    """The trace's columns (time [s], speed [km/h], grade [per mille], hauled mass [t], curve radius [m]) from a
    simulated run; ``seed`` makes the noise and the masses reproducible."""
    rng = np.random.default_rng(seed)
    t, v, grade, mass, radius = sampled(result, every_s)
    v = with_noise(v, rng, noise_kmh)
    mass = scaled_masses(mass, rng, mass_spread)
    return with_pauses([t, v, grade, mass, radius], pauses, every_s)


def write_trace(path, columns) -> Path:
    """The CSV of ``trace_from_run``'s columns, readable by ``sim.cases.duties.load_duty``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "speed_kmh", "grade_permille", "mass_t", "curve_radius_m"])
        for t, v, g, m, r in zip(*columns, strict=True):
            w.writerow([f"{t:g}", f"{v:.3f}", f"{g:.3f}", f"{m:.2f}", f"{r:g}"])
    return path
