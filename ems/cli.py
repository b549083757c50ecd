"""Command line: ``ems compare`` (every strategy against the optimum: the main job), ``ems simulate`` (one
run), ``ems optimize`` (the optimal split of a duty) and ``ems reproduce`` (the paper's study).

Bad input (a missing or malformed case file, an unknown strategy, a bad option value) is reported as
one line on stderr naming the file, the field and the value, with exit code 2 and no traceback.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ems.studies.compare import STRATEGIES as COMPARE_STRATEGIES
from sim.cases.errors import CaseError


class UsageError(ValueError):
    """An option value is wrong."""


class SolverError(RuntimeError):
    """An optimiser gave no usable answer (its status is in the message)."""


def _number(name, *, lower, strict, integer=False):
    """argparse type: a finite number above ``lower`` (``strict``: not equal to it)."""
    kind = "a whole number" if integer else "a number"
    def parse(text):
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be {kind}, got {text!r}") from None
        if not (math.isfinite(v) and (v > lower if strict else v >= lower)):
            raise argparse.ArgumentTypeError(f"{name} must be {'>' if strict else '>='} {lower:g}, got {text!r}")
        return v
    return parse


def _positive(name):
    return _number(name, lower=0, strict=True)


def _nonnegative(name):
    return _number(name, lower=0, strict=False)


def _count_named(name):
    return _number(name, lower=1, strict=False, integer=True)


_count = _count_named("--log-every")


def _horizon(text):
    """argparse type of --horizon: seconds > 0, or 'duty' (also 'inf') for the whole duty."""
    if text.strip().lower() in ("duty", "inf"):
        return math.inf
    return _positive("--horizon")(text)


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints usage too; keep it to one line)
        sys.stderr.write(f"ems: error: {message}\n")
        raise SystemExit(2)


def build_parser():
    p = _Parser(prog="ems", description="Energy management of hybrid shunting locomotives")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("simulate", help="simulate one duty with one vehicle and strategy")
    s.add_argument("--vehicle", default="cases/vehicles/loco744.toml", help="vehicle case (TOML)")
    s.add_argument("--duty", default="cases/duties/duty5.toml", help="duty case (TOML, or a CSV speed trace)")
    s.add_argument("--strategy", default="conventional", help="energy-management strategy")
    s.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                   help="strategy option, e.g. soc_start=0.4 or min_on_s=300 (repeatable)")
    s.add_argument("--horizon", type=_horizon, default=None,
                   help="mpc: preview horizon [s] (default 120; 'duty' for the whole duty)")
    s.add_argument("--perturb", action="append", default=[], choices=["heavier", "extra-stop", "longer-dwells"],
                   help="mpc, rules: run a perturbed duty (+20 %% hauled mass, an unplanned 120 s stop, dwells "
                        "+50 %%); the MPC still previews the duty as planned (repeatable)")
    s.add_argument("--repeat", type=_count_named("--repeat"), default=1, metavar="N",
                   help="the duty N times in a row (a shift), the train returning to the start in between")
    s.add_argument("--dt", type=_positive("--dt"), default=0.1, help="time step [s] (default 0.1)")
    s.add_argument("--log-every", type=_count, default=1, help="log every N-th step (default 1; a long run "
                                                                  "keeps memory in proportion to the rows logged)")
    s.add_argument("--out", help="folder for the time series (CSV) and figures")
    s.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")

    o = sub.add_parser("optimize", help="fuel-optimal engine/battery split of a known duty, replayed in the simulator")
    o.add_argument("--vehicle", default="cases/vehicles/hybrid744.toml", help="vehicle case (TOML, with a battery)")
    o.add_argument("--duty", default="cases/duties/duty5.toml", help="duty case")
    o.add_argument("--method", default="nlp", choices=["nlp", "dp", "bound"],
                   help="nlp: CasADi + IPOPT (default); dp: dynamic programming; bound: certified lower bound (LP)")
    o.add_argument("--soc-points", type=_count_named("--soc-points"), default=601, help="dp: SOC grid points")
    o.add_argument("--levels", type=_count_named("--levels"), default=51, help="dp: engine power levels")
    o.add_argument("--dt", type=_positive("--dt"), default=1.0, help="decision interval [s] (default 1)")
    o.add_argument("--soc-end", type=_positive("--soc-end"), default=None, help="terminal SOC (default: the start)")
    o.add_argument("--min-on", type=_nonnegative("--min-on"), default=0.0, help="minimum engine on-time [s]")
    o.add_argument("--min-off", type=_nonnegative("--min-off"), default=0.0, help="minimum engine off-time [s]")
    o.add_argument("--start-cost", type=_nonnegative("--start-cost"), default=None,
                   help="fuel cost of a start [kg] (default: the rotor spin-up, about 4 g)")
    o.add_argument("--out", help="folder for the plan (CSV) and figures")
    o.add_argument("--json", action="store_true", help="print one JSON object")

    c = sub.add_parser("compare", help="every strategy against the optimum, duty by duty: report, tables, figures")
    c.add_argument("--vehicle", default="cases/vehicles/hybrid744.toml", help="hybrid vehicle case (TOML)")
    c.add_argument("--baseline", default="cases/vehicles/loco744.toml",
                   help="vehicle of the conventional strategy (default the diesel 744)")
    c.add_argument("--duty", nargs="+", action="extend", default=None, metavar="FILE",
                   help="duty cases (default cases/duties/duty5.toml); e.g. --duty cases/duties/*.toml")
    c.add_argument("--strategies", default=",".join(COMPARE_STRATEGIES),
                   help=f"comma-separated (default all: {','.join(COMPARE_STRATEGIES)})")
    c.add_argument("--out", default="reports", help="report folder (default reports)")
    c.add_argument("--dt", type=_positive("--dt"), default=0.1, help="plant step [s] (default 0.1)")
    c.add_argument("--step", type=_positive("--step"), default=1.0,
                   help="decision interval of NLP, DP and bound, control step of the MPC [s] (default 1)")
    c.add_argument("--workers", type=_count_named("--workers"), default=None, help="processes (default: all cores)")
    c.add_argument("--json", action="store_true", help="print the results object (results.json) instead")

    r = sub.add_parser("reproduce", help="the paper's study: 3 variants x 8 duties, report beside the paper's figures")
    r.add_argument("--cases", default="cases", help="case folder with vehicles/ and duties/ (default cases)")
    r.add_argument("--out", default="reports/paper", help="report folder (default reports/paper)")
    r.add_argument("--dt", type=_positive("--dt"), default=0.1, help="time step [s] (default 0.1)")
    r.add_argument("--workers", type=_count_named("--workers"), default=None, help="processes (default: all cores)")
    r.add_argument("--json", action="store_true", help="print the whole table as one JSON object")
    _sweep_parser(sub)
    return p


def _fmt(x, unit="", digits=1):
    return "n/a" if x is None else f"{x:.{digits}f}{unit}"


def print_summary(result, out=sys.stdout):
    s = result.summary()
    eb = result.energy_balance()
    w = out.write
    w(f"{s['vehicle']} on {s['duty']} with {s['strategy']}: "
      f"{'completed' if s['completed'] else 'NOT completed (' + s['status'] + ')'}\n")
    w(f"  capable of the duty : time lost {s['time_lost_s']:.1f} s (worst: {s['time_lost_where']}); "
      f"traction power-limited for {s['traction_limited_s']:.1f} s\n")
    w(f"  fuel                : {s['fuel_l']:.2f} l = {s['fuel_kg']:.2f} kg\n")
    w(f"  duration            : {s['duration_s'] / 60:.1f} min (+ {s['after_duty_s'] / 60:.1f} min after the duty); "
      f"moving {100 * s['moving_share']:.0f} % of it\n")
    w(f"  engine              : on {s['engine_on_s'] / 60:.1f} min, idling {s['idle_s'] / 60:.1f} min, "
      f"{s['engine_starts']} starts, peak {s['peak_engine_kW']:.0f} kW\n")
    if s["soc_start"] is not None:
        w(f"  battery             : SOC {100 * s['soc_start']:.1f} % -> {100 * s['soc_end']:.1f} % "
          f"({s['battery_energy_change_kWh']:+.2f} kWh), peaks {s['peak_battery_discharge_kW']:.0f} kW discharge, "
          f"{s['peak_battery_charge_kW']:.0f} kW charge\n")
    w(f"  braking             : recuperated {s['recuperated_kWh']:.2f} kWh (DC), resistor {s['resistor_kWh']:.2f} kWh, "
      f"mechanical {s['mechanical_brake_kWh']:.2f} kWh\n")
    w("  energy balance [kWh]:\n")
    for name, val in eb["terms_kWh"].items():
        w(f"    {name:<22s} {val:12.3f}\n")
    w(f"    {'residual':<22s} {eb['residual_kWh']:12.3e}  (relative {eb['relative_residual']:.1e})\n")
    w(f"  {s['steps']} steps in {s['wall_s']:.2f} s\n")


def _options(pairs):
    """NAME=VALUE strings to a dict of floats."""
    out = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise UsageError(f"--option: expected NAME=number, got {pair!r}") from None
        if not sep or not name.strip() or not math.isfinite(out[name.strip()]):
            raise UsageError(f"--option: expected NAME=number, got {pair!r}")
    return out


def cmd_simulate(args):
    from ems.registry import make_controller
    from sim.cases.duties import load_duty
    from sim.cases.perturbations import PERTURBATIONS
    from sim.cases.vehicles import load_vehicle
    from sim.simulator import simulate

    vehicle = load_vehicle(args.vehicle)
    try:
        duty = load_duty(args.duty, repeat=args.repeat)
    except ValueError as exc:
        if isinstance(exc, CaseError):
            raise
        raise UsageError(f"--repeat: {exc}") from None
    planned = duty
    try:
        for name in args.perturb:
            duty = PERTURBATIONS[name](duty)
    except ValueError as exc:
        raise UsageError(f"--perturb: {exc}") from None
    if args.strategy == "mpc":
        return _mpc_run(args, vehicle, planned, duty)
    if args.perturb and args.strategy == "nlp":
        raise UsageError("--perturb: a plan is made for the duty it replays; use it with mpc or a rule")
    if args.strategy == "nlp":
        _, result, report = _planned(vehicle, duty, dt_s=1.0, sim_dt_s=args.dt, log_every=args.log_every)
        return _report_run(args, vehicle, duty, result, extra=report)
    options = _options(args.option)
    try:
        controller = make_controller(args.strategy, vehicle, **options)
    except TypeError as exc:  # an option the strategy does not have
        raise UsageError(f"--option: strategy {args.strategy!r} has no such option ({exc})") from None
    except ValueError as exc:
        raise UsageError(f"--strategy: {exc}") from None
    result = simulate(vehicle, duty, controller, dt_s=args.dt, log_every=args.log_every)
    return _report_run(args, vehicle, duty, result)


def _mpc_run(args, vehicle, planned, duty):
    """``ems simulate --strategy mpc``: preview and terminal reference from the duty as planned."""
    import dataclasses

    from ems.mpc.controller import MpcOptions, mpc_for, mpc_report
    from ems.optimal.nlp import NlpError
    from sim.simulator import simulate
    if not vehicle.battery.present:
        raise UsageError(f"--strategy mpc: vehicle {vehicle.name!r} has no battery to split the power with")
    options = _options(args.option)
    known = {f.name for f in dataclasses.fields(MpcOptions)}
    for name in options:
        if name not in known or name == "horizon_s":
            raise UsageError(f"--option: strategy 'mpc' has no option {name!r} "
                             f"(known: {', '.join(sorted(k for k in known if k != 'horizon_s'))}; horizon: --horizon)")
    if "qp_max_iter" in options:
        options["qp_max_iter"] = int(options["qp_max_iter"])
    if args.horizon is not None:
        options["horizon_s"] = args.horizon
    try:
        controller = mpc_for(vehicle, planned, MpcOptions(**options), sim_dt_s=args.dt)
    except NlpError as exc:
        raise SolverError(f"the MPC's terminal reference: {exc}") from None
    except ValueError as exc:
        raise UsageError(f"--strategy mpc: {exc}") from None
    result = simulate(vehicle, duty, controller, dt_s=args.dt, log_every=args.log_every)
    return _report_run(args, vehicle, duty, result, mpc=mpc_report(vehicle, result, controller))


def _report_run(args, vehicle, duty, result, extra=None, mpc=None):
    controller = result.controller
    if args.out:
        out = Path(args.out)
        stem = f"{vehicle.name}_{duty.name}_{controller.name}"
        result.to_csv(out / f"{stem}.csv")
        from ems.studies.plots import write_figures
        write_figures(result.series, out, stem)
    if args.json:
        from ems.studies.reproduce import dumps
        summary = result.summary()
        if extra:
            summary["plan"] = {k: v for k, v in extra.items() if k != "stages"}
        if mpc:
            summary.update(mpc)
        print(dumps(summary))
    else:
        print_summary(result)
        if mpc:
            print(f"  MPC                 : {mpc['mpc_steps']} QPs, {mpc['mpc_fallbacks']} fallbacks to battery-preferred "
                  f"({mpc['qp_retries']} solved again from cold), QP median {mpc['qp_median_ms']:.2f} ms, "
                  f"p99 {mpc['qp_p99_ms']:.2f} ms; fuel at the start SOC {mpc['fuel_soc_corrected_kg']:.2f} kg")
        if args.out:
            print(f"  wrote {args.out}/{vehicle.name}_{duty.name}_{controller.name}.csv and figures")
    return 0 if result.completed else 1


def _planned(vehicle, duty, **kw):
    """The NLP plan and its replay; solver trouble and infeasible duties become a SolverError."""
    from ems.optimal.nlp import NlpError
    from ems.optimal.optimize import plan_and_replay
    if not vehicle.battery.present:
        raise UsageError(f"vehicle {vehicle.name!r} has no battery: there is no engine/battery split to optimise")
    try:
        return plan_and_replay(vehicle, duty, **kw)
    except NlpError as exc:
        raise SolverError(str(exc)) from None
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def cmd_optimize(args):
    if args.method != "nlp":
        return _cmd_dp_or_bound(args)
    from ems.optimal.nlp import NlpOptions
    from ems.optimal.optimize import (
        compare_with_rules,
        plot_plan_vs_rule,
        write_plan_csv,
    )
    from ems.registry import make_controller
    from ems.studies.reproduce import dumps
    from sim.cases.duties import load_duty
    from sim.cases.vehicles import load_vehicle
    from sim.simulator import simulate

    vehicle = load_vehicle(args.vehicle)
    duty = load_duty(args.duty)
    opts = NlpOptions(soc_end=args.soc_end, start_cost_kg=args.start_cost, min_on_s=args.min_on,
                      min_off_s=args.min_off)
    plan, replay, report = _planned(vehicle, duty, dt_s=args.dt, opts=opts)
    report["rules"] = compare_with_rules(vehicle, duty, plan.fuel_kg)
    report.update({"vehicle": vehicle.name, "duty": duty.name, "method": args.method})
    if args.out:
        out = Path(args.out)
        stem = f"{vehicle.name}_{duty.name}_{args.method}"
        write_plan_csv(plan, out / f"{stem}_plan.csv")
        rule = simulate(vehicle, duty, make_controller("battery-preferred", vehicle))
        plot_plan_vs_rule(plan, replay, rule, out / f"{stem}_vs_battery-preferred.png")
        from ems.studies.plots import write_figures
        write_figures(replay.series, out, f"{stem}_replay")
    if args.json:
        print(dumps({k: v for k, v in report.items()}))
    else:
        w = sys.stdout.write
        w(f"{vehicle.name} on {duty.name}, fuel-optimal split ({args.method}, {plan.steps} intervals of {plan.dt_s:g} s)\n")
        w(f"  optimal fuel        : {plan.fuel_kg:.3f} kg  (relaxation {plan.fuel_relaxed_kg:.3f} kg), "
          f"{plan.starts} engine starts, on {report['engine_on_s'] / 60:.1f} min, end SOC {100 * plan.soc[-1]:.1f} %\n")
        w(f"  IPOPT               : {plan.status}, {plan.iterations} iterations, {plan.solve_s:.1f} s "
          f"(+ {plan.build_s:.1f} s to build)\n")
        w(f"  replayed at 0.1 s   : {report['replay_fuel_kg']:.3f} kg ({report['replay_error_pct']:+.2f} % of the plan), "
          f"SOC within {report['replay_soc_max_dev_pp']:.2f} pp of the plan, end SOC {100 * report['replay_soc_end']:.1f} %"
          f"{'' if report['replay_ok'] else '  NOT within 1 % / 1 pp: ' + report['replay_limited_by']}\n")
        for name, r in report["rules"].items():
            w(f"  against {name:<18s}: {r['fuel_kg']:.3f} kg, saving {r['saving_pct']:.1f} %\n")
        if args.out:
            w(f"  wrote {args.out}/ (plan CSV, figures)\n")
    return 0 if report["replay_completed"] else 1


def _cmd_dp_or_bound(args):
    from ems.optimal.bound import BoundError, lower_bound
    from ems.optimal.demand import reference_demand
    from ems.optimal.dp import DpError, DpOptions, solve
    from ems.optimal.plan_follower import PlanFollower, replay_report
    from ems.studies.reproduce import dumps
    from sim.cases.duties import load_duty
    from sim.cases.vehicles import load_vehicle
    from sim.simulator import simulate

    vehicle = load_vehicle(args.vehicle)
    duty = load_duty(args.duty)
    if not vehicle.battery.present:
        raise UsageError(f"vehicle {vehicle.name!r} has no battery: there is no engine/battery split to optimise")
    try:
        demand = reference_demand(vehicle, duty, args.dt)
        if args.method == "bound":
            b = lower_bound(vehicle, demand)
            report = {"method": "bound", "lower_bound_kg": b.lower_bound_kg, "status": b.status, "solve_s": b.solve_s}
            text = f"lower bound {b.lower_bound_kg:.3f} kg ({b.status}, {b.solve_s:.1f} s)"
        else:
            plan = solve(vehicle, demand, DpOptions(soc_points=args.soc_points, levels=args.levels,
                                                     start_cost_kg=args.start_cost))
            replay = simulate(vehicle, duty, PlanFollower.from_plan(plan, vehicle, name="dp"))
            rep = replay_report(plan, replay)
            report = {"method": "dp", "fuel_kg": plan.fuel_kg, "fuel_soc_corrected_kg": plan.fuel_soc_corrected_kg,
                      "soc_end": float(plan.soc[-1]), "engine_starts": plan.starts, "solve_s": plan.solve_s,
                      "grid": plan.grid, "replay_fuel_kg": rep["replay_fuel_kg"],
                      "replay_completed": rep["replay_completed"]}
            text = (f"DP optimum {plan.fuel_kg:.3f} kg (at the start SOC {plan.fuel_soc_corrected_kg:.3f} kg), "
                    f"{plan.starts} starts, end SOC {100 * plan.soc[-1]:.2f} %, grid {plan.grid}, {plan.solve_s:.1f} s; "
                    f"replayed {rep['replay_fuel_kg']:.3f} kg")
    except (DpError, BoundError) as exc:
        raise SolverError(str(exc)) from None
    report.update({"vehicle": vehicle.name, "duty": duty.name})
    print(dumps(report) if args.json else f"{vehicle.name} on {duty.name}: {text}")
    return 0


def cmd_reproduce(args):
    from ems.studies.reproduce import dumps, reproduce
    cases = Path(args.cases)
    if not (cases / "vehicles").is_dir() or not (cases / "duties").is_dir():
        raise UsageError(f"--cases: {cases} has no vehicles/ and duties/ folders")
    table = reproduce(cases, Path(args.out), dt_s=args.dt, workers=args.workers)
    if args.json:
        print(dumps(table))
    else:
        for c in table["paper"]:
            aim = "" if c["within_aim"] is None else ("  (within 5 pp)" if c["within_aim"] else "  (NOT within 5 pp)")
            print(f"{c['what']:<42s} ours {c['ours']:6.1f}  paper {c['paper']:6.1f}{aim}")
        bad = [f"{r['duty']}/{r['variant']}" for r in table["runs"] if not r["completed"]]
        print(f"{len(table['runs'])} runs, {len(bad)} not completed{': ' + ', '.join(bad) if bad else ''}; "
              f"wrote {args.out}/report.md")
    return 0 if all(r["completed"] for r in table["runs"]) else 1


def _check_step(args):
    """--step must be a whole number of plant steps (--dt): the optimisers' intervals are made of them."""
    from ems.optimal.demand import steps_per_interval
    try:
        steps_per_interval(args.step, args.dt)
    except ValueError:
        raise UsageError(f"--step: {args.step:g} s must be a whole multiple of --dt {args.dt:g} s") from None


