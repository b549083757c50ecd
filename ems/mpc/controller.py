"""Receding-horizon controller: a QP over the preview of the duty every control step, in closed loop.

Every ``control_dt_s`` (default 1 s; the plant steps at 0.1 s in between) the controller

1. finds where the real run is in the reference run (``ems.mpc.preview.PreviewClock``) and takes the preview
   of the demand over the horizon (default 120 s) from there; in a wait that has overrun the reference
   dwell, after the standing still the clock expects first (below);
2. solves the QP of ``ems.mpc.qp`` from the measured SOC: the generator set's power over the horizon with
   the engine's state relaxed wherever it is still free, the battery linearised along the predicted
   trajectory, and a terminal cost that prices stored energy at the best point's fuel per DC joule and
   pulls the SOC at the horizon's end to the offline optimum's SOC at that point of the duty (the NLP
   plan's SOC trajectory, ``ems.optimal.nlp``; with the horizon covering the whole duty, the terminal SOC of the
   duty);
3. rounds the relaxed engine schedule into engine on/off (below), caps the traction at the reference
   run's power unless the train has fallen behind its speed ("Driving the previewed run"), applies the
   first step, and repeats.

That is the controller with the full preview. What it is told of the duty ahead (the horizon's demand,
the terminal reference, the traction cap) comes from a provider of its information level
(``ems.mpc.levels``): the duty as planned with the offline optimum (``full``, steps 1-3 as written), the
list of moves estimated by the train control's ideal run with a charge-sustaining reference
(``schedule``, ``ems.mpc.schedule``), or the demand metered in the last minutes (``none``,
``ems.mpc.forecast``). The QP, the rounding, the after-duty charge and the fallback are the same at
every level.

Engine on/off: relaxation, rounding by blocks, minimum on-time
-------------------------------------------------------------
Where the engine's state is free, the QP's fuel is the envelope through the off point: it runs the engine
a share ``g1 / P_best`` of an interval at the best point. The rounding is sum-up rounding (as the NLP's,
``ems.optimal.nlp``) taken in closed loop over the next block (``block_s``, 10 s, or the minimum on-time if longer):

* an engine that is off starts when the relaxed share over the next block reaches ``share_on`` (0.5: half
  a block of best-point running is wanted now), or when the battery alone cannot serve the demand within
  the engine's start-and-ramp lead time; it then runs a whole block, during which the QP sees it as
  committed (idle fuel plus the running envelope) and sets its power;
* after its block a running engine stays on while the share is at least ``share_stay`` (0.4, lower than
  ``share_on``: a start costs the rotor's spin-up, hysteresis avoids chattering) and stops otherwise;
* while it runs uncommitted it delivers at least the best point;
* a start the relaxed plan asks for is taken only if the QP with the block committed sends no more braking
  energy to the resistor than the relaxed one (``DUMP_TOL_J``): near full charge the battery takes less
  (its charge derating above 95 % SOC), and a block just before a braking would waste the recuperation.

The measured SOC closes the loop: energy the rounding withheld shows up in the next QP as a larger
share. A block started at a share of 0.5 delivers on average half a block more than the relaxed plan
asked for, so the SOC would ride that much above the optimum's, where the charge derating loses
recuperation; the terminal reference is lowered by half a block's energy at the best point to centre it.
The user's minimum on-time is respected because a block is never cut short (a fallback step excepted:
the rule has the same minimum on-time).

After the duty the engine charges to the terminal SOC at the best point (with ``depot_charge`` it does not: the
depot charges the battery from the grid, ``ems.depot``) and the run ends there, as the
rules' runs do, so that all strategies are compared at the same end SOC.

Overdue waits
-------------
When the real train stands longer than the reference dwell, its departure is unknown. The clock is held
one control step before the reference departure, and the preview inserts the standing still that the
clock expects (``ems.mpc.preview.expected_wait_s``: as long again as the wait has overrun so far) before the
departure. The relaxed plan, and with it the block share, the decision to start or keep the engine and
the block check, sees that wait; the terminal reference is the optimum's SOC at the reference time the
horizon's end then shows (``PreviewPosition.reference_time_at``). Readiness does not wait: must-on is
judged against the departure one control step ahead, since it may still come at any moment. Without the
expected wait the preview would show the departure one step ahead for the whole wait, and the engine
would run through it at the best point, fill the battery and feed the braking resistor.

Driving the previewed run
-------------------------
The controller splits the power; the train control drives. But the split changes the driving: with the
engine on, the bus offers the traction more than the reference run's battery alone, so the train would
accelerate harder than the run the preview and the offline optimum describe, reach higher speeds on short
movements and brake from them. The plan follower (``ems.optimal.plan_follower``) caps traction at the
reference run's power for the same reason. The MPC does so too, and gives the cap back where the train
falls behind the previewed speed (a heavier train, a start after an unplanned stop): for the next control
step the traction's DC power is capped at (``traction_cap_W``)

    P_cap = max P_ref over [tau, tau + control step] + catch_up_gain * P_rated * max(v_ref - v, 0) / max(v_ref, 1 m/s)

with ``v_ref`` the reference run's speed at the same place (the preview clock's ``tau``) and ``P_rated`` the
motors' rated power. With perfect preview the train drives the reference run; a train that cannot keep
the reference's speed on the reference's power gets more, in proportion to how far behind it is (with
``catch_up_gain`` 3, a third of the rated power per 10 % of speed). A larger gain lets a heavier train
take the engine's power early and reach higher speeds than the reference, which costs more than it gains.
Where the reference run does not motor in that step (it coasts or brakes) there is no cap: a cap of zero
there would keep a train that is still accelerating coasting where the reference, having touched its
limit, brakes gently to the next lower limit (the train control's braking hysteresis, ``sim.driver``),
and the train would then run down a grade faster and brake later, into the resistor.
``follow_reference=False`` drives as the rules do.

A braking the preview does not show (an unplanned stop) can find the engine in a block committed on the
nominal preview. The MPC sets the set-point path's trim flag (``ems.mpc.setpoints``, ``SP_TRIM``): the
generator is trimmed to what the bus can take, so the engine idles through it instead of feeding the
resistor.

Solver trouble
--------------
Every QP's OSQP status is kept. A warm-started QP that is not ``solved`` is solved once more from a cold
start (ADMM can be led astray by a warm start after the preview jumps; counted in ``qp_retries``). A QP
that is still not ``solved`` (infeasible, iteration limit, inaccurate, a non-finite answer) hands that
control step to the battery-preferred rule (``ems.rules.hybrid``), compiled, at
every plant step; the step is counted in ``mpc_fallbacks`` and logged with its time and status.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ems.mpc.levels import LEVELS, BestPointReach, DutyPreview, TractionCap
from ems.mpc.options import DEFAULT_BLOCK_S, DEFAULT_TRACKING_PP
from ems.mpc.qp import HorizonQp, QpModel, horizon_edges
from ems.mpc.setpoints import (
    SP_FALLBACK,
    SP_FINISHED,
    SP_ON,
    SP_REQUEST,
    SP_SOC_CAP,
    SP_TRAC_CAP,
    MpcParams,
    initial_setpoints,
)
from ems.rules.hybrid import BatteryPreferred
from sim.control import NO_CAP_W
from sim.state import S_DUTY_DONE, S_ENGINE_ON, S_SOC, S_T
from sim.units import J_PER_KWH

DUMP_TOL_J = 0.01 * J_PER_KWH  # a block may cost this much more braking energy in the resistor (0.01 kWh)
MUST_ON_SHARE = 0.98   # the battery alone cannot serve a demand above this share of its discharge limit


@dataclass(frozen=True)
class MpcOptions:
    horizon_s: float = 120.0     # preview; math.inf: the whole duty (and its end)
    control_dt_s: float = 1.0
    fine_s: float = 30.0         # the horizon's first part at the control step, then coarse_s intervals
    coarse_s: float = 10.0
    window_s: float = 300.0      # no preview: the moving mean's window (``ems.mpc.forecast``)
    block_s: float = DEFAULT_BLOCK_S  # shortest engine run of the rounding (tuned on the shipped duties: README)
    min_on_s: float = 0.0        # the user's minimum on-time (blocks are at least this long)
    share_on: float = 0.5
    share_stay: float = 0.4
    tracking_pp: float = DEFAULT_TRACKING_PP  # SOC deviation at the horizon's end that doubles the price of energy
    eps: float = 1e-5            # OSQP's absolute and relative tolerance
    qp_max_iter: int = 10000     # OSQP iterations: enough for the QPs just after a departure on the perturbed
                                 # duties; converged QPs stop early
    soc_end: float | None = None  # terminal SOC of the duty (default: the battery's start SOC)
    depot_charge: float = 0.0    # 1: no charge after the duty, the depot charges from the grid (``ems.depot``)
    follow_reference: bool = True  # cap traction at the reference run's power where the train keeps its speed
    catch_up_gain: float = 3.0   # traction power added per relative speed deficit, in rated traction powers


def terminal_soc(vehicle, opts: MpcOptions) -> float:
    """The duty's terminal SOC: ``opts.soc_end``, or the battery's start SOC."""
    return vehicle.battery.soc_initial if opts.soc_end is None else opts.soc_end


def traction_cap(vehicle, opts: MpcOptions) -> TractionCap | None:
    """How the train is held to the previewed run (None with ``follow_reference`` off)."""
    if not opts.follow_reference:
        return None
    return TractionCap(opts.control_dt_s, opts.catch_up_gain, vehicle.motor.count * vehicle.motor.rated_power_W)


def best_point_reach(vehicle) -> BestPointReach:
    """The bound of a charge-sustaining reference for ``vehicle`` (``ems.mpc.levels.BestPointReach``)."""
    from sim.components.genset import best_charging_power_W
    return BestPointReach(best_charging_power_W(vehicle.engine, vehicle.generator), vehicle.battery.capacity_J)


@dataclass
class MpcLog:
    """What the controller did: per QP the wall time and status; the fallback steps."""
    qp_ms: list = field(default_factory=list)
    build_ms: list = field(default_factory=list)
    solve_ms: list = field(default_factory=list)
    statuses: Counter = field(default_factory=Counter)
    fallbacks: list = field(default_factory=list)   # (time [s], OSQP status)
    retries: int = 0                                 # QPs solved again from a cold start

    def summary(self) -> dict:
        ms = np.asarray(self.qp_ms) if self.qp_ms else np.zeros(1)
        return {"mpc_steps": len(self.qp_ms), "mpc_fallbacks": len(self.fallbacks), "qp_retries": self.retries,
                "qp_median_ms": float(np.median(ms)), "qp_p99_ms": float(np.percentile(ms, 99)),
                "qp_build_median_ms": float(np.median(self.build_ms)) if self.build_ms else 0.0,
                "qp_max_ms": float(ms.max()), "qp_statuses": dict(self.statuses),
                "fallback_steps": [{"t_s": t, "status": s} for t, s in self.fallbacks[:50]]}


class Mpc:
    """The receding-horizon controller for one vehicle and what it knows of the duty ahead (its provider,
    ``ems.mpc.levels``)."""
    name = "mpc"

    def __init__(self, vehicle, demand=None, soc_plan=None, options: MpcOptions | None = None, *,
                 soc_plan_dt_s: float | None = None, foresight=None):
        """``demand``: the preview of the duty as planned (``ems.optimal.demand``); ``soc_plan``: the offline
        optimum's SOC at its interval boundaries (every ``soc_plan_dt_s``, default the demand's interval), used
        as the terminal reference; None: the duty's terminal SOC (meant for a horizon that covers the whole
        duty). Or ``foresight``: a provider of another information level (``ems.mpc.levels``) instead of both."""
        opts = options or MpcOptions()
        if not vehicle.battery.present:
            raise ValueError(f"vehicle {vehicle.name!r} has no battery: the MPC splits between engine and battery")
        for name in ("control_dt_s", "fine_s", "coarse_s", "block_s", "tracking_pp", "eps"):
            if not getattr(opts, name) > 0:
                raise ValueError(f"MPC option {name} must be > 0, got {getattr(opts, name)!r}")
        if not opts.catch_up_gain >= 0:
            raise ValueError(f"MPC option catch_up_gain must be >= 0, got {opts.catch_up_gain!r}")
        if not opts.horizon_s >= opts.control_dt_s:
            raise ValueError(f"MPC horizon {opts.horizon_s!r} s is shorter than the control step {opts.control_dt_s!r} s")
        if (demand is None) == (foresight is None):
            raise ValueError("the MPC needs either the demand of the duty as planned or a provider, not both")
        self.opts, self.vehicle = opts, vehicle
        self.control_dt_s = opts.control_dt_s
        self.soc_end = terminal_soc(vehicle, opts)
        self.depot_charge = float(opts.depot_charge)   # read by ``ems.runs.Run.depot_charged``
        if foresight is None:
            foresight = DutyPreview(demand, self.soc_end, soc_plan, soc_plan_dt_s, hold_s=opts.control_dt_s,
                                    cap=traction_cap(vehicle, opts))
        self.foresight = foresight
        self.level = foresight.level
        self.name = {"full": "mpc"}.get(self.level, f"mpc-{self.level}")
        if math.isfinite(opts.horizon_s):
            horizon = opts.horizon_s
        elif foresight.known_s is not None:
            horizon = foresight.known_s + opts.coarse_s
        else:
            raise ValueError(f"MPC horizon 'duty': the {foresight.level!r} level does not know the duty's length")
        self.model = QpModel.for_vehicle(vehicle)
        self.horizon_s = horizon
        self.edges = horizon_edges(horizon, opts.control_dt_s, opts.fine_s, opts.coarse_s)
        self.qp = HorizonQp(vehicle, self.model, self.edges, tracking_pp=opts.tracking_pp, eps=opts.eps,
                            max_iter=opts.qp_max_iter)
        self.block_s = max(opts.block_s, opts.min_on_s)
        # a block started at a relaxed share s overshoots the relaxed plan by (1 - s) of a block's energy on
        # average; the reference is lowered by that so that the SOC oscillates around the optimum's
        self._rounding_offset = 0.5 * self.model.p_best_W * self.block_s / (vehicle.battery.capacity_J)
        left = self.edges[:-1]
        self._h = np.diff(self.edges)
        self._in_block = left < self.block_s - 1e-9
        ramp = vehicle.engine.ramp_up_Wps
        self._in_lead = left < self.model.p_max_W / ramp + opts.control_dt_s
        # the fallback stops its engine as the MPC does: no cool-down (``ems.rules.cooldown``)
        self.fallback_rule = BatteryPreferred.for_vehicle(vehicle, min_on_s=opts.min_on_s, soc_end=self.soc_end,
                                                          cooldown_s=0.0)
        self.log = MpcLog()
        self._warm = None
        self._commit_until = -math.inf

    # what the duty-preview levels (full, schedule) expose: their demand, its preview and clock
    @property
    def demand(self):
        return getattr(self.foresight, "demand", None)

    @property
    def preview(self):
        return getattr(self.foresight, "preview", None)

    @property
    def clock(self):
        return getattr(self.foresight, "clock", None)

    # --- the controller interface (sim.control) ------------------------------------------------------
    def parameters(self) -> MpcParams:
        return MpcParams(self.fallback_rule.parameters())

    def initial_state(self) -> np.ndarray:
        return initial_setpoints()  # with the trim flag: see "Driving the previewed run"

    def traction_cap_W(self, tau_s: float, v_mps: float) -> float:
        """A duty-preview provider's traction cap [W] for the next control step at reference time ``tau_s`` [s]
        and speed ``v_mps`` [m/s] (``ems.mpc.levels.DutyPreview.traction_cap_W``; see "Driving the previewed run")."""
        return self.foresight.traction_cap_W(tau_s, v_mps)

    def engine_on_at_start(self) -> bool:
        return False

    def soc_reference(self, tau_s: float) -> float:
        """The terminal reference at reference time ``tau_s`` [s] of a duty-preview level (the offline
        optimum's SOC, or the terminal SOC), lowered by the rounding's offset."""
        return self.foresight.soc_reference(tau_s) - self._rounding_offset

    def update(self, st, cs):
        t = float(st[S_T])
        soc = float(st[S_SOC])
        engine_on = st[S_ENGINE_ON] != 0.0
        cs[SP_FALLBACK] = 0.0
        if st[S_DUTY_DONE] != 0.0:  # charge to the terminal SOC at the best point (not for the depot), then finish
            charging = soc < self.soc_end - 1e-4 and not self.depot_charge
            cs[SP_ON], cs[SP_REQUEST] = float(charging), self.model.p_best_W
            cs[SP_SOC_CAP], cs[SP_FINISHED] = self.soc_end, float(not charging)
            cs[SP_TRAC_CAP] = NO_CAP_W
            return
        cs[SP_SOC_CAP] = 0.0
        hz = self.foresight.horizon(st, cs, self.edges, self.horizon_s)
        cs[SP_TRAC_CAP] = hz.traction_cap_W
        p_trac, p_aux, need_lo, need_hi = hz.p_trac_W, hz.p_aux_W, hz.need_lo_W, hz.need_hi_W
        left = self.edges[:-1]
        committed = left < (self._commit_until - t - 1e-9) if engine_on else np.zeros(len(left), dtype=bool)
        ref = hz.soc_ref - self._rounding_offset
        sol = self.qp.solve(soc, p_trac, p_aux, need_lo, committed, ref, self._warm)
        build, solve = sol.build_ms, sol.solve_ms
        if not sol.ok and self._warm is not None:  # a warm start can mislead ADMM: once more from cold
            self.log.retries += 1
            sol = self.qp.solve(soc, p_trac, p_aux, need_lo, committed, ref, None)
            build, solve = build + sol.build_ms, solve + sol.solve_ms
        self.log.qp_ms.append(build + solve)
        self.log.build_ms.append(build)
        self.log.solve_ms.append(solve)
        self.log.statuses[sol.status] += 1
        if not sol.ok:
            self.log.fallbacks.append((t, sol.status))
            cs[SP_FALLBACK] = 1.0
            self._warm = None
            return
        self._warm = self.qp.shifted(sol.x)
        h = self._h
        share = float(np.sum((h * sol.share)[self._in_block]) / np.sum(h[self._in_block]))
        must = bool(np.any((need_hi > MUST_ON_SHARE * sol.p_dis_W)[self._in_lead]))
        if engine_on and t < self._commit_until - 1e-9:
            on, req = True, sol.p_gen_W[0]
        else:
            on = must or share >= (self.opts.share_stay if engine_on else self.opts.share_on)
            if on and not engine_on and not must:
                on = self._block_fits(sol, soc, p_trac, p_aux, need_lo, ref)
            if on and not engine_on:
                self._commit_until = t + self.block_s
            req = max(self.model.p_best_W, sol.p_gen_W[0])
        cs[SP_ON], cs[SP_REQUEST], cs[SP_FINISHED] = float(on), float(req) if on else 0.0, 0.0

    def _block_fits(self, relaxed, soc, p_trac, p_aux, need_lo, soc_ref_end) -> bool:
        """Whether a block started now keeps the horizon's recuperation: the QP with the block committed
        (same preview, same terminal reference ``soc_ref_end``) sends no more to the braking resistor than
        the relaxed one (an unsolved check is a no)."""
        sol = self.qp.solve(soc, p_trac, p_aux, need_lo, self._in_block, soc_ref_end, relaxed.x)
        self.log.qp_ms[-1] += sol.build_ms + sol.solve_ms
        if not sol.ok:
            return False
        return float(np.sum(self._h * (sol.p_res_W - relaxed.p_res_W))) <= DUMP_TOL_J

    def report(self) -> dict:
        """The log's figures (``MpcLog.summary``) and the information level (``mpc_preview``)."""
        return {**self.log.summary(), "mpc_preview": self.level}


def mpc_for(vehicle, duty, options: MpcOptions | None = None, *, dt_s: float = 1.0, sim_dt_s: float = 0.1,
            plan=None, preview: str = "full") -> Mpc:
    """The MPC for ``duty`` at the information level ``preview`` (``ems.mpc.levels``; the same options at
    every level: its 120-s horizon and its rounding serve them all).

    ``full``: the preview from the reference run (``ems.optimal.demand``) and, unless the horizon covers the
    whole duty, the offline optimum's SOC trajectory as its terminal reference (``plan``: one already solved
    on the same demand). The optimum is ``ems.optimal.nlp.optimize``'s: the DP-seeded NLP, or the DP's own
    plan where IPOPT fails (its status in ``plan.status``), so that the reference exists wherever the DP
    finds a plan. ``schedule``: the preview from the schedule's ideal run (``ems.mpc.schedule``), the
    terminal SOC as the reference. ``none``: the forecast from the meters (``ems.mpc.forecast``)."""
    opts = options or MpcOptions()
    if not vehicle.battery.present:
        raise ValueError(f"vehicle {vehicle.name!r} has no battery: the MPC splits between engine and battery")
    if preview == "schedule":
        from ems.mpc.schedule import room_reference, schedule_demand
        demand = schedule_demand(vehicle, duty, dt_s, sim_dt_s=sim_dt_s)
        soc_end = terminal_soc(vehicle, opts)
        foresight = DutyPreview(demand, soc_end, room_reference(vehicle, demand, soc_end), hold_s=opts.control_dt_s,
                                cap=traction_cap(vehicle, opts), reach=best_point_reach(vehicle), level="schedule")
        return Mpc(vehicle, options=opts, foresight=foresight)
    if preview == "none":
        from ems.mpc.forecast import RecentDemand
        foresight = RecentDemand(vehicle, terminal_soc(vehicle, opts), opts.window_s, reach=best_point_reach(vehicle))
        return Mpc(vehicle, options=opts, foresight=foresight)
    if preview != "full":
        raise ValueError(f"unknown preview {preview!r} (known: {', '.join(LEVELS)})")
    from ems.optimal.demand import reference_demand
    from ems.optimal.nlp import optimize
    demand = reference_demand(vehicle, duty, dt_s, sim_dt_s=sim_dt_s) if plan is None else plan.demand
    if math.isfinite(opts.horizon_s) and plan is None:
        plan = optimize(vehicle, demand, _reference_options(opts))
    soc_plan = plan.soc if math.isfinite(opts.horizon_s) else None
    return Mpc(vehicle, demand, soc_plan, opts, soc_plan_dt_s=plan.dt_s if plan is not None else None)


def _reference_options(opts: MpcOptions):
    """The options of the offline optimum the full preview tracks: as shipped, or with a depot charge after
    the shift (``depot_charge``) its end SOC free (``ems.optimal.objective.DepotTerminal`` at no cost: the
    fuel objective leaves the rest to the grid), so that the MPC depletes the battery as that optimum does."""
    from ems.optimal.nlp import NlpOptions
    from ems.optimal.objective import DepotTerminal
    return NlpOptions(depot=DepotTerminal()) if opts.depot_charge else None


def mpc_report(vehicle, result, controller: Mpc) -> dict:
    """The run's MPC figures and its fuel at the start SOC with the recharge that makes it good
    (``ems.optimal.recharge.Recharge.keys``: ``fuel_soc_corrected_kg``, ``recharge_kg``, ``recharge_s``)."""
    from ems.optimal.recharge import run_keys
    rep = controller.report()
    rep.update(run_keys(result))
    return rep
