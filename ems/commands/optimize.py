"""``ems optimize``: the fuel-optimal engine/battery split of a known duty (NLP, DP or the lower bound)."""
from __future__ import annotations

import sys

from ems.commands.arguments import (
    ECONOMICS,
    RunError,
    SolverError,
    UsageError,
    economics_file,
)
from ems.outputs import check_out
from sim.cases.errors import CaseError
from sim.limits import SizeError

# what each method reads of the options (dest: the default it has when not given); another method's option
# is refused, not ignored
_METHOD_OPTIONS = {"soc_end": ("nlp", "dp"), "soc_points": ("nlp", "dp"), "levels": ("nlp", "dp"),
                   "no_grid_tolerance": ("dp",), "min_on": ("nlp",), "min_off": ("nlp",),
                   "start_cost": ("nlp", "dp"), "dt": ("nlp", "dp"), "objective": ("nlp", "dp"),
                   "wear_weight": ("nlp", "dp"), "wear_front": ("nlp", "dp"), "economics": ("nlp", "dp"),
                   "depot_charge": ("nlp", "dp")}
_DEFAULTS = {"dt": 1.0, "soc_end": None, "soc_points": 601, "levels": 51, "no_grid_tolerance": False, "min_on": 0.0,
             "min_off": 0.0, "start_cost": None, "objective": "fuel", "wear_weight": 1.0, "wear_front": None,
             "economics": ECONOMICS, "depot_charge": False}
PLANT_DT_S = 0.1  # the step the plans are replayed at (``ems.optimal.optimize``, ``ems.optimal.demand``)


def check_method_options(args):
    """Every option given is one the method reads, and --dt is a whole number of plant steps."""
    from ems.optimal.demand import steps_per_interval
    for dest, methods in _METHOD_OPTIONS.items():  # the bound works on every plant step: no --dt
        if args.method not in methods and getattr(args, dest) != _DEFAULTS[dest]:
            flag = "--" + dest.replace("_", "-")
            raise UsageError(f"{flag}: --method {args.method} does not use it (it is for "
                             f"{' and '.join(methods)}), got {getattr(args, dest)!r}")
    try:
        steps_per_interval(args.dt, PLANT_DT_S)
    except ValueError:
        raise UsageError(f"--dt: {args.dt:g} s must be a whole multiple of the plant step {PLANT_DT_S:g} s") from None
    for flag, dest in (("--wear-weight", "wear_weight"), ("--wear-front", "wear_front")):
        if args.objective != "cost" and getattr(args, dest) != _DEFAULTS[dest]:
            raise UsageError(f"{flag}: only with --objective cost (the fuel objective prices no wear), "
                             f"got {getattr(args, dest)!r}")
    if args.wear_front is not None and args.wear_weight != _DEFAULTS["wear_weight"]:
        raise UsageError("--wear-weight: --wear-front gives the weights; give one or the other")
    if args.depot_charge and args.soc_end is not None:
        raise UsageError(f"--soc-end: with --depot-charge the plan chooses its end SOC (the depot charges it back), "
                         f"got {args.soc_end:g}")


def check_soc_end(args, vehicle):
    """--soc-end lies in the battery's SOC window."""
    bat = vehicle.battery
    if args.soc_end is not None and not bat.soc_min <= args.soc_end <= bat.soc_max:
        raise UsageError(f"--soc-end must be in the SOC window of {vehicle.name!r} [{bat.soc_min:g}, "
                         f"{bat.soc_max:g}], got {args.soc_end:g}")


def checked_replay(replay):
    """The replay of a plan (``ems.runs.Run``), its energy balance checked (``ems.checks``); a RunError
    otherwise."""
    if replay.problem:
        raise RunError(replay.problem)
    return replay


def planned(vehicle, duty, method="nlp", **kw):
    """``ems.api.optimize``: the plan and its replay; solver trouble and infeasible duties become a
    SolverError, a wrong option a UsageError."""
    from ems import api
    from ems.optimal.dp import DpError
    from ems.optimal.nlp import NlpError
    _need_battery(vehicle)
    try:
        return api.optimize(vehicle, duty, method, **kw)
    except (NlpError, DpError) as exc:
        raise SolverError(str(exc)) from None
    except ValueError as exc:
        if isinstance(exc, (CaseError, SizeError)):
            raise
        raise UsageError(str(exc)) from None


def _need_battery(vehicle):
    if not vehicle.battery.present:
        raise UsageError(f"vehicle {vehicle.name!r} has no battery: there is no engine/battery split to optimise")


