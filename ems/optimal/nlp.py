"""Fuel-optimal engine/battery split over a known duty: the DP's engine schedule, then one warm-started NLP.

Method
------
1. **Engine on/off from the DP** (``ems.optimal.dp``): global on its grid, with every start charged the fuel
   the simulator's start burns beyond the same energy at the best point (``ems.optimal.start_cost``), so that
   it plans no start the plant pays more for than it saves. The on/off decision is what an NLP cannot make
   (a relaxation, a rounding and a re-solve leave plans above the DP's and can fail outright); the DP makes
   it on its grid and never fails where a plan exists. It is solved on intervals of ``seed_dt_s`` (2 s; the
   demand's own if longer: ``ems.optimal.seed.coarsened``) and its plan repeated on the demand's intervals. The DP's error is the interpolation of its cost-to-go between
   SOC grid points, made once per interval, and it grows as the intervals shrink and the SOC moves less
   than a grid step in each: on the NLP's own short intervals the DP would choose its sequence from a
   blurred cost-to-go. A sequence in steps of a few seconds leaves the NLP little to lose (its powers are
   its own), and fewer intervals take less time.
2. **The sequence and the warm start** (``ems.optimal.seed``): the DP's runs, started earlier where the
   engine's ramp could not give at once what the DP's instant start gave; the powers kept above the fuel
   envelope's contact point where the DP ran above it; the DP's powers and SOC path as the initial point.
   With a depot charge after the shift (``NlpOptions.depot``) the DP and the NLP end anywhere up to the start
   SOC, the depot's grid energy their terminal cost (``ems.optimal.objective.DepotTerminal``).
3. **One fixed-sequence solve** of the NLP (``ems.optimal.split_problem``, the simulator's equations through
   CasADi, IPOPT with MUMPS): continuous powers instead of the DP's levels, the exact SOC dynamics instead
   of the interpolated grid, and the engine's ramp.

``fuel_kg`` is the plan's fuel from the generator set's own equations (``genset``) plus, per start, the start
cost beyond the NLP's own interval ramp (``start_cost_kg(vehicle, dt)``: mostly the rotor's spin-up): the
number the simulator's replay is checked against (``ems.optimal.plan_follower``). The DP's own figure is
``dp_fuel_kg``. ``fuel_relaxed_kg`` is None: there is no relaxed stage (the field and the JSON key
stay, for the scripts that read them).

What can go wrong, and what happens
-----------------------------------
* A demand above the engine plus the battery's largest discharge at any SOC: ``NlpError`` before any solve,
  with the time it happens.
* No plan on the DP's grid (a battery too small for the duty, a terminal SOC out of reach): ``NlpError``
  with the DP's status.
* IPOPT does not succeed, or its plan leaves more than 0.1 kWh of traction unserved: the result is the DP's
  own plan, with ``status`` "dp-fallback: <IPOPT's status>" and the IPOPT stage's figures in ``stages``;
  reported, never hidden, and not an exception that a caller (the MPC's terminal reference, a replay) dies of.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ems.optimal.demand import Demand
from ems.optimal.dp import DpError, DpOptions
from ems.optimal.dp import solve as dp_solve
from ems.optimal.objective import FUEL, DepotTerminal, Objective, split_cost_kg
from ems.optimal.seed import (
    coarsened,
    engine_sequence,
    refined,
    running_lower_bounds_W,
    warm_powers_W,
)
from ems.optimal.split_problem import P_SCALE_W, UNSERVED_TOL_J, NlpError, SplitProblem
from ems.optimal.start_cost import start_cost_kg
from sim.units import J_PER_KWH

__all__ = ["NlpError", "NlpOptions", "Plan", "SplitProblem", "optimize"]


@dataclass(frozen=True)
class NlpOptions:
    soc_end: float | None = None     # terminal SOC; None: equal to the start
    start_cost_kg: float | None = None  # fuel per start, DP and NLP alike (None: ``ems.optimal.start_cost``)
    min_on_s: float = 0.0            # shortest engine run and stop of the sequence (``ems.optimal.seed``)
    min_off_s: float = 0.0
    p_max_share: float = 0.97        # plans stay below this share of the generator set's maximum power
    max_iter: int = 1000
    tol: float = 1e-6
    jit: bool | None = None          # compile the NLP's functions (``ems.optimal.jit``; None: if a C compiler is found)
    dp: DpOptions = DpOptions(grid_tolerance=False)  # the DP that gives the sequence (its tolerance not needed)
    seed_dt_s: float = 2.0           # the DP's interval for the sequence (a whole multiple of the demand's; see above)
    sim_dt_s: float = 0.1            # the replay's simulator step, for the ramp's first interval
    ipopt: tuple = ()                # further IPOPT options as (name, value) pairs, e.g. (("print_level", 5),)
    objective: Objective = FUEL      # what the plan minimises, DP and NLP alike (``ems.optimal.objective``)
    depot: DepotTerminal | None = None  # a depot charge after the shift: the end SOC free up to the start


@dataclass
class Plan:
    """A fuel-optimal split, interval by interval (arrays of length N; ``soc`` has N + 1 points)."""
    dt_s: float
    t_s: np.ndarray
    on: np.ndarray
    p_gen_W: np.ndarray
    p_batt_W: np.ndarray
    p_res_W: np.ndarray
    p_aux_W: np.ndarray
    soc: np.ndarray
    fuel_kgps: np.ndarray            # the generator set's own fuel rate at the plan's power
    fuel_kg: float
    fuel_relaxed_kg: float | None    # None: no relaxed stage (module docstring)
    status: str                      # IPOPT's; "dp-fallback: <IPOPT's status>" for the DP's own plan
    iterations: int
    solve_s: float                   # DP and IPOPT together (``stages`` has each)
    build_s: float
    p_max_W: float                   # the plan's ceiling on the generator set's power
    stages: dict = field(default_factory=dict)   # "dp" and "ipopt": status, solve_s, fuel_kg, ...
    demand: Demand | None = None
    start_cost_kg: float = 0.0       # fuel per start in ``fuel_kg``
    dp_fuel_kg: float | None = None  # the DP's own figure for the same duty (its model, its start cost)
    seed_plan: object = None         # the DP's plan (``ems.optimal.dp.DpPlan``) that gave the sequence
    objective_kg: float | None = None  # the objective's figure (``ems.optimal.objective``), kg of fuel

    @property
    def steps(self) -> int:
        return len(self.t_s)

    @property
    def starts(self) -> int:
        return int(np.sum(np.diff(np.concatenate([[0.0], self.on])) > 0.5))

    @property
    def fallback(self) -> bool:
        """The DP's own plan, because IPOPT did not deliver one."""
        return self.status.startswith("dp-fallback")