def cmd_compare(args):
    from ems.studies.compare import ON_BASELINE, Setup, compare, parse_strategies
    from ems.studies.compare_report import results_object, write_outputs
    from ems.studies.reproduce import dumps
    from sim.cases.duties import load_duty
    from sim.cases.vehicles import load_vehicle
    try:
        strategies = parse_strategies(args.strategies)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    duties = list(dict.fromkeys(args.duty or ["cases/duties/duty5.toml"]))
    for duty in duties:  # every case is read here, before any worker starts: a bad file is one clear line
        load_duty(duty)
    if any(s not in ON_BASELINE for s in strategies):
        vehicle = load_vehicle(args.vehicle)
        if not vehicle.battery.present:
            raise UsageError(f"--vehicle: {args.vehicle} has no battery; the hybrid strategies need one "
                             f"(the diesel goes in --baseline)")
    if any(s in ON_BASELINE for s in strategies):
        load_vehicle(args.baseline)
    _check_step(args)
    setup = Setup(args.vehicle, args.baseline, dt_s=args.dt, step_s=args.step)
    table = compare(setup, duties, strategies, workers=args.workers)
    write_outputs(table, Path(args.out))
    results = results_object(table)
    incomplete = [f"{d['duty']}/{r['strategy']}" for d in table["duties"] for r in d["rows"] if not r.get("completed")]
    if args.json:
        print(dumps(results))
    else:
        for d in table["duties"]:
            print(f"{d['duty']}: fuel at the start SOC [kg] (gap to the bound, to the DP)")
            for r in d["rows"]:
                x = r.get("fuel_soc_corrected_kg")
                if x is None:
                    print(f"  {r['strategy']:<18s} {r['status']}")
                    continue
                gb, gd = r.get("gap_bound_pct"), r.get("gap_dp_pct")
                print(f"  {r['strategy']:<18s} {x:8.3f}   {'' if gb is None else f'{gb:+7.1f} %'}"
                      f"   {'' if gd is None else f'{gd:+7.1f} %'}")
        print(f"{len(table['duties'])} duties, {len(incomplete)} runs not completed"
              f"{': ' + ', '.join(incomplete) if incomplete else ''}; wrote {args.out}/report.md and report.html")
    return 1 if incomplete else 0

