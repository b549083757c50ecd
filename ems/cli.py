"""Command line: ``ems simulate`` (one run) and ``ems reproduce`` (the paper's study).

Bad input (a missing or malformed case file, an unknown strategy, a bad option value) is reported as
one line on stderr naming the file, the field and the value, with exit code 2 and no traceback.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from sim.errors import CaseError


class UsageError(ValueError):
    """An option value is wrong."""


def _positive(name):
    def parse(text):
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not (v > 0 and math.isfinite(v)):
            raise argparse.ArgumentTypeError(f"{name} must be > 0, got {text!r}")
        return v
    return parse


def _count_named(name):
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a whole number, got {text!r}") from None
        if v < 1:
            raise argparse.ArgumentTypeError(f"{name} must be >= 1, got {text!r}")
        return v
    return parse


_count = _count_named("--log-every")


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
    s.add_argument("--dt", type=_positive("--dt"), default=0.1, help="time step [s] (default 0.1)")
    s.add_argument("--log-every", type=_count, default=1, help="log every N-th step (default 1)")
    s.add_argument("--out", help="folder for the time series (CSV) and figures")
    s.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")

    r = sub.add_parser("reproduce", help="the paper's study: 3 variants x 8 duties, report beside the paper's figures")
    r.add_argument("--cases", default="cases", help="case folder with vehicles/ and duties/ (default cases)")
    r.add_argument("--out", default="reports/paper", help="report folder (default reports/paper)")
    r.add_argument("--dt", type=_positive("--dt"), default=0.1, help="time step [s] (default 0.1)")
    r.add_argument("--workers", type=_count_named("--workers"), default=None, help="processes (default: all cores)")
    r.add_argument("--json", action="store_true", help="print the whole table as one JSON object")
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
    from ems.rules import make_controller
    from sim.cases import load_vehicle
    from sim.duty import load_duty
    from sim.simulator import simulate

    vehicle = load_vehicle(args.vehicle)
    duty = load_duty(args.duty)
    options = _options(args.option)
    try:
        controller = make_controller(args.strategy, vehicle, **options)
    except TypeError as exc:  # an option the strategy does not have
        raise UsageError(f"--option: strategy {args.strategy!r} has no such option ({exc})") from None
    except ValueError as exc:
        raise UsageError(f"--strategy: {exc}") from None
    result = simulate(vehicle, duty, controller, dt_s=args.dt, log_every=args.log_every)
    if args.out:
        out = Path(args.out)
        stem = f"{vehicle.name}_{duty.name}_{controller.name}"
        result.to_csv(out / f"{stem}.csv")
        from sim.plots import write_figures
        write_figures(result.series, out, stem)
    if args.json:
        from ems.reproduce import dumps
        print(dumps(result.summary()))
    else:
        print_summary(result)
        if args.out:
            print(f"  wrote {args.out}/{vehicle.name}_{duty.name}_{controller.name}.csv and figures")
    return 0 if result.completed else 1


def cmd_reproduce(args):
    from ems.reproduce import dumps, reproduce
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


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return {"simulate": cmd_simulate, "reproduce": cmd_reproduce}[args.command](args)
    except (CaseError, UsageError) as exc:
        sys.stderr.write(f"ems: error: {exc}\n")
        return 2
    except BrokenPipeError:  # output piped into `head`: stop quietly
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
