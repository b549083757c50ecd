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
on average); it acts only while the plan has the engine on. The simulator's engine controller ramps
the request, the battery takes what the generator set and the loads leave (within its limits) and the
resistor any surplus, exactly as for a rule strategy. After the plan's last interval its last values
hold. The run ends with the duty.

``replay_report`` compares a replayed run with its plan: fuel, the largest SOC deviation at the plan's
interval boundaries, and, if either is outside its tolerance, which block limited the run.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ems.base import (
    KIND_PLAN,
    NO_CAP_W,
    OBS_DUTY_DONE,
    OBS_MODE,
    OBS_MOVE,
    OBS_SOC,
    OBS_T,
)
from sim.numba_cache import cached_njit

FUEL_TOL = 0.01      # replay fuel within 1 % of the plan's
SOC_TOL = 0.01       # and SOC within 1 percentage point of the plan's at every interval boundary


@dataclass(frozen=True)
class PlanFollower:
    dt_s: float
    on: np.ndarray
    p_gen_W: np.ndarray
    soc: np.ndarray              # planned SOC at the interval boundaries (N + 1)
    capacity_Wh: float
    p_max_W: float
    p_trac_max_W: np.ndarray = None  # traction cap per interval: the reference run's (``ems.optimal.demand``)
    departures_s: np.ndarray = None  # the reference run's movement times
    arrivals_s: np.ndarray = None
    soc_tau_s: float = 60.0      # SOC error -> power correction time constant
    name: str = "nlp"
    kind: int = KIND_PLAN

    @classmethod
    def from_plan(cls, plan, vehicle, name="nlp", **options):
        d = plan.demand
        return cls(plan.dt_s, np.asarray(plan.on, dtype=float), np.asarray(plan.p_gen_W, dtype=float),
                   np.asarray(plan.soc, dtype=float), vehicle.battery.capacity_Wh, plan.p_max_W,
                   np.asarray(d.p_trac_max_W if d is not None else np.full(len(plan.on), NO_CAP_W), dtype=float),
                   np.asarray(d.departures_s if d is not None and d.departures_s is not None else [], dtype=float),
                   np.asarray(d.arrivals_s if d is not None and d.arrivals_s is not None else [], dtype=float),
                   name=name, **options)

    def parameters(self) -> np.ndarray:
        return np.concatenate([[self.dt_s, len(self.on), self.capacity_Wh, self.p_max_W, self.soc_tau_s,
                                len(self.departures_s)], self.on, self.p_gen_W, self.soc, self.departures_s,
                               self.arrivals_s, self.p_trac_max_W])

    def initial_state(self) -> np.ndarray:
        return np.array([-1e9, 0.0])  # [phase key seen last, replay time when that phase began]

    def engine_on_at_start(self) -> bool:
        return bool(self.on[0] > 0.5) if len(self.on) else False


@cached_njit()
def plan_decide(p, cs, obs):
    """p = [dt, n, C_Wh, P_max, tau, M, on[n], p_gen[n], soc[n+1], dep[M], arr[M], trac_max[n]];
    cs = [phase key, replay time at its start]. Returns (on, request, charge cap, traction cap, finished)."""
    dt, n, cap_wh, p_max, tau, n_mv = p[0], int(p[1]), p[2], p[3], p[4], int(p[5])
    t = obs[OBS_T]
    t_ref = t
    if n_mv > 0:
        m = int(obs[OBS_MOVE])
        moving = obs[OBS_MODE] != 0.0
        key = 2.0 * m + (1.0 if moving else 0.0)
        if key != cs[0]:
            cs[0] = key
            cs[1] = t
        if m < 0:
            start_ref = 0.0
        elif moving:
            start_ref = p[6 + 3 * n + 1 + m]
        else:
            start_ref = p[6 + 3 * n + 1 + n_mv + m]
        t_ref = start_ref + (t - cs[1])
    x = t_ref / dt
    k = min(max(int(x + 1e-9), 0), n - 1)
    on = p[6 + k] > 0.5
    trac_cap = p[6 + 3 * n + 1 + 2 * n_mv + k]
    if not on:
        return False, 0.0, NO_CAP_W, trac_cap, obs[OBS_DUTY_DONE] != 0.0
    w = min(max(x - k, 0.0), 1.0)
    soc_ref = (1.0 - w) * p[6 + 2 * n + k] + w * p[6 + 2 * n + k + 1]
    req = p[6 + n + k] + (soc_ref - obs[OBS_SOC]) * cap_wh * 3600.0 / tau
    return True, min(max(req, 0.0), p_max), NO_CAP_W, trac_cap, obs[OBS_DUTY_DONE] != 0.0


def replay_report(plan, result) -> dict:
    """The replayed run against its plan."""
    s = result.series
    summ = result.summary()
    t_plan = np.arange(len(plan.soc)) * plan.dt_s
    soc_run = np.interp(t_plan, np.concatenate([[0.0], s["t_s"]]),
                        np.concatenate([[result.vehicle.battery.soc_initial], s["soc"]]))
    dev = np.abs(soc_run - plan.soc)
    fuel_err = summ["fuel_kg"] / plan.fuel_kg - 1.0 if plan.fuel_kg > 0 else 0.0
    ok = summ["completed"] and abs(fuel_err) <= FUEL_TOL and dev.max() <= SOC_TOL
    report = {"replay_fuel_kg": summ["fuel_kg"], "replay_error_pct": 100.0 * fuel_err,
              "replay_soc_max_dev_pp": 100.0 * float(dev.max()), "replay_soc_end": summ["soc_end"],
              "replay_completed": summ["completed"], "replay_ok": bool(ok)}
    if not ok:
        report["replay_limited_by"] = _limiting_block(plan, result)
    return report


def _limiting_block(plan, result) -> str:
    """Which block kept the run from the plan: the largest of the energies it could not deliver."""
    s = result.series
    dt = result.dt_s
    short_gen = float(np.sum(np.clip(s["P_gen_req_W"] - s["P_gen_dc_W"], 0.0, None)) * dt) / 3.6e6
    at_dis = float(np.sum((s["P_batt_W"] >= s["P_batt_dis_max_W"] - 1.0) & (s["P_batt_W"] > 0)) * dt)
    at_ch = float(np.sum((s["P_batt_W"] <= -s["P_batt_ch_max_W"] + 1.0) & (s["P_batt_W"] < 0)) * dt)
    summ = result.summary()
    parts = [f"generator set short of its request by {short_gen:.2f} kWh (engine ramp and speed-up)",
             f"battery at its discharge limit for {at_dis:.0f} s and at its charge limit for {at_ch:.0f} s",
             f"traction power-limited for {summ['traction_limited_s']:.0f} s, time lost {summ['time_lost_s']:.0f} s"]
    if not summ["completed"]:
        parts.insert(0, f"the run did not complete: {summ['status']}")
    return "; ".join(parts)
