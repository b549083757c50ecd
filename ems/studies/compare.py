"""``ems compare``: every strategy against the optimum, duty by duty.

For each duty the hybrid vehicle runs the rule strategies (``diesel-preferred``, ``battery-preferred``,
``ems.rules``), the MPC at each information level (``ems.mpc.levels``: ``mpc`` with the duty as planned,
``mpc-schedule`` with the list of moves, ``mpc-none`` without preview) and the two offline optima replayed in
the simulator (``nlp``, ``ems.optimal.nlp``; ``dp``, ``ems.optimal.dp``); the baseline vehicle (the diesel 744)
runs ``conventional``; and the lower bound (``ems.optimal.bound``) says what no strategy can beat. The runs are independent except that the
full-preview MPC's terminal reference is the NLP plan of its duty, so that MPC of a duty starts as soon as
that plan is in (``ems.studies.parallel.run_calls``); the other levels need no plan.

What a row of the comparison is
-------------------------------
Every row except ``bound`` is a run of the simulator at the plant step ``dt_s`` (0.1 s), with its fuel,
its duration (the duty's end, ``sim.results``), end SOC, engine starts, on-time and idle time. The fuel
is also given at the start SOC (``fuel_soc_corrected_kg``: the run's fuel plus ``recharge_kg``, the fuel of
the simulator's recharge of its SOC deficit after the run, aux running, engine started and held at the best
point, or minus the credit of a surplus, ``ems.optimal.recharge``; ``recharge_s`` how long that recharge ran),
the figure every comparison uses, since the strategies end at different SOCs. ``nlp`` and ``dp`` are the plans as the plan follower
(``ems.optimal.plan_follower``) executes them; the optimiser's own figure, at the start SOC, is in
``optimiser_kg``. The gaps are taken against the lower bound and against the DP optimum (the DP's own
figure at the start SOC: the best any plan on its grid achieves), in per cent of those; the ``dp`` row's
gap to the DP is its replay error.

The optima (NLP, DP, bound) and the MPC's preview are for the trajectory the train control drives in the
battery-preferred run (``ems.optimal.demand``); the rules' and the MPC's runs drive their own, which differs by
the power limits only (the reported ``time_lost_s``). The ``bound`` row bounds the reference trajectory up to
the duty's end at the start SOC; every simulated run is also set against the bound of its own trajectory
and end SOC (``own_bound_kg``, ``gap_own_bound_pct``: no split of what that run drove can burn less), and
each duty's rows give its gap ladder (``ems.studies.ladder``).

Every simulator row also carries the battery's wear from its whole SOC trace (``ems.economics.battery_wear_keys``,
computed in the worker, which has the trace); ``ems compare`` then prices every row as a shift and sets the
hybrid rows against the diesel's (``ems.economics.add_costs``: cost per shift and per year, battery life, CO2,
the rebuild's payback).

Choices made here (also in the report):

* the decision interval ``step_s`` of the NLP and the DP and the MPC's control step is one
  option (1 s by default); the bound works on every plant step whatever the decision interval
  (``ems.optimal.bound``);
* a strategy that fails (the solver's status, a duty it cannot complete) is a row with its status and
  no numbers, the others still run, and the command exits with 1;
* the power-split figure shows the best and the worst strategy among those with a battery (the diesel's
  split is all engine); "best" is the least fuel at the start SOC among the simulator runs.

Duties as they really happen (``Setup.perturb``, ``ems compare --perturb``)
--------------------------------------------------------------------------
With perturbations (``sim.cases.perturbations``, applied in turn as ``ems simulate --perturb`` does) every
duty is also run as it really happens, as a case of its own (named as the perturbed duty,
``duty5+heavier+extra-stop``). Every strategy runs that duty: the rules, ``ecms`` and ``a-ecms`` decide from
what the locomotive sees (``ecms``'s factor is still found on the duty as planned, as in ``ems simulate``);
the MPC at each level is built on the duty as planned (its preview, its schedule, the full level's NLP plan
of the planned duty as its terminal reference) and run on the perturbed one. The plans (``nlp``, ``dp``)
and the bound are solved on the duty as run: they are the hindsight yardstick of what the perturbed duty
could have cost, not something a locomotive could have planned. Then every duty and row of the
comparison carries ``perturbation``: the perturbations' names joined by ``+``, ``""`` for the duty as
planned; ``summary`` stays over the duties as planned and ``summary_perturbed`` is over the perturbed
ones. A comparison without perturbations has no such keys.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ems import registry
from ems.studies.ladder import ladder

STRATEGIES = registry.names()
RULES = registry.hybrid_rules()          # the rule-family strategies of the hybrid vehicle
PAPER_RULES = registry.paper_rules()     # the paper's rules of the hybrid (the ladder's "best rule", ``ems sweep``'s default)
ON_BASELINE = registry.on_baseline()     # run on the baseline vehicle (no battery)
# the channels the figures use, logged every ``SERIES_DT_S`` (full runs at 0.1 s are 40 MB per duty)
SERIES_CHANNELS = ("t_s", "v_mps", "soc", "P_gen_dc_W", "P_batt_W", "P_trac_dc_W", "P_aux_W", "P_res_W",
                   "n_eng_rpm", "M_eng_Nm", "engine_on", "fuel_kg")
SERIES_DT_S = 1.0


@dataclass(frozen=True)
class Setup:
    """What every run of a comparison shares."""
    vehicle: str                 # the hybrid vehicle's case file
    baseline: str                # the conventional vehicle's case file (for ``conventional``)
    dt_s: float = 0.1            # plant step
    step_s: float = 1.0          # decision interval of the optimisers and control step of the MPC
    own_bounds: bool = True      # every run also against the bound of its own trajectory (2-5 s a run)
    options: dict = field(default_factory=dict)  # strategy -> its options (the rules', ECMS's, the MPC's; tuned ones)
    perturb: tuple = ()          # every duty also run as it really happens with these (module docstring)


@dataclass(frozen=True)
class Task:
    setup: Setup
    duty: str                    # duty case file
    strategy: str
    plan: object = None          # the NLP plan of the duty as planned (for the MPC's terminal reference)
    perturb: tuple = ()          # run the duty as it really happens (``sim.cases.perturbations.perturbed``); () as planned


def parse_strategies(text: str) -> tuple[str, ...]:
    """``"mpc,nlp"`` -> the strategies in the canonical order; a name not known is a ValueError."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in STRATEGIES]
    if unknown or not names:
        raise ValueError(f"--strategies: unknown strategy {', '.join(map(repr, unknown)) or repr(text)} "
                         f"(known: {', '.join(STRATEGIES)})")
    return tuple(s for s in STRATEGIES if s in names)