def cmd_optimize(args):
    check_method_options(args)
    from ems.studies.reproduce import dumps
    from sim.cases.duties import load_duty
    from sim.cases.vehicles import load_vehicle

    vehicle = load_vehicle(args.vehicle)
    _need_battery(vehicle)
    check_soc_end(args, vehicle)
    duty = load_duty(args.duty)
    if args.out:       # dp and bound write nothing, but a wrong --out is still wrong input: said before the work
        check_out(args.out)
    if args.method != "bound":
        args.econ = _economics(args, vehicle)
    if args.wear_front is not None:
        return _cmd_wear_front(args, vehicle, duty)
    if args.method != "nlp":
        return _cmd_dp_or_bound(args, vehicle, duty)
    best = planned(vehicle, duty, dt_s=args.dt, soc_end=args.soc_end, start_cost_kg=args.start_cost,
                   min_on_s=args.min_on, min_off_s=args.min_off, soc_points=args.soc_points, levels=args.levels,
                   rules=True, objective=args.objective, wear_weight=args.wear_weight, economics=args.econ,
                   depot_charge=args.depot_charge)
    checked_replay(best.replay)
    report = best.to_dict()
    if args.out:
        best.write(args.out)
    if args.json:
        print(dumps(report))
    else:
        _print_plan(args, vehicle, duty, best.plan, report)
    return 0 if report["replay_completed"] else 1


def _economics(args, vehicle):
    """--economics loaded (a bad file is one line now, before any solve); the cost objective's needs checked."""
    from ems.optimal.objective import objective
    from sim.cases.economics import load_economics
    econ = load_economics(economics_file(args.economics))
    try:
        objective(args.objective, vehicle, econ, args.wear_weight)
    except ValueError as exc:
        raise UsageError(f"--objective {args.objective}: {exc}") from None
    if args.depot_charge and econ.charger_W is None:
        raise UsageError(f"--depot-charge: the economics file {econ.path} has no [depot] table (charger_kW, "
                         f"charger_efficiency)")
    return econ


def _cmd_wear_front(args, vehicle, duty):
    """--wear-front: the fuel optimum and the cost optimum at each weight, replayed (``ems.studies.wear_front``)."""
    from ems import api
    from ems.optimal.dp import DpError
    from ems.optimal.nlp import NlpError
    from ems.studies.reproduce import dumps
    kw = dict(dt_s=args.dt, soc_end=args.soc_end, start_cost_kg=args.start_cost, soc_points=args.soc_points,
              levels=args.levels, depot_charge=args.depot_charge)
    if args.method == "nlp":
        kw.update(min_on_s=args.min_on, min_off_s=args.min_off)
    else:
        kw.update(grid_tolerance=not args.no_grid_tolerance)
    try:
        front = api.wear_front(vehicle, duty, args.wear_front, args.method, economics=args.econ, **kw)
    except (NlpError, DpError) as exc:
        raise SolverError(str(exc)) from None
    report = front.to_dict()
    if args.out:
        report["figures"] = [str(p) for p in front.write(args.out)]
    if args.json:
        print(dumps(report))
        return 0
    w = sys.stdout.write
    w(f"{vehicle.name} on {duty.name}: fuel against battery wear ({args.method}, wear proxy scaled by "
      f"{report['wear_proxy_scale']:.3f} from the fuel optimum's replay)\n")
    w(f"  {'point':<14s} {'fuel kg':>8s} {'cost EUR':>9s} {'wear ppm':>9s} {'life y':>7s} {'kWh moved':>9s} starts\n")
    for r in front.rows:
        w(f"  {r['label']:<14s} {r['replay_fuel_soc_corrected_kg']:8.3f} {r['cost_per_shift_eur']:9.3f} "
          f"{1e6 * r['battery_cycle_wear_share']:9.3f} {r['battery_life_years']:7.2f} {r['battery_throughput_kWh']:9.1f} "
          f"{r['engine_starts']:6d}{'  dominated' if r['dominated'] else ''}\n")
    w("  (replayed at the plant step: fuel at the start SOC, cycle wear by the rainflow count, life with calendar ageing)\n")
    if args.out:
        w(f"  wrote {', '.join(report['figures'])}\n")
    return 0


def _depot_text(report) -> str:
    """The replay's depot charge as one line (empty without one)."""
    if not report.get("depot_charge") or report.get("depot_grid_kWh") is None:
        return ""
    err = report.get("replay_depot_grid_error_pct")
    return (f"depot charge: {report['depot_grid_kWh']:.2f} kWh from the grid ({report['electricity_cost_eur']:.2f} EUR) "
            f"in {report['depot_charge_s'] / 60:.1f} min{'' if err is None else f', {err:+.2f} % of the plan'}; "
            f"the shift's balance with it: {report['shift_energy_balance_rel']:.1e}")


