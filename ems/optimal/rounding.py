"""From the relaxed engine plan to an on/off sequence (``ems.optimal.nlp``, step 2 of its module docstring):
sum-up rounding in blocks (Sager, Bock, Diehl, Math. Program. 133 (2012) 1-23), and the off-gaps kept on
because idling through them costs less fuel than a start."""
from __future__ import annotations

import numpy as np


def sum_up_rounding(w_relaxed, dt_s, *, block_s=0.0, min_off_s=0.0, must_on=None):
    """Sum-up rounding of a relaxed sequence in [0, 1] in blocks: when the running integral of the relaxed
    sequence exceeds that of the rounded one by half a block, a block of ``block_s`` (at least one interval)
    is switched on, so the two integrals stay within half a block of each other; a block is started no
    sooner than ``min_off_s`` after the last one ended; ``must_on`` intervals are on regardless."""
    n = len(w_relaxed)
    must_on = np.zeros(n, dtype=bool) if must_on is None else np.asarray(must_on, dtype=bool)
    kb = max(1, int(np.ceil(block_s / dt_s - 1e-9)))
    k_off = int(np.ceil(min_off_s / dt_s - 1e-9))
    w = np.zeros(n)
    acc, left, off = 0.0, 0, k_off
    for k in range(n):
        acc += w_relaxed[k]
        if left == 0 and acc >= 0.5 * kb and off >= k_off:
            left = kb
        if left > 0 or must_on[k]:
            w[k] = 1.0
            acc -= 1.0
            left = max(left - 1, 0)
            off = 0
        else:
            off += 1
    return w


def bridge_short_gaps(on, dt_s, start_cost_kg, idle_fuel_kgps):
    """Keep the engine on through off-gaps whose idling costs less fuel than a start."""
    if start_cost_kg <= 0.0:
        return on
    on = on.copy()
    k_max = int(start_cost_kg / max(idle_fuel_kgps * dt_s, 1e-12))
    idx = np.flatnonzero(np.diff(on) != 0) + 1
    edges = np.concatenate([[0], idx, [len(on)]])
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if on[a] == 0 and a > 0 and b < len(on) and b - a <= k_max:
            on[a:b] = 1.0
    return on