# ---- one task (runs in a worker process) ----------------------------------------------------------
def run_task(task: Task) -> dict:
    """Run one strategy on one duty (as it really happens with ``task.perturb``); returns {"duty", "strategy",
    "row", "series", "plan_soc", "plan"}, "duty" the name of the duty as run."""
    from ems.optimal.bound import BoundError
    from ems.optimal.dp import DpError
    from ems.optimal.nlp import NlpError
    from sim.cases.duties import load_duty
    from sim.cases.vehicles import load_vehicle
    t0 = time.perf_counter()
    setup = task.setup
    vehicle = load_vehicle(setup.baseline if task.strategy in ON_BASELINE else setup.vehicle)
    duty = as_run(load_duty(task.duty), task.perturb)
    out = {"duty": duty.name, "strategy": task.strategy, "series": None, "plan_soc": None, "plan": None}
    try:
        out.update(_runner(task.strategy)(task, vehicle, duty))
    except (NlpError, DpError, BoundError, ValueError) as exc:
        out["row"] = failed_row(task.strategy, vehicle.name, str(exc))
    out["row"]["compute_s"] = time.perf_counter() - t0
    return out


def as_run(duty, perturb: tuple):
    """``duty`` as it really happens with the perturbations ``perturb`` (``sim.cases.perturbations``), or
    itself."""
    from sim.cases.perturbations import perturbed
    return perturbed(duty, *perturb)


def _as_planned(task, duty):
    """The duty as planned of ``task``, whose ``duty`` is as run: what the controllers are built on."""
    if not task.perturb:
        return duty
    from sim.cases.duties import load_duty
    return load_duty(task.duty)


def failed_row(strategy, vehicle_name, why) -> dict:
    return {"strategy": strategy, "vehicle": vehicle_name, "completed": False, "status": f"failed: {why}"}


def _run_row(strategy, vehicle, result) -> dict:
    """The row of a simulator run."""
    from ems.optimal.recharge import after_run
    s = result.summary()
    return {"strategy": strategy, "vehicle": s["vehicle"], "completed": s["completed"], "status": s["status"],
            "fuel_kg": s["fuel_kg"], "fuel_l": s["fuel_l"], **after_run(result).keys(s["fuel_kg"]),
            "duration_min": s["duration_s"] / 60.0, "after_duty_min": s["after_duty_s"] / 60.0,
            "soc_end": s["soc_end"], "engine_starts": s["engine_starts"], "engine_on_min": s["engine_on_s"] / 60.0,
            "idle_min": s["idle_s"] / 60.0, "time_lost_s": s["time_lost_s"],
            "energy_balance_rel": s["energy_balance_rel"]}


