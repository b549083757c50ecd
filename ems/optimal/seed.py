"""From the DP's plan (``ems.optimal.dp``) to what the NLP (``ems.optimal.nlp``) solves: the engine's on/off
sequence, the powers it keeps above the envelope's contact point, and the warm start.

* **Intervals.** The DP may be solved on longer intervals than the NLP's (``coarsened``: means of the
  demand, its largest traction peak) and its plan repeated on the NLP's (``refined``: on/off and powers
  per long interval, the SOC linear between its boundaries).
* **Sequence.** The DP's on/off, with three changes. An interval whose demand the battery alone cannot
  serve at the DP's SOC is on (a DP on longer intervals sees only their means). The DP starts the engine at
  full power at once; the NLP and the simulator ramp it (``ems.optimal.start_cost``): where the ramp could
  not give, in the first intervals of a run, what keeps the battery within ``MUST_ON_SHARE`` of its
  discharge limit at the DP's SOC, the run starts earlier, by as many intervals as the ramp needs to reach
  that power (joining the run before if they meet). A run whose ramp, up to the NLP's ceiling, cannot give
  the generator energy the DP gave in it starts earlier until it can (a DP whose runs are short and at full
  power, as one that prices the engine's running time plans them, would otherwise leave the NLP short of
  energy). Then the user's minimum on-time lengthens runs that
  are shorter, and off-gaps shorter than the minimum off-time are kept on. The DP optimises neither time;
  they are imposed after.
* **Lower bounds.** Where the DP runs the engine at or above the envelope's first contact point
  ``p_convex_W`` (``ems.optimal.casadi_plant``), the NLP keeps it there once the ramp can reach it: below,
  the envelope is a chord under the fuel curve, which the plant cannot burn. Where the DP idles or runs
  below that point, and in the intervals added to a run, the power is free from zero.
* **Warm start.** The DP's generator and resistor powers and its SOC path, the powers capped at what the
  ramp reaches. It is close to the optimum of the NLP, which differs by continuous powers, the exact SOC
  dynamics instead of the interpolated grid, and the ramp.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ems.optimal.demand import aux_on_W
from sim import xp_numpy
from sim.backend import on as on_backend
from sim.components import battery as bat_eq
from sim.components import bus as bus_eq

battery_power_W = on_backend(bus_eq.battery_power_W, xp_numpy)   # the bus, ``sim.components.bus``

MUST_ON_SHARE = 0.98   # the battery is planned to at most this share of its discharge limit after a start


def runs(on) -> list[tuple[int, int]]:
    """The runs of ``on`` (booleans) as (first, last + 1) index pairs."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(on, dtype=int), [0]])))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def generator_need_W(vehicle, dp_plan, share: float = MUST_ON_SHARE) -> np.ndarray:
    """The generator power [W] each interval needs so that the battery stays within ``share`` of its
    discharge limit at the DP's SOC (at the DP's aux, engine cooling included)."""
    p_dis, _ = on_backend(bat_eq.power_limits_W, xp_numpy)(dp_plan.soc[:-1], dp_plan.dt_s, vehicle.battery)
    d = dp_plan.demand
    return d.p_trac_W + dp_plan.p_aux_W - share * p_dis


def start_for_ramp(on, need_W, first_W, up_W) -> np.ndarray:
    """``on`` with every run started early enough for the ramp (first interval ``first_W``, then ``up_W`` more
    per interval) to reach ``need_W`` in each of its intervals."""
    out = np.asarray(on, dtype=bool).copy()
    for k0, k1 in reversed(runs(out)):
        start = k0
        for j in range(k1 - k0):
            if need_W[k0 + j] > first_W + j * up_W:
                start = min(start, k0 + j - math.ceil((need_W[k0 + j] - first_W) / up_W - 1e-9))
        out[max(start, 0):k0] = True
    return out


def start_for_energy(on, p_dp_W, q_max_W, first_W, up_W) -> np.ndarray:
    """``on`` with every run started early enough that the ramp (first interval ``first_W``, then ``up_W`` more
    per interval, at most ``q_max_W``) can give in it the generator energy ``p_dp_W`` the DP gave there (the sum of
    its powers over the run's intervals); a run that meets the one before joins it."""
    out = np.asarray(on, dtype=bool).copy()
    p_dp, q_max = np.asarray(p_dp_W, dtype=float), np.asarray(q_max_W, dtype=float)

    def reach_sum(k0, k1):
        return float(np.sum(np.minimum(q_max[k0:k1], first_W + up_W * np.arange(k1 - k0))))

    for k0, k1 in reversed(runs(out)):
        need, start = float(np.sum(p_dp[k0:k1])), k0
        while start > 0 and not out[start - 1] and reach_sum(start, k1) < need:
            start -= 1
        out[start:k0] = True
    return out


