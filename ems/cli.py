"""Command line: ``ems simulate`` (more subcommands arrive with the strategies and optimisers).

Bad input (a missing or malformed case file, an unknown strategy, a bad option value) is reported as
one line on stderr naming the file, the field and the value, with exit code 2 and no traceback.
"""
from __future__ import annotations

import argparse
import json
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


def _count(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--log-every must be a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"--log-every must be >= 1, got {text!r}")
    return v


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
    s.add_argument("--dt", type=_positive("--dt"), default=0.1, help="time step [s] (default 0.1)")
    s.add_argument("--log-every", type=_count, default=1, help="log every N-th step (default 1)")
    s.add_argument("--out", help="folder for the time series (CSV) and figures")
    s.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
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


def cmd_simulate(args):
    from ems.rules import make_controller
    from sim.cases import load_vehicle
    from sim.duty import load_duty
    from sim.simulator import simulate

    vehicle = load_vehicle(args.vehicle)
    duty = load_duty(args.duty)
    try:
        controller = make_controller(args.strategy)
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
        summary = result.summary()
        print(json.dumps(summary, default=_json_default))
    else:
        print_summary(result)
        if args.out:
            print(f"  wrote {args.out}/{vehicle.name}_{duty.name}_{controller.name}.csv and figures")
    return 0 if result.completed else 1


def _json_default(x):
    if hasattr(x, "item"):
        return x.item()
    raise TypeError(f"not JSON serialisable: {x!r}")


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        return {"simulate": cmd_simulate}[args.command](args)
    except (CaseError, UsageError) as exc:
        sys.stderr.write(f"ems: error: {exc}\n")
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