def thin_series(result) -> dict:
    """The figures' channels at about ``SERIES_DT_S``."""
    every = max(1, int(round(SERIES_DT_S / (result.dt_s * result.log_every))))
    s = result.series
    return {name: np.asarray(s[name][::every]) for name in SERIES_CHANNELS}


def own_bound(vehicle, result) -> dict:
    """The bound of the run's own trajectory and end SOC (``ems.optimal.bound.run_bound``) and the run's gap
    to it; nothing for a vehicle without a battery (its split is all engine) or a run that did not complete."""
    from ems.optimal.bound import BoundError, run_bound
    if not vehicle.battery.present or not result.completed:
        return {}
    try:
        b = run_bound(result)
    except BoundError as exc:
        return {"own_bound_status": str(exc)}
    fuel = result.summary()["fuel_kg"]
    return {"own_bound_kg": b.lower_bound_kg, "gap_own_bound_pct": gap_pct(fuel, b.lower_bound_kg),
            "own_bound_trajectory": b.trajectory}


def _simulated(task, strategy, vehicle, result, **extra) -> dict:
    """The row and the figures' series of a simulator run; a run whose energy balance does not close
    (``ems.checks.balance_problem``) is a ValueError, so that it becomes a failed row (``run_task``)."""
    from ems.checks import balance_problem
    problem = balance_problem(result.summary())
    if problem:
        raise ValueError(problem)
    from ems.economics import result_wear_keys
    row = _run_row(strategy, vehicle, result)
    row.update(result_wear_keys(result, row["recharge_s"]))   # the battery's wear (no prices: ems.economics)
    row.update(extra)
    if task.setup.own_bounds:
        row.update(own_bound(vehicle, result))
    return {"row": row, "series": thin_series(result)}


def _rule(task, vehicle, duty):
    from sim.simulator import simulate
    options = task.setup.options.get(task.strategy, {})
    # built on the duty as planned (``ecms``'s factor), run on the duty as run
    controller = registry.make_controller(task.strategy, vehicle, duty=_as_planned(task, duty), dt_s=task.setup.dt_s,
                                          **options)
    result = simulate(vehicle, duty, controller, dt_s=task.setup.dt_s)
    return _simulated(task, task.strategy, vehicle, result, **registry.controller_keys(controller),
                      **({"options": options} if options else {}))


def _demand(task, vehicle, duty):
    from ems.optimal.demand import reference_demand
    return reference_demand(vehicle, duty, task.setup.step_s, sim_dt_s=task.setup.dt_s)


def _replayed(task, vehicle, duty, plan, optimiser_kg, **extra):
    from ems.optimal.plan_follower import PlanFollower, replay_report
    from sim.simulator import simulate
    result = simulate(vehicle, duty, PlanFollower.from_plan(plan, vehicle, name=task.strategy), dt_s=task.setup.dt_s)
    from ems.checks import replay_warning
    rep = replay_report(plan, result)
    warning = replay_warning(optimiser_kg, rep["replay_error_start_soc_pct"])
    if warning:  # the optimiser's figure is not what the locomotive burns: said beside the row
        extra["warning"] = warning
    out = _simulated(task, task.strategy, vehicle, result, optimiser_kg=optimiser_kg,
                     replay_error_pct=rep["replay_error_pct"],
                     replay_error_start_soc_pct=rep["replay_error_start_soc_pct"], **extra)
    out["plan_soc"] = (np.arange(len(plan.soc)) * plan.dt_s, np.asarray(plan.soc))
    return out


def _nlp(task, vehicle, duty):
    from ems.optimal.nlp import optimize
    from ems.optimal.recharge import at_soc
    plan = optimize(vehicle, _demand(task, vehicle, duty))
    at_start = plan.fuel_kg + at_soc(vehicle, float(plan.soc[-1]), engine_on=bool(plan.on[-1] > 0.5),
                                     dt_s=task.setup.dt_s).kg
    out = _replayed(task, vehicle, duty, plan, at_start, solver_status=plan.status, solve_s=plan.solve_s,
                    optimiser_starts=plan.starts)
    out["plan"] = replace(plan, stages={})
    return out