# ---- ems sweep (ems.studies.sweep): the component sizing study -----------------------------------------------
def _sweep_parser(sub):
    w = sub.add_parser("sweep", help="sizing study: battery and engine size against fuel, rules and the bound")
    w.add_argument("--vehicle", default="cases/vehicles/hybrid744.toml", help="base hybrid vehicle case (TOML)")
    w.add_argument("--duty", nargs="+", action="extend", default=None, metavar="FILE",
                   help="duty cases (default cases/duties/duty5.toml)")
    w.add_argument("--set", action="append", default=[], metavar="PATH=VALUES", dest="sets",
                   help="a swept field: PATH=start:stop:step or PATH=a,b,c (any numeric vehicle field, "
                        "battery.capacity_kWh), or engine=FILES (a comma list or a quoted glob); repeatable")
    w.add_argument("--strategies", default="diesel-preferred,battery-preferred",
                   help="comma-separated (default the rules; the bound is added unless --no-bound)")
    w.add_argument("--no-bound", action="store_true", help="do not run the lower bound")
    w.add_argument("--executor", choices=["local", "dask"], default="local",
                   help="local processes (default) or a Dask distributed cluster")
    w.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="dask: the scheduler (tcp://host:8786); without it a local Dask cluster of --workers")
    w.add_argument("--workers", type=_count_named("--workers"), default=None, help="processes (default: all cores)")
    w.add_argument("--out", default="reports/sweep", help="folder of results.csv, results.parquet, figures "
                                                          "(run again to resume; default reports/sweep)")
    w.add_argument("--dt", type=_positive("--dt"), default=0.1, help="plant step [s] (default 0.1)")
    w.add_argument("--step", type=_positive("--step"), default=1.0, help="decision interval of the bound [s] (default 1)")
    w.add_argument("--json", action="store_true", help="print one JSON object (the rows included)")