def optimize(vehicle, demand: Demand, opts: NlpOptions | None = None, *, seed=None) -> Plan:
    """The DP's sequence, then one warm-started fixed-sequence NLP; see the module docstring. ``seed``: the DP's
    plan (``ems.optimal.dp.solve``) of the same demand, terminal SOC and start cost, if a caller has it already
    (the DP is then not solved again; a plan on coarser intervals is repeated on the demand's)."""
    opts = opts or NlpOptions()
    prob = SplitProblem(vehicle, demand, opts)
    try:
        prob.check_sources_suffice()
        dp_plan = refined(seed, demand) if seed is not None else _dp_seed(vehicle, demand, opts)
        return _seeded(prob, vehicle, demand, opts, dp_plan)
    finally:
        prob.release()


def _dp_seed(vehicle, demand, opts):
    """The DP's plan at the NLP's terminal SOC and start cost, solved on intervals of about ``opts.seed_dt_s``
    and repeated on the demand's own; no plan is an ``NlpError`` with the DP's status."""
    dp_opts = replace(opts.dp, soc_end=opts.soc_end, objective=opts.objective, depot=opts.depot,
                      start_cost_kg=opts.start_cost_kg if opts.start_cost_kg is not None else opts.dp.start_cost_kg)
    m = max(1, int(round(opts.seed_dt_s / demand.dt_s)))
    try:
        return refined(dp_solve(vehicle, coarsened(demand, m), dp_opts), demand)
    except DpError as exc:
        raise NlpError("DP seed", exc.status, str(exc), solver="DP") from None


