"""``ems compare``: every strategy against the optimum, duty by duty (report, tables, figures)."""
from __future__ import annotations

from pathlib import Path

from ems.commands.arguments import UsageError, check_step, economics_file, unique_duties
from ems.outputs import check_out


def cmd_compare(args):
    from ems import api
    from ems.studies.compare import parse_strategies
    from ems.studies.reproduce import dumps
    from sim.cases.economics import load_economics
    try:
        strategies = parse_strategies(args.strategies)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    duties = unique_duties(args)
    _check_vehicles(args, strategies)
    check_step(args)
    check_out(args.out)         # before the comparison: a folder that cannot be written is one line now
    econ_file = economics_file(args.economics)
    load_economics(econ_file)   # before the comparison too: a bad file is one line now
    tune_duties, duties = _split_tuning(args, duties)
    _check_perturb(args, duties)
    comparison = api.compare(args.vehicle, duties, strategies, baseline=args.baseline, out=Path(args.out),
                             dt_s=args.dt, step_s=args.step, workers=args.workers, economics=econ_file,
                             tune_on=tune_duties, perturb=tuple(args.perturb))
    incomplete = comparison.incomplete
    if args.json:
        print(dumps(comparison.to_dict()))
    else:
        _print_table(args, comparison.table, incomplete)
    return 1 if incomplete else 0


def _split_tuning(args, duties):
    """(--tune-on duties, the --duty ones judged): the judged duties are --duty without the tuning ones (the
    same file, however named); none left is a usage error."""
    if not args.tune_on:
        return [], duties
    from sim.cases.duties import load_duty
    tune = list(dict.fromkeys(args.tune_on))
    for d in tune:
        load_duty(d)          # a bad tuning duty is one line before any work
    seen = {Path(d).resolve() for d in tune}
    judged = [d for d in duties if Path(d).resolve() not in seen]
    if not judged:
        raise UsageError("--tune-on: every --duty is a tuning duty; nothing is left to judge the strategies on")
    return tune, judged


def _check_perturb(args, duties):
    """Every judged duty can be perturbed as --perturb asks (a speed trace has no dwells nor stops): one line
    before any work otherwise."""
    from ems.api import perturb
    from sim.cases.duties import load_duty
    for d in duties if args.perturb else ():
        try:
            perturb(load_duty(d), *args.perturb)
        except ValueError as exc:
            raise UsageError(f"--perturb: {d}: {exc}") from None


def _check_vehicles(args, strategies):
    """Read the vehicles the strategies run on; the hybrid strategies need a battery in --vehicle."""
    from ems.studies.compare import ON_BASELINE
    from sim.cases.vehicles import load_vehicle
    if any(s not in ON_BASELINE for s in strategies):
        vehicle = load_vehicle(args.vehicle)
        if not vehicle.battery.present:
            raise UsageError(f"--vehicle: {args.vehicle} has no battery; the hybrid strategies need one "
                             f"(the diesel goes in --baseline)")
    if any(s in ON_BASELINE for s in strategies):
        load_vehicle(args.baseline)


def _print_table(args, table, incomplete):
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
            if r.get("warning"):
                print(f"  {'':<18s} WARNING: {r['warning']}")
    print(f"{len(table['duties'])} duties, {len(incomplete)} runs not completed"
          f"{': ' + ', '.join(incomplete) if incomplete else ''}; wrote {args.out}/report.md and report.html")
