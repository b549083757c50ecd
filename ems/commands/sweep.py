"""``ems sweep`` (``ems.studies.sweep``): the component sizing study, battery and engine size against fuel."""
from __future__ import annotations

from ems.commands.arguments import (
    ECONOMICS,
    UsageError,
    check_step,
    economics_file,
    unique_duties,
)
from ems.outputs import check_out


def cmd_sweep(args):
    from ems import api
    from ems.studies.compare import parse_strategies
    from ems.studies.reproduce import dumps
    from ems.studies.scenario import SweepError
    try:
        strategies = parse_strategies(args.strategies)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    if args.scheduler and args.executor != "dask":
        raise UsageError("--scheduler: only with --executor dask")
    check_step(args)
    duties = unique_duties(args)
    check_out(args.out)         # before any scenario file: a folder that cannot be written is one line now
    econ = _economics(args)
    try:
        res = api.sweep(args.vehicle, duties, args.sets, args.out, strategies=strategies, bound=not args.no_bound,
                        dt_s=args.dt, step_s=args.step, executor=args.executor, scheduler=args.scheduler,
                        workers=args.workers, objective=args.objective, economics=econ).to_dict()
    except SweepError as exc:
        raise UsageError(str(exc)) from None
    failed = [r for r in res["rows"] if not r.get("completed")]
    if args.json:
        print(dumps(res))
    else:
        _print_totals(args, res, failed)
    return 1 if failed else 0


def _economics(args):
    """--economics loaded for --objective cost (before any run: a bad file is one line now); without the cost
    objective an --economics is refused (it would change nothing)."""
    if args.objective != "cost":
        if args.economics is not None:
            raise UsageError("--economics: only with --objective cost")
        return None
    from sim.cases.economics import load_economics
    return load_economics(economics_file(args.economics or ECONOMICS))


def _fmt(x, unit="", digits=1):
    return "n/a" if x is None else f"{x:.{digits}f}{unit}"


def _print_totals(args, res, failed):
    from ems.studies.sweep import totals
    print(f"{res['scenarios']} scenarios x {len(res['duties'])} duties x {len(res['strategies'])} strategies: "
          f"ran {res['ran']}, {res['resumed']} already in {args.out}/results.csv ({res['wall_s']:.1f} s)")
    for t in totals(res["rows"]):
        gap = t["gap_bound_pct"]
        print(f"  {t['scenario']:<44s} {t['strategy']:<18s} {_fmt(t['fuel_kg'], ' kg', 3):>10s}"
              f"{'' if gap is None or t['strategy'] == 'bound' else f'  {gap:+6.1f} %'}"
              f"  {t['mass_t']:.2f} t{'  ABOVE 74 t' if t['over_mass_limit'] else ''}")
    if res["over_mass_limit"]:
        print(f"{len(res['over_mass_limit'])} scenarios above the 74 t limit (run and reported)")
    if "cost_optimal" in res:
        _print_cost(res)
    print(f"{len(failed)} runs not completed; wrote {args.out}/results.parquet and {len(res.get('figures', []))} figures")


def _print_cost(res):
    """The cost of ownership per scenario and strategy, and the cost-optimal scenario of each strategy."""
    e = res["economics"]
    print(f"cost of ownership per year ({e['name']}: {e['shifts_per_year']} shifts a year, "
          f"{100 * e['discount_rate']:g} % over {e['service_life_years']:g} years; kEUR/year):")
    print(f"  {'scenario':<44s} {'strategy':<18s} {'capital':>9s} {'annuity':>8s} {'running':>8s} {'total':>8s}"
          f" {'battery life':>12s}")
    for r in res["cost_of_ownership"]:
        if r["cost_of_ownership_per_year_eur"] is None:
            print(f"  {r['scenario']:<44s} {r['strategy']:<18s} n/a: {r['status']}")
            continue
        print(f"  {r['scenario']:<44s} {r['strategy']:<18s} {r['capital_cost_eur'] / 1e3:9.1f}"
              f" {r['capital_per_year_eur'] / 1e3:8.1f} {r['running_cost_per_year_eur'] / 1e3:8.1f}"
              f" {r['cost_of_ownership_per_year_eur'] / 1e3:8.1f} {_fmt(r['battery_life_years'], ' y'):>12s}")
    for o in res["cost_optimal"]:
        ends = f"  (at the end of the swept range of {', '.join(o['at_range_end'])})" if o["at_range_end"] else ""
        print(f"cost-optimal{' (best)' if o['best'] else ''} for {o['strategy']}: {o['scenario']}, "
              f"{o['cost_of_ownership_per_year_eur'] / 1e3:.1f} kEUR/year{ends}")