def with_min_times(on, dt_s, min_on_s=0.0, min_off_s=0.0) -> np.ndarray:
    """``on`` with runs lengthened to ``min_on_s`` and inner off-gaps shorter than ``min_off_s`` kept on."""
    out = np.asarray(on, dtype=bool).copy()
    n_on, n_off = math.ceil(min_on_s / dt_s - 1e-9), math.ceil(min_off_s / dt_s - 1e-9)
    for k0, k1 in runs(out):
        out[k0:min(k0 + n_on, len(out))] = True
    blocks = runs(out)
    for (_, a), (b, _) in zip(blocks[:-1], blocks[1:], strict=True):
        if b - a < n_off:
            out[a:b] = True
    return out


def engine_sequence(vehicle, dp_plan, first_W, up_W, min_on_s=0.0, min_off_s=0.0, q_max_W=None) -> np.ndarray:
    """The NLP's on/off sequence (1.0 / 0.0) from the DP's plan (module docstring); ``q_max_W``: the NLP's
    ceiling on the generator set's power per interval (None: no energy check of the runs)."""
    need = generator_need_W(vehicle, dp_plan)
    on = (dp_plan.on > 0.5) | (generator_need_W(vehicle, dp_plan, share=1.0) > 0.0)
    on = start_for_ramp(on, need, first_W, up_W)
    if q_max_W is not None:
        on = start_for_energy(on, dp_plan.p_gen_W * (dp_plan.on > 0.5), q_max_W, first_W, up_W)
    return with_min_times(on, dp_plan.dt_s, min_on_s, min_off_s).astype(float)


def running_lower_bounds_W(dp_plan, on, reach_W, p_convex_W) -> np.ndarray:
    """Least power [W] of each interval (module docstring): ``p_convex_W`` where the DP ran at or above it and
    the ramp reaches it, zero elsewhere."""
    running = (dp_plan.on > 0.5) & (dp_plan.p_gen_W >= p_convex_W) & (np.asarray(on) > 0.5)
    return np.where(running & (reach_W >= p_convex_W), p_convex_W, 0.0)


def warm_powers_W(dp_plan, on, reach_W) -> np.ndarray:
    """The DP's generator power where the sequence runs, capped at the ramp's reach [W]."""
    return np.where(np.asarray(on) > 0.5, np.minimum(dp_plan.p_gen_W, reach_W), 0.0)


def coarsened(demand, m: int):
    """``demand`` in intervals of ``m`` of its own (means of the powers and speed, the largest traction peak;
    a last, shorter interval padded by standing still as ``ems.optimal.demand`` pads)."""
    if m == 1:
        return demand
    n_c = -(-demand.n // m)
    pad = n_c * m - demand.n

    def blocks(x, fill=0.0):
        return np.concatenate([np.asarray(x, dtype=float), np.full(pad, fill)]).reshape(n_c, m)
    s_m = demand.s_m
    if s_m is not None:
        s_m = np.concatenate([s_m, np.full(pad, s_m[-1])])[::m]
        s_m = np.append(s_m, demand.s_m[-1]) if len(s_m) == n_c else s_m
    return replace(demand, dt_s=demand.dt_s * m, t_s=np.arange(n_c) * demand.dt_s * m,
                   p_trac_W=blocks(demand.p_trac_W).mean(axis=1), p_aux_base_W=blocks(demand.p_aux_base_W).mean(axis=1),
                   p_trac_max_W=blocks(demand.p_trac_max_W).max(axis=1), v_mps=blocks(demand.v_mps).mean(axis=1),
                   s_m=s_m, p_aux_standby_W=blocks(demand.standby_W).mean(axis=1))


def refined(dp_plan, demand):
    """The DP's plan on the coarser intervals of ``coarsened(demand, m)`` repeated on ``demand``'s own: on/off,
    generator and resistor power per coarse interval, the SOC linear between the coarse boundaries, the aux
    with ``demand``'s own base."""
    m = int(round(dp_plan.dt_s / demand.dt_s))
    if m == 1:
        return dp_plan
    n = demand.n

    def rep(x):
        return np.repeat(np.asarray(x), m)[:n]
    t_c = np.arange(len(dp_plan.soc)) * dp_plan.dt_s
    soc = np.interp(np.arange(n + 1) * demand.dt_s, t_c, dp_plan.soc)
    on_ = rep(dp_plan.on)
    cooling = rep(dp_plan.p_aux_W - aux_on_W(dp_plan.demand, dp_plan.on, 0.0))
    p_aux = aux_on_W(demand, on_, cooling)
    p_gen, p_res = rep(dp_plan.p_gen_W), rep(dp_plan.p_res_W)
    return replace(dp_plan, dt_s=demand.dt_s, t_s=demand.t_s, on=on_, p_gen_W=p_gen, p_res_W=p_res,
                   p_aux_W=p_aux, p_batt_W=battery_power_W(demand.p_trac_W, p_aux, p_gen, p_res), soc=soc,
                   fuel_kgps=rep(dp_plan.fuel_kgps), demand=demand)