def _dp(task, vehicle, duty):
    from ems.optimal.dp import solve
    plan = solve(vehicle, _demand(task, vehicle, duty))
    return _replayed(task, vehicle, duty, plan, plan.fuel_soc_corrected_kg, solve_s=plan.solve_s,
                     optimiser_starts=plan.starts, grid_tolerance_kg=plan.grid_tolerance_kg)


def _bound(task, vehicle, duty):
    from ems.optimal.bound import reference_bound
    from ems.optimal.demand import reference_run
    b = reference_bound(reference_run(vehicle, duty, sim_dt_s=task.setup.dt_s))
    return {"row": {"strategy": "bound", "vehicle": vehicle.name, "completed": True, "status": b.status,
                    "fuel_soc_corrected_kg": b.lower_bound_kg, "optimiser_kg": b.lower_bound_kg,
                    "solve_s": b.solve_s, "certified": b.certified, "trajectory": b.trajectory}}


def _mpc(task, vehicle, duty):
    """An MPC strategy at its information level (``ems.registry``: ``preview``) with its options
    (``Setup.options``: ``ems.mpc.controller.MpcOptions`` fields, the tuned ones), built on the duty as
    planned and run on the duty as run; the full preview takes the planned duty's NLP plan as its terminal
    reference when that was solved here (``task.plan``)."""
    from ems.mpc.controller import MpcOptions, mpc_for, mpc_report
    from sim.simulator import simulate
    options = task.setup.options.get(task.strategy, {})
    opts = MpcOptions(**{"control_dt_s": task.setup.step_s, **options})
    preview = registry.get(task.strategy).preview
    controller = mpc_for(vehicle, _as_planned(task, duty), opts, dt_s=task.setup.step_s, sim_dt_s=task.setup.dt_s,
                         plan=task.plan if preview == "full" else None, preview=preview)
    result = simulate(vehicle, duty, controller, dt_s=task.setup.dt_s)
    rep = mpc_report(vehicle, result, controller)
    return _simulated(task, task.strategy, vehicle, result, mpc_fallbacks=rep["mpc_fallbacks"],
                      qp_median_ms=rep["qp_median_ms"], qp_p99_ms=rep["qp_p99_ms"], mpc_steps=rep["mpc_steps"],
                      **({"options": options} if options else {}))


_RUNNERS = {"nlp": _nlp, "dp": _dp, "bound": _bound}
# the order in which a duty's tasks are started: the long ones first, so that two workers finish together
_START_ORDER = ("nlp", "dp") + registry.names("mpc") + ("bound",) + tuple(reversed(registry.names("rule")))


def _runner(strategy):
    """How a task of ``strategy`` is run: every rule-family strategy alike, every MPC alike, the others by
    name."""
    family = registry.get(strategy).family
    return _rule if family == "rule" else _mpc if family == "mpc" else _RUNNERS[strategy]


# ---- the whole comparison ------------------------------------------------------------------------
def cases_of(duties: list[str], perturb: tuple = ()) -> list:
    """The cases of a comparison: every duty file as planned, then, with ``perturb``, every one as it really
    happens, ``(file, perturb)``."""
    return list(duties) + ([(d, tuple(perturb)) for d in duties] if perturb else [])


def split_case(case) -> tuple[str, tuple]:
    """(duty file, perturbations) of a case (``cases_of``)."""
    return (case, ()) if isinstance(case, str) else case


def tasks_for(setup: Setup, duties: list[str], strategies: tuple[str, ...]) -> dict:
    """Every (case, strategy) task that can start at once (``cases_of``: each duty as planned and, with
    ``setup.perturb``, as it really happens); the MPC waits for its planned duty's NLP if that runs."""
    calls = {}
    for strategy in _START_ORDER:
        if strategy not in strategies or (strategy == "mpc" and "nlp" in strategies):
            continue
        for case in cases_of(duties, setup.perturb):
            duty, perturb = split_case(case)
            calls[(case, strategy)] = (run_task, Task(setup, duty, strategy, perturb=perturb))
    return calls


def compare(setup: Setup, duties: list[str], strategies: tuple[str, ...] = STRATEGIES, *,
            workers: int | None = None, progress: bool = True) -> dict:
    """Run the comparison; returns the results object (``tabulate``) with the series for the figures."""
    from ems.studies.parallel import run_calls

    def follow_up(key, result):
        case, strategy = key
        if strategy == "nlp" and "mpc" in strategies and isinstance(case, str):
            # the plan of the duty as planned: the terminal reference of its MPC as planned and as run
            return {(c, "mpc"): (run_task, Task(setup, case, "mpc", plan=result["plan"], perturb=split_case(c)[1]))
                    for c in cases_of([case], setup.perturb)}
        return {}
    t0 = time.perf_counter()
    results = run_calls(tasks_for(setup, duties, strategies), workers=workers, desc="ems compare",
                        progress=progress, follow_up=follow_up)
    table = tabulate(results, cases_of(duties, setup.perturb), strategies)
    table["setup"] = {"vehicle": setup.vehicle, "baseline": setup.baseline, "dt_s": setup.dt_s,
                      "step_s": setup.step_s, "strategies": list(strategies), "wall_s": time.perf_counter() - t0}
    if setup.perturb:
        table["setup"]["perturb"] = list(setup.perturb)
    return table