def cmd_sweep(args):
    from ems.studies.compare import parse_strategies
    from ems.studies.reproduce import dumps
    from ems.studies.scenario import SweepError
    from ems.studies.sweep import sweep
    from sim.cases.duties import load_duty
    try:
        strategies = parse_strategies(args.strategies)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.scheduler and args.executor != "dask":
        raise UsageError("--scheduler: only with --executor dask")
    _check_step(args)
    duties = list(dict.fromkeys(args.duty or ["cases/duties/duty5.toml"]))
    for duty in duties:
        load_duty(duty)
    try:
        res = sweep(args.vehicle, duties, args.sets, args.out, strategies=strategies, bound=not args.no_bound,
                    dt_s=args.dt, step_s=args.step, executor=args.executor, scheduler=args.scheduler,
                    workers=args.workers)
    except SweepError as exc:
        raise UsageError(str(exc)) from None
    failed = [r for r in res["rows"] if not r.get("completed")]
    if args.json:
        print(dumps(res))
        return 1 if failed else 0
    print(f"{res['scenarios']} scenarios x {len(res['duties'])} duties x {len(res['strategies'])} strategies: "
          f"ran {res['ran']}, {res['resumed']} already in {args.out}/results.csv ({res['wall_s']:.1f} s)")
    from ems.studies.sweep import totals
    for t in totals(res["rows"]):
        gap = t["gap_bound_pct"]
        print(f"  {t['scenario']:<44s} {t['strategy']:<18s} {_fmt(t['fuel_kg'], ' kg', 3):>10s}"
              f"{'' if gap is None or t['strategy'] == 'bound' else f'  {gap:+6.1f} %'}"
              f"  {t['mass_t']:.2f} t{'  ABOVE 74 t' if t['over_mass_limit'] else ''}")
    if res["over_mass_limit"]:
        print(f"{len(res['over_mass_limit'])} scenarios above the 74 t limit (run and reported)")
    print(f"{len(failed)} runs not completed; wrote {args.out}/results.parquet and {len(res.get('figures', []))} figures")
    return 1 if failed else 0


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return {"simulate": cmd_simulate, "optimize": cmd_optimize, "reproduce": cmd_reproduce,
                "compare": cmd_compare, "sweep": cmd_sweep}[args.command](args)
    except (CaseError, UsageError) as exc:
        sys.stderr.write(f"ems: error: {exc}\n")
        return 2
    except SolverError as exc:
        sys.stderr.write(f"ems: solver: {exc}\n")
        return 1
    except BrokenPipeError:  # output piped into `head`: stop quietly
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
