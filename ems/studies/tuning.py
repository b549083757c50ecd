"""Tuned on some duties, judged on others: the free parameters of the strategies a locomotive can run.

A strategy that has free parameters says which values are worth trying: its class's
``tuning_grid(vehicle) -> list[dict]`` (the rule-family strategies' classes, ``ems.registry``), or for the
MPC at every information level ``ems.mpc.options.tuning_grid(vehicle, preview)``, gives candidate option sets,
each a few values of its thresholds, gains or weights around the defaults. ``tune`` runs every
candidate of every such strategy on the *tuning* duties only, and keeps, per strategy, the candidate with
the least total fuel at the start SOC over those duties (``fuel_soc_corrected_kg``, ``ems.optimal.recharge``:
the figure every comparison uses, so that a candidate cannot win by ending emptier), among the candidates
that complete every tuning duty with the energy balance closed. The defaults are always a candidate, so
a tuned strategy never does worse than its defaults on the tuning duties.

``ems compare --tune-on DUTIES`` then judges every strategy with its tuned options on the other duties
(``--duty`` without the tuning ones): the figures of the judged duties were not seen by the tuning, which
is what a buyer of an on-board controller needs to know (how it does on a duty its setting-up never saw).

Why a grid and not an optimiser: each evaluation is a simulation of a whole duty whose fuel is a
piecewise-constant function of a threshold (an engine start moves or does not), so a gradient is of no
use and a derivative-free search would need as many runs as the grid for the two or three parameters each
strategy has; a grid is also reproducible and its every point is reported.

The MPC's candidates are its terminal SOC weight and its rounding's block (``ems.mpc.options.tuning_grid``:
the defaults and three others). What that costs: every candidate of every MPC level is a whole closed-loop
run of every tuning duty, 4 candidates x 3 levels x N tuning duties = 12 N MPC runs (tens of seconds each on
a shipped duty: 48 runs for four duties, some 15-20 CPU minutes), plus one NLP solve per tuning duty for the
full preview's terminal reference (solved once, shared by its candidates); the rules' grids are 12-18
candidates of runs of about a second. The plans and the bound have no free parameters; ``ecms``'s factor is
its duty's own (found offline), so it has no grid either.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass

from ems import registry


@dataclass(frozen=True)
class Candidate:
    vehicle: str      # the vehicle case file it runs on
    duty: str         # a tuning duty's case file
    strategy: str
    options: tuple    # the candidate's options as sorted (name, value) pairs (hashable, picklable)
    dt_s: float = 0.1
    step_s: float = 1.0   # the MPC's control step (``ems compare --step``)
    plan: object = None   # the full-preview MPC's terminal reference: the NLP plan of the duty (``tuning_plan``)


TUNED_FAMILIES = ("rule", "mpc")    # the families whose strategies have grids


def grid(strategy: str, vehicle) -> list[dict]:
    """The candidate option sets of ``strategy`` for ``vehicle`` (its class's ``tuning_grid``; the MPC's
    ``ems.mpc.options.tuning_grid`` at its level), the defaults ({}) first, each set once; [{}] for a strategy
    without free parameters or without a grid."""
    s = registry.get(strategy)
    if s.family == "mpc":
        from ems.mpc.options import tuning_grid
        candidates = tuning_grid(vehicle, s.preview)
    elif s.family == "rule":
        module, cls = s.controller.split(":")
        make = getattr(getattr(importlib.import_module(module), cls), "tuning_grid", None)
        candidates = make(vehicle) if make else []
    else:
        return [{}]
    out = [{}]
    for options in candidates:
        if options and options not in out:
            out.append(dict(options))
    return out


def tuning_plan(c: Candidate):
    """The NLP plan of a tuning duty (``ems.mpc.controller.mpc_for``'s: the DP-seeded NLP on the reference
    run's demand at the control step), the full-preview MPC's terminal reference for all its candidates;
    None where no plan is found (its candidates then fail on that duty)."""
    from dataclasses import replace

    from ems.optimal.demand import reference_demand
    from ems.optimal.nlp import NlpError, optimize
    from sim.cases.duties import load_duty
    from sim.cases.vehicles import load_vehicle
    vehicle = load_vehicle(c.vehicle)
    try:
        plan = optimize(vehicle, reference_demand(vehicle, load_duty(c.duty), c.step_s, sim_dt_s=c.dt_s))
    except (NlpError, ValueError):
        return None
    return replace(plan, stages={})


def _controller(c: Candidate, vehicle, duty):
    s = registry.get(c.strategy)
    if s.family != "mpc":
        return registry.make_controller(c.strategy, vehicle, **dict(c.options))
    from ems.mpc.controller import MpcOptions, mpc_for
    if s.preview == "full" and c.plan is None:
        raise ValueError("no NLP plan of the duty for the MPC's terminal reference")
    opts = MpcOptions(**{"control_dt_s": c.step_s, **dict(c.options)})
    return mpc_for(vehicle, duty, opts, dt_s=c.step_s, sim_dt_s=c.dt_s, plan=c.plan, preview=s.preview)


def run_candidate(c: Candidate) -> dict:
    """Simulate one candidate on one tuning duty: its fuel at the start SOC, or None where it did not
    complete the duty or its energy balance does not close (``ems.checks``)."""
    from ems.checks import balance_problem
    from ems.optimal.recharge import run_keys
    from sim.cases.duties import load_duty
    from sim.cases.vehicles import load_vehicle
    from sim.simulator import simulate
    vehicle = load_vehicle(c.vehicle)
    duty = load_duty(c.duty)
    try:
        controller = _controller(c, vehicle, duty)
        result = simulate(vehicle, duty, controller, dt_s=c.dt_s)
    except ValueError as exc:
        return {"fuel_kg": None, "why": str(exc)}
    summary = result.summary()
    problem = balance_problem(summary)
    if not summary["completed"] or problem:
        return {"fuel_kg": None, "why": problem or summary["status"]}
    return {"fuel_kg": float(run_keys(result)["fuel_soc_corrected_kg"]), "why": ""}


def tune(vehicle_file: str, baseline_file: str, duties: list[str], strategies, *, dt_s: float = 0.1,
         step_s: float = 1.0, workers: int | None = None, progress: bool = True) -> dict:
    """Every rule-family and MPC strategy of ``strategies`` tuned on ``duties`` (case files): ``{strategy:
    {"options": the best candidate's, "tune_fuel_kg": its total, "defaults_fuel_kg": the defaults' total,
    "candidates": [{"options", "fuel_kg" (None: failed somewhere), "failed_on"}]}}``. Strategies without a
    grid (the defaults their only candidate: the diesel's rule, ``ecms``, whose factor is the duty's own) are
    not run here and keep their defaults. ``step_s`` is the MPC's control step; the full-preview MPC's
    candidates of a duty start when that duty's NLP plan is in (``tuning_plan``, once per duty)."""
    from ems.studies.parallel import run_calls
    from sim.cases.vehicles import load_vehicle
    if not duties:
        raise ValueError("--tune-on: no tuning duty")
    grids = {}
    for s in strategies:
        if registry.get(s).family not in TUNED_FAMILIES:
            continue
        file = baseline_file if s in registry.on_baseline() else vehicle_file
        cands = grid(s, load_vehicle(file))
        if len(cands) > 1:
            grids[s] = (file, cands)

    def candidate(s, i, d, plan=None):
        file, cands = grids[s]
        return (run_candidate, Candidate(file, d, s, tuple(sorted(cands[i].items())), dt_s, step_s, plan))
    waiting = [s for s in grids if registry.get(s).preview == "full"]   # on the NLP plan of each duty
    # the plans first, so that the full preview's candidates run beside the others rather than after them
    calls = {("plan", d): (tuning_plan, Candidate(vehicle_file, d, waiting[0], (), dt_s, step_s))
             for d in (duties if waiting else ())}
    calls.update({(s, i, d): candidate(s, i, d) for s in grids if s not in waiting
                  for i in range(len(grids[s][1])) for d in duties})

    def follow_up(key, result):
        if key[0] != "plan":
            return {}
        return {(s, i, key[1]): candidate(s, i, key[1], result) for s in waiting for i in range(len(grids[s][1]))}
    results = run_calls(calls, workers=workers, desc="tuning", progress=progress, follow_up=follow_up)
    out = {}
    for s, (_, cands) in grids.items():
        rows = []
        for i, options in enumerate(cands):
            runs = {d: results[(s, i, d)] for d in duties}
            failed = [d for d, r in runs.items() if r["fuel_kg"] is None]
            rows.append({"options": options, "fuel_kg": None if failed else sum(r["fuel_kg"] for r in runs.values()),
                         "failed_on": failed})
        ok = [r for r in rows if r["fuel_kg"] is not None]
        best = min(ok, key=lambda r: r["fuel_kg"]) if ok else rows[0]
        out[s] = {"options": best["options"], "tune_fuel_kg": best["fuel_kg"], "defaults_fuel_kg": rows[0]["fuel_kg"],
                  "candidates": rows, "tune_duties": list(duties)}
    return out