def _cost_text(report) -> str:
    """The cost objective's figures as one line (empty for the fuel objective)."""
    if report.get("objective") != "cost":
        return ""
    f = report.get("fuel_optimum") or {}
    than = "" if not f else (f" (the fuel optimum's {f['cost_per_shift_eur']:.3f} EUR, battery life "
                             f"{f['battery_life_years']:.2f} years; saving {report['cost_saving_per_shift_eur']:+.3f} EUR)")
    return (f"cost optimum at wear weight {report['wear_weight']:g} (proxy scale {report['wear_proxy_scale']:.3f}): "
            f"replayed {report['cost_per_shift_eur']:.3f} EUR a shift, battery life {report['battery_life_years']:.2f} "
            f"years{than}")


def _print_plan(args, vehicle, duty, plan, report):
    w = sys.stdout.write
    w(f"{vehicle.name} on {duty.name}, fuel-optimal split ({args.method}, {plan.steps} intervals of {plan.dt_s:g} s)\n")
    w(f"  optimal fuel        : {plan.fuel_kg:.3f} kg  (the DP of its engine sequence: {plan.dp_fuel_kg:.3f} kg), "
      f"{plan.starts} engine starts, on {report['engine_on_s'] / 60:.1f} min, end SOC {100 * plan.soc[-1]:.1f} %\n")
    w(f"  DP + IPOPT          : {plan.status}, {plan.iterations} iterations, DP {report['dp_s']:.1f} s + IPOPT "
      f"{report['ipopt_s']:.1f} s (+ {plan.build_s:.1f} s to build)"
      f"{'  NOT the NLP: the DP plan, IPOPT failed' if plan.fallback else ''}\n")
    w(f"  replayed at 0.1 s   : {report['replay_fuel_kg']:.3f} kg ({report['replay_error_pct']:+.2f} % of the plan, "
      f"{report['replay_error_start_soc_pct']:+.2f} % at the start SOC), "
      f"SOC within {report['replay_soc_max_dev_pp']:.2f} pp of the plan, end SOC {100 * report['replay_soc_end']:.1f} %"
      f"{'' if report['replay_ok'] else '  NOT within 1 % / 1 pp: ' + report['replay_limited_by']}\n")
    for name, r in report["rules"].items():
        w(f"  against {name:<18s}: {r['fuel_kg']:.3f} kg, saving {r['saving_pct']:.1f} %\n")
    for line in (_depot_text(report), _cost_text(report)):
        if line:
            w(f"  {line}\n")
    for warning in report["warnings"]:
        w(f"  WARNING             : {warning}\n")
    if args.out:
        w(f"  wrote {args.out}/ (plan CSV, figures)\n")


def _cmd_dp_or_bound(args, vehicle, duty):
    from ems import api
    from ems.optimal.bound import BoundError
    from ems.studies.reproduce import dumps
    if args.method == "bound":
        try:
            b = api.lower_bound(vehicle, duty)
        except BoundError as exc:
            raise SolverError(str(exc)) from None
        report = b.to_dict()
        text = f"lower bound {b.fuel_kg:.3f} kg ({b.bound.status}, {b.bound.solve_s:.1f} s)"
    else:
        best = planned(vehicle, duty, "dp", dt_s=args.dt, soc_end=args.soc_end, start_cost_kg=args.start_cost,
                       soc_points=args.soc_points, levels=args.levels, grid_tolerance=not args.no_grid_tolerance,
                       objective=args.objective, wear_weight=args.wear_weight, economics=args.econ,
                       depot_charge=args.depot_charge)
        checked_replay(best.replay)
        report, text = best.to_dict(), _dp_text(best)
        for line in (_depot_text(report), _cost_text(report)):
            if line:
                text += "\n  " + line
    print(dumps(report) if args.json else f"{vehicle.name} on {duty.name}: {text}")
    if not args.json:
        for warning in report.get("warnings", []):
            print(f"  WARNING: {warning}")
    return 0


def _dp_text(best):
    """The DP's optimum and its replay as one line of text."""
    plan, rep = best.plan, best.to_dict()
    tol = "" if plan.grid_tolerance_kg is None else f" +- {plan.grid_tolerance_kg:.3f} kg (grid)"
    return (f"DP optimum {plan.fuel_kg:.3f} kg (at the start SOC {plan.fuel_soc_corrected_kg:.3f} kg{tol}), "
            f"{plan.starts} starts at {1e3 * plan.start_cost_kg:.1f} g, end SOC {100 * plan.soc[-1]:.2f} %, "
            f"grid {plan.grid}, {plan.solve_s:.1f} s; replayed {rep['replay_fuel_kg']:.3f} kg "
            f"({rep['replay_error_pct']:+.2f} % of the plan; at the start SOC "
            f"{rep['replay_error_start_soc_pct']:+.2f} %)")