def _seeded(prob, vehicle, demand, opts, dp_plan) -> Plan:
    """Sequence, bounds and warm start from ``dp_plan``, one solve, the plan (or the DP's on failure)."""
    dt = demand.dt_s
    on = engine_sequence(vehicle, dp_plan, prob.first_W, prob.up_W, opts.min_on_s, opts.min_off_s, prob.q_max_W)
    reach = prob.reach_W(on)
    q_lb = running_lower_bounds_W(dp_plan, on, reach, prob.f.p_convex_W) / P_SCALE_W
    x0 = prob.pack(warm_powers_W(dp_plan, on, reach), dp_plan.p_res_W, dp_plan.soc)
    stages = {"dp": {"status": "optimal", "solve_s": dp_plan.solve_s, "fuel_kg": dp_plan.fuel_kg,
                     "starts": dp_plan.starts, "start_cost_kg": dp_plan.start_cost_kg, "grid": dp_plan.grid},
              "sequence": {"starts": int(np.sum(np.diff(np.r_[0.0, on]) > 0.5)),
                           "on_added_s": float(np.sum((on > 0.5) & (dp_plan.on < 0.5)) * dt)}}
    try:
        x, info = prob.solve("fixed on/off", x0, on, q_lb)
    except NlpError as exc:
        stages["ipopt"] = exc.info
        return _fallback(prob, dp_plan, exc.status, stages)
    p_gen, p_batt, p_res, p_aux, soc, _, unserved = prob.unpack(x, on)
    stages["ipopt"] = info
    info.update(compile_wait_s=prob.compile_wait_s, compile_error=prob.compile_error)
    unserved_J = float(np.sum(unserved)) * dt
    if unserved_J > UNSERVED_TOL_J:
        info["unserved_kWh"] = unserved_J / J_PER_KWH
        return _fallback(prob, dp_plan, "demand_not_served", stages)
    per_start = opts.start_cost_kg if opts.start_cost_kg is not None else start_cost_kg(vehicle, dt, opts.sim_dt_s)
    true_rate = prob.true_fuel_rate(p_gen, on)
    starts = int(np.sum(np.diff(np.r_[0.0, on]) > 0.5))
    fuel = float(np.sum(true_rate) * dt) + starts * per_start
    info.update(fuel_kg=fuel, starts=starts)
    objective_kg = fuel + split_cost_kg(opts.objective, soc, on, dt)
    if opts.depot is not None:
        objective_kg += float(opts.depot.kg(soc[-1]))
    return Plan(dt_s=dt, t_s=demand.t_s, on=on, p_gen_W=p_gen * on, p_batt_W=p_batt, p_res_W=p_res, p_aux_W=p_aux,
                soc=soc, fuel_kgps=true_rate, fuel_kg=fuel, fuel_relaxed_kg=None, status=info["status"],
                iterations=info["iterations"], solve_s=dp_plan.solve_s + info["solve_s"], build_s=prob.build_s,
                p_max_W=prob.p_max, stages=stages, demand=demand, start_cost_kg=per_start, dp_fuel_kg=dp_plan.fuel_kg,
                seed_plan=dp_plan, objective_kg=objective_kg)



def _fallback(prob, dp_plan, status, stages) -> Plan:
    """The DP's own plan in the shape of a ``Plan``, its status saying why."""
    ipopt = stages["ipopt"]
    return Plan(dt_s=dp_plan.dt_s, t_s=dp_plan.t_s, on=dp_plan.on, p_gen_W=dp_plan.p_gen_W, p_batt_W=dp_plan.p_batt_W,
                p_res_W=dp_plan.p_res_W, p_aux_W=dp_plan.p_aux_W, soc=dp_plan.soc, fuel_kgps=dp_plan.fuel_kgps,
                fuel_kg=dp_plan.fuel_kg, fuel_relaxed_kg=None, status=f"dp-fallback: {status}",
                iterations=ipopt["iterations"], solve_s=dp_plan.solve_s + ipopt["solve_s"], build_s=prob.build_s,
                p_max_W=dp_plan.p_max_W, stages=stages, demand=dp_plan.demand, start_cost_kg=dp_plan.start_cost_kg,
                dp_fuel_kg=dp_plan.fuel_kg, seed_plan=dp_plan, objective_kg=dp_plan.objective_kg)
