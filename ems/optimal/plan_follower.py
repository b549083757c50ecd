"""Executes a plan (engine on/off and generator DC power per interval) in the simulator.

The plan's intervals are indexed by the reference run's clock: a replay whose train departs or arrives a
little earlier or later than the reference's (its power limits differ with the split) would otherwise run
the engine's blocks at the wrong moments. So the follower keeps, for the phase it is in (standing after
movement ``m``, or moving in movement ``m``), the reference time of that phase's start plus the time spent
in it; a speed trace is followed in plain time. In the plan's interval ``k`` (``k dt <= t_ref < (k + 1) dt``)
the engine is on or off as planned, traction is capped at the reference run's largest power of the interval, and the generator set is asked for the planned DC power plus a correction that
brings the SOC back to the plan's (linear in time between the plan's points) within ``soc_tau_s``:
``P = P_plan,k + (soc_plan(t) - soc) C / soc_tau_s``, clipped to [0, the plan's power ceiling]. The correction makes up for
what the engine's ramp and speed-up withhold at every start (the plan's intervals assume the ramp is met
on average); it acts only while the plan has the engine on. It raises the request no higher than the
plan's own power of the interval or the generator set's efficient ceiling, whichever is higher
(``sim.components.genset.efficient_ceiling_W`` at ``CORRECTION_MARGINAL_RATIO`` = 1.15): near the top of
the operating line a kWh costs several times the best point's (the full-load cap), and a deficit left
there is cheaper made up by the recharge after the run (on duty 5 that recharge costs 0.235 kg per kWh
stored, 1.12 times the best point's 0.210 with its start and the aux). The simulator's engine controller ramps
the request, the battery takes what the generator set and the loads leave (within its limits) and the
resistor any surplus, exactly as for a rule strategy. After the plan's last interval its last values
hold. The run ends with the duty.

``replay_report`` compares a replayed run with its plan: fuel, the largest SOC deviation at the plan's
interval boundaries, and, if either is outside its tolerance, which block limited the run.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from sim.components.genset import efficient_ceiling_W
from sim.control import NO_CAP_W, Decision, register_decision
from sim.driver import STANDING
from sim.numba_cache import cached_njit
from sim.units import J_PER_KWH

# the correction stays where a kWh costs at most this ratio of the best point's specific fuel (module docstring)
CORRECTION_MARGINAL_RATIO = 1.15
FUEL_TOL = 0.01      # replay fuel at the start SOC within 1 % of the plan's
SOC_TOL = 0.01       # and SOC within 1 percentage point of the plan's at every interval boundary


class PlanParams(NamedTuple):
    """The plan as the compiled follower reads it (N intervals of ``dt_s``, M movements)."""
    dt_s: float
    on: np.ndarray             # engine on (1/0) per interval (N)
    p_gen_W: np.ndarray        # planned generator DC power per interval (N)
    soc: np.ndarray            # planned SOC at the interval boundaries (N + 1)
    capacity_J: float
    p_max_W: float             # ceiling of the request
    soc_tau_s: float           # SOC error -> power correction time constant
    departures_s: np.ndarray   # the reference run's departure of every movement (M; empty for a trace)
    arrivals_s: np.ndarray     # and arrival (M)
    p_trac_max_W: np.ndarray   # traction cap per interval (N)
    p_correct_max_W: float     # the correction raises the request no higher than this (or the plan's own)


PHASE_KEY, PHASE_START_T = range(2)  # the follower's state: the phase seen last, replay time it began


@cached_njit()
def plan_decide(p, cs, obs):
    """The plan's interval at the reference clock (module docstring): on/off as planned, the planned power
    plus the SOC correction, traction capped at the reference run's."""
    n, n_mv = p.on.shape[0], p.departures_s.shape[0]
    t = obs.t_s
    t_ref = t
    if n_mv > 0:
        m = obs.move
        moving = obs.mode != STANDING
        key = 2.0 * m + (1.0 if moving else 0.0)
        if key != cs[PHASE_KEY]:
            cs[PHASE_KEY] = key
            cs[PHASE_START_T] = t
        if m < 0:
            start_ref = 0.0
        elif moving:
            start_ref = p.departures_s[m]
        else:
            start_ref = p.arrivals_s[m]
        t_ref = start_ref + (t - cs[PHASE_START_T])
    x = t_ref / p.dt_s
    k = min(max(int(x + 1e-9), 0), n - 1)
    on = p.on[k] > 0.5
    trac_cap = p.p_trac_max_W[k]
    if not on:
        return Decision(False, 0.0, NO_CAP_W, trac_cap, obs.duty_done)
    w = min(max(x - k, 0.0), 1.0)
    soc_ref = (1.0 - w) * p.soc[k] + w * p.soc[k + 1]
    req = p.p_gen_W[k] + (soc_ref - obs.soc) * p.capacity_J / p.soc_tau_s
    req = min(req, max(p.p_gen_W[k], p.p_correct_max_W))
    return Decision(True, min(max(req, 0.0), p.p_max_W), NO_CAP_W, trac_cap, obs.duty_done)


register_decision(PlanParams, plan_decide)