def gap_pct(x, ref):
    if x is None or ref is None or not (ref > 0):
        return None
    return 100.0 * (x / ref - 1.0)


def tabulate(results: dict, duties: list, strategies: tuple[str, ...]) -> dict:
    """Rows per duty in the strategies' order with the gaps to the bound and to the DP, best and worst
    strategy, and the summary over duties. ``duties``: the cases (``cases_of``: duty files, and ``(file,
    perturbations)`` for a duty as it really happens); ``results``: ``{(case, strategy): run_task's output}``.
    With any perturbed case every duty and row carries ``perturbation`` (module docstring) and the perturbed
    duties are summarised apart (``summary_perturbed``)."""
    out = {"duties": [], "series": {}, "plans": {}}
    perturbed = any(not isinstance(c, str) for c in duties)
    for case in duties:
        duty, perturb = split_case(case)
        runs = {s: results[(case, s)] for s in strategies if (case, s) in results}
        name = next(iter(runs.values()))["duty"]
        rows = [dict(runs[s]["row"]) for s in strategies if s in runs]
        by = {r["strategy"]: r for r in rows}
        bound = by.get("bound", {}).get("fuel_soc_corrected_kg")
        dp = by.get("dp", {}).get("optimiser_kg")
        for r in rows:
            x = r.get("fuel_soc_corrected_kg")
            r["gap_bound_pct"], r["gap_dp_pct"] = gap_pct(x, bound), gap_pct(x, dp)
            if perturbed:
                r["perturbation"] = "+".join(perturb)
        ranked = sorted((r for r in rows if r["strategy"] != "bound" and r.get("completed")
                         and r.get("fuel_soc_corrected_kg") is not None), key=lambda r: r["fuel_soc_corrected_kg"])
        split = [r["strategy"] for r in ranked if r["strategy"] not in ON_BASELINE]
        out["duties"].append({"duty": name, "file": duty, "rows": rows, "bound_kg": bound, "dp_kg": dp,
                              "ladder": ladder(rows, PAPER_RULES),
                              "best": ranked[0]["strategy"] if ranked else None,
                              "best_split": split[0] if split else None,
                              "worst_split": split[-1] if split else None,
                              **({"perturbation": "+".join(perturb)} if perturbed else {})})
        out["series"][name] = {s: runs[s]["series"] for s in runs if runs[s]["series"] is not None}
        out["plans"][name] = {s: runs[s]["plan_soc"] for s in runs if runs[s]["plan_soc"] is not None}
    out["summary"] = summarise([d for d in out["duties"] if not d.get("perturbation")], strategies)
    if perturbed:
        out["summary_perturbed"] = summarise([d for d in out["duties"] if d["perturbation"]], strategies)
    return out


def summarise(duties: list[dict], strategies) -> dict:
    """Per strategy over the duties: total fuel at the start SOC, mean and worst gap to the bound and to
    the DP, how often it was the best of all runs; every duty's numbers must be there to total them."""
    summary = {}
    for s in strategies:
        rows = [next((r for r in d["rows"] if r["strategy"] == s), None) for d in duties]
        ok = [r for r in rows if r is not None and r.get("completed") and r.get("fuel_soc_corrected_kg") is not None]
        complete = len(ok) == len(duties)
        gb = [r["gap_bound_pct"] for r in ok if r.get("gap_bound_pct") is not None]
        gd = [r["gap_dp_pct"] for r in ok if r.get("gap_dp_pct") is not None]
        summary[s] = {
            "duties_completed": len(ok), "duties": len(duties),
            "total_fuel_soc_corrected_kg": sum(r["fuel_soc_corrected_kg"] for r in ok) if complete else None,
            "mean_gap_bound_pct": float(np.mean(gb)) if gb else None,
            "max_gap_bound_pct": float(np.max(gb)) if gb else None,
            "mean_gap_dp_pct": float(np.mean(gd)) if gd else None,
            "best_on": [d["duty"] for d in duties if d["best"] == s],
        }
    return summary
