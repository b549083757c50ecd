"""A measured speed trace made from duties, as a user's own data would look: to test the tool on a trace
it has not seen.

``shift_trace`` runs duties one after the other with the battery-preferred rule and writes what a data
logger on the locomotive would have recorded, once a second (``time_s, speed_kmh, grade_permille,
mass_t``, the trace format of ``cases/duties/README.md``):

* the speed with measurement noise (Gaussian, ``noise_kmh``; a standing train reads zero, a moving one
  never below zero), so that the trace asks for accelerations the train control never made;
* pauses between the duties (standing, a random length in ``pause_s``), as a shift has;
* the hauled mass of each movement as the duty has it, and a change in the middle of every pause (a
  wagon group coupled or left: ``mass_step_t``), so that the mass also changes while the train stands.

Deterministic for a seed.
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from sim.units import KMH_PER_MPS

FIELDS = ("time_s", "speed_kmh", "grade_permille", "mass_t")


def _run_of(vehicle, duty):
    from ems.registry import make_controller
    from sim.simulator import simulate
    return simulate(vehicle, duty, make_controller("battery-preferred", vehicle), log_every=10)


def shift_trace(vehicle, duties, path, *, seed: int = 0, noise_kmh: float = 0.3, pause_s=(300.0, 900.0),
                mass_step_t: float = 120.0) -> Path:
    """Write the trace of ``duties`` (loaded ``Duty`` objects, run in order) to ``path`` [CSV]; returns it."""
    rng = np.random.default_rng(seed)
    t_out, v_out, g_out, m_out = [], [], [], []
    t0 = 0.0
    for k, duty in enumerate(duties):
        s = _run_of(vehicle, duty).series
        t = np.arange(0.0, float(s["t_s"][-1]), 1.0)
        v = np.interp(t, s["t_s"], s["v_mps"]) * KMH_PER_MPS
        moving = v > 0.05
        v = np.where(moving, np.maximum(v + rng.normal(0.0, noise_kmh, len(v)), 0.0), 0.0)
        grade = np.interp(t, s["t_s"], s["grade_permille"])
        mass = np.maximum(np.interp(t, s["t_s"], s["mass_kg"]) - vehicle.loco.mass_kg, 0.0) / 1e3
        t_out.append(t0 + t)
        v_out.append(v)
        g_out.append(grade)
        m_out.append(mass)
        t0 += t[-1] + 1.0
        if k + 1 < len(duties):                       # a pause, the mass changing halfway through it
            n = int(rng.uniform(*pause_s))
            half = n // 2
            step = mass_step_t if rng.random() < 0.5 else -min(mass_step_t, float(mass[-1]))
            t_out.append(t0 + np.arange(n))
            v_out.append(np.zeros(n))
            g_out.append(np.full(n, grade[-1]))
            m_out.append(np.concatenate([np.full(half, mass[-1]), np.full(n - half, mass[-1] + step)]))
            t0 += n
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(FIELDS)
        for row in zip(*(np.concatenate(x) for x in (t_out, v_out, g_out, m_out)), strict=True):
            w.writerow([f"{row[0]:.0f}", f"{row[1]:.2f}", f"{row[2]:.1f}", f"{max(row[3], 0.0):.1f}"])
    return path