@dataclass(frozen=True)
class PlanFollower:
    dt_s: float
    on: np.ndarray
    p_gen_W: np.ndarray
    soc: np.ndarray              # planned SOC at the interval boundaries (N + 1)
    capacity_J: float
    p_max_W: float
    p_trac_max_W: np.ndarray = None  # traction cap per interval: the reference run's (``ems.optimal.demand``)
    departures_s: np.ndarray = None  # the reference run's movement times
    arrivals_s: np.ndarray = None
    soc_tau_s: float = 60.0      # SOC error -> power correction time constant
    name: str = "nlp"
    p_correct_max_W: float = None  # ceiling of the correction (None: ``p_max_W``); ``from_plan``: the efficient one
    depot_charge: float = 0.0    # 1: the plan ends for a depot charge (``ems.depot``), not for the engine's recharge

    @classmethod
    def from_plan(cls, plan, vehicle, name="nlp", **options):
        d = plan.demand
        return cls(plan.dt_s, np.asarray(plan.on, dtype=float), np.asarray(plan.p_gen_W, dtype=float),
                   np.asarray(plan.soc, dtype=float), vehicle.battery.capacity_J, plan.p_max_W,
                   np.asarray(d.p_trac_max_W if d is not None else np.full(len(plan.on), NO_CAP_W), dtype=float),
                   np.asarray(d.departures_s if d is not None and d.departures_s is not None else [], dtype=float),
                   np.asarray(d.arrivals_s if d is not None and d.arrivals_s is not None else [], dtype=float),
                   name=name, **{"p_correct_max_W": efficient_ceiling_W(vehicle.engine, vehicle.generator,
                                                                          CORRECTION_MARGINAL_RATIO), **options})

    def parameters(self) -> PlanParams:
        f = lambda x: np.ascontiguousarray(x, dtype=np.float64)  # noqa: E731
        return PlanParams(float(self.dt_s), f(self.on), f(self.p_gen_W), f(self.soc), float(self.capacity_J),
                          float(self.p_max_W), float(self.soc_tau_s), f(self.departures_s), f(self.arrivals_s),
                          f(self.p_trac_max_W),
                          float(self.p_max_W if self.p_correct_max_W is None else self.p_correct_max_W))

    def initial_state(self) -> np.ndarray:
        return np.array([-1e9, 0.0])

    def engine_on_at_start(self) -> bool:
        return bool(self.on[0] > 0.5) if len(self.on) else False


def replay_report(plan, result) -> dict:
    """The replayed run against its plan: fuel as burnt (``replay_error_pct``) and at the start SOC
    (``replay_error_start_soc_pct``: each recharged to the start SOC by ``ems.optimal.recharge``, the plan
    from its end SOC standing, the run from its end state), and the SOC at the plan's interval boundaries.
    The replay is within its plan when the fuel at the start SOC is within ``FUEL_TOL`` and the SOC within
    ``SOC_TOL`` at every boundary: the fuel as burnt alone would count a replay that ends below the plan's
    SOC as a saving."""
    from ems.optimal.recharge import at_soc, run_keys
    s = result.series
    summ = result.summary()
    t_plan = np.arange(len(plan.soc)) * plan.dt_s
    soc_run = np.interp(t_plan, np.concatenate([[0.0], s["t_s"]]),
                        np.concatenate([[result.vehicle.battery.soc_initial], s["soc"]]))
    dev = np.abs(soc_run - plan.soc)
    fuel_err = summ["fuel_kg"] / plan.fuel_kg - 1.0 if plan.fuel_kg > 0 else 0.0
    plan_at_start = plan.fuel_kg + at_soc(result.vehicle, float(plan.soc[-1]), engine_on=bool(plan.on[-1] > 0.5),
                                          dt_s=result.dt_s).kg
    run_at_start = run_keys(result)["fuel_soc_corrected_kg"]
    start_err = run_at_start / plan_at_start - 1.0 if plan_at_start > 0 else 0.0
    ok = summ["completed"] and abs(start_err) <= FUEL_TOL and dev.max() <= SOC_TOL
    report = {"replay_fuel_kg": summ["fuel_kg"], "replay_error_pct": 100.0 * fuel_err,
              "replay_error_start_soc_pct": 100.0 * start_err,
              "replay_soc_max_dev_pp": 100.0 * float(dev.max()), "replay_soc_end": summ["soc_end"],
              "replay_completed": summ["completed"], "replay_ok": bool(ok)}
    if not ok:
        report["replay_limited_by"] = _limiting_block(plan, result)
    return report


def _limiting_block(plan, result) -> str:
    """Which block kept the run from the plan: the largest of the energies it could not deliver."""
    s = result.series
    dt = result.dt_s
    short_gen = float(np.sum(np.clip(s["P_gen_req_W"] - s["P_gen_dc_W"], 0.0, None)) * dt) / J_PER_KWH
    at_dis = float(np.sum((s["P_batt_W"] >= s["P_batt_dis_max_W"] - 1.0) & (s["P_batt_W"] > 0)) * dt)
    at_ch = float(np.sum((s["P_batt_W"] <= -s["P_batt_ch_max_W"] + 1.0) & (s["P_batt_W"] < 0)) * dt)
    summ = result.summary()
    parts = [f"generator set short of its request by {short_gen:.2f} kWh (engine ramp and speed-up)",
             f"battery at its discharge limit for {at_dis:.0f} s and at its charge limit for {at_ch:.0f} s",
             f"traction power-limited for {summ['traction_limited_s']:.0f} s, time lost {summ['time_lost_s']:.0f} s"]
    if not summ["completed"]:
        parts.insert(0, f"the run did not complete: {summ['status']}")
    return "; ".join(parts)
