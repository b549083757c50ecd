"""A measured shift made from several duties, as a user's own data would look: to test the tool on a trace
it has not seen.

``shift_trace`` runs the duties one after the other with the battery-preferred rule, turns each run into a
measured-looking trace (``sim.cases.traces.trace_from_run``: speed noise, masses known to a few per cent),
and joins them with pauses between the duties (standing, a random length in ``pause_s``) in the middle of
which the hauled mass changes (a wagon group coupled or left, ``mass_step_t``), so that the mass also
changes while the train stands. Deterministic for a seed.
"""
from __future__ import annotations

import numpy as np

from sim.cases.traces import trace_from_run, write_trace


def _run_of(vehicle, duty):
    from ems.registry import make_controller
    from sim.simulator import simulate
    return simulate(vehicle, duty, make_controller("battery-preferred", vehicle))


def shift_trace(vehicle, duties, path, *, seed: int = 0, pause_s=(300.0, 900.0), mass_step_t: float = 120.0):
    """Write the trace of ``duties`` (loaded ``Duty`` objects, in order) to ``path`` [CSV]; returns the path."""
    rng = np.random.default_rng(seed)
    parts, t0 = [], 0.0
    for k, duty in enumerate(duties):
        t, v, grade, mass, radius = trace_from_run(_run_of(vehicle, duty), seed=seed + k)
        parts.append((t0 + t, v, grade, mass, radius))
        t0 += t[-1] + 1.0
        if k + 1 < len(duties):
            n = int(rng.uniform(*pause_s))
            step = mass_step_t if rng.random() < 0.5 else -min(mass_step_t, float(mass[-1]))
            m = np.where(np.arange(n) < n // 2, mass[-1], mass[-1] + step)
            parts.append((t0 + np.arange(n), np.zeros(n), np.full(n, grade[-1]), m, np.full(n, radius[-1])))
            t0 += n
    return write_trace(path, [np.concatenate(c) for c in zip(*parts, strict=True)])
