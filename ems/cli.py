"""Command line: ``ems compare`` (every strategy against the optimum: the main job), ``ems simulate`` (one
run), ``ems optimize`` (the optimal split of a duty), ``ems reproduce`` (the paper's study) and ``ems sweep``
(the sizing study).

This module holds the parser and the error handling only; each subcommand's body is a module of
``ems.commands``, the option types are in ``ems.commands.arguments``.

Bad input (a missing or malformed case file, an unknown strategy, a bad option value) is reported as
one line on stderr naming the file, the field and the value, with exit code 2 and no traceback.
"""
from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading

from ems.commands.arguments import (
    ECONOMICS,
    RunError,
    SolverError,
    UsageError,
    count,
    decision_dt,
    horizon,
    levels,
    min_on_off,
    plant_dt,
    positive,
    repeat,
    soc_points,
    start_cost,
    step,
    wear_front,
    wear_weight,
    workers,
)
from ems.commands.compare import cmd_compare
from ems.commands.optimize import cmd_optimize
from ems.commands.reproduce import cmd_reproduce
from ems.commands.simulate import cmd_simulate, print_summary
from ems.commands.sweep import cmd_sweep
from ems.registry import PREVIEWS
from ems.studies.compare import STRATEGIES as COMPARE_STRATEGIES
from sim.cases.errors import CaseError
from sim.limits import SizeError

__all__ = ["RunError", "SolverError", "UsageError", "build_parser", "main", "print_summary"]

COMMANDS = {"simulate": cmd_simulate, "optimize": cmd_optimize, "reproduce": cmd_reproduce,
            "compare": cmd_compare, "sweep": cmd_sweep}


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse prints usage too; keep it to one line)
        sys.stderr.write(f"ems: error: {message}\n")
        raise SystemExit(2)


def build_parser():
    p = _Parser(prog="ems", description="Energy management of hybrid shunting locomotives")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in (_simulate_parser, _optimize_parser, _compare_parser, _reproduce_parser, _sweep_parser):
        add(sub)
    return p


def _simulate_parser(sub):
    s = sub.add_parser("simulate", help="simulate one duty with one vehicle and strategy")
    s.add_argument("--vehicle", default="cases/vehicles/loco744.toml", help="vehicle case (TOML)")
    s.add_argument("--duty", default="cases/duties/duty5.toml", help="duty case (TOML, or a CSV speed trace)")
    s.add_argument("--strategy", default="conventional", help="energy-management strategy")
    s.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                   help="strategy option, e.g. soc_start=0.4 or min_on_s=300 (repeatable)")
    s.add_argument("--horizon", type=horizon, default=None,
                   help="mpc: preview horizon [s] (default 120; 'duty' for the whole duty)")
    s.add_argument("--preview", choices=PREVIEWS, default=None,
                   help="mpc: what it knows of the duty: full (the duty as planned, the default), schedule (the "
                        "list of moves: strategy mpc-schedule), none (nothing: strategy mpc-none)")
    s.add_argument("--perturb", action="append", default=[], choices=["heavier", "extra-stop", "longer-dwells"],
                   help="mpc, rules: run a perturbed duty (+20 %% hauled mass, an unplanned 120 s stop, dwells "
                        "+50 %%); the MPC still previews the duty as planned (repeatable)")
    s.add_argument("--repeat", type=repeat, default=1, metavar="N",
                   help="the duty N times in a row (a shift), the train returning to the start in between")
    s.add_argument("--dt", type=plant_dt, default=0.1, help="time step [s] (default 0.1)")
    s.add_argument("--log-every", type=count, default=1, help="log every N-th step (default 1; a long run "
                                                                 "keeps memory in proportion to the rows logged)")
    s.add_argument("--out", help="folder for the time series (CSV) and figures")
    s.add_argument("--economics", default=ECONOMICS, metavar="FILE",
                   help=f"prices, costs and emission factors of the cost keys (default {ECONOMICS})")
    s.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")


def _optimize_parser(sub):
    o = sub.add_parser("optimize", help="fuel-optimal engine/battery split of a known duty, replayed in the simulator")
    o.add_argument("--vehicle", default="cases/vehicles/hybrid744.toml", help="vehicle case (TOML, with a battery)")
    o.add_argument("--duty", default="cases/duties/duty5.toml", help="duty case")
    o.add_argument("--method", default="nlp", choices=["nlp", "dp", "bound"],
                   help="nlp: the DP-seeded NLP, CasADi + IPOPT (default); dp: dynamic programming; "
                        "bound: lower bound of the reference trajectory (Lagrangian dual, not certified)")
    o.add_argument("--soc-points", type=soc_points, default=601,
                   help="dp, and the DP that gives the nlp its engine sequence: SOC grid points")
    o.add_argument("--levels", type=levels, default=51,
                   help="dp, and the nlp's DP: engine power levels")
    o.add_argument("--no-grid-tolerance", action="store_true",
                   help="dp: skip the grid tolerance (a second solve with the SOC step halved)")
    o.add_argument("--dt", type=decision_dt, default=1.0, help="decision interval [s] (default 1)")
    o.add_argument("--soc-end", type=positive("--soc-end"), default=None, help="terminal SOC (default: the start)")
    o.add_argument("--min-on", type=min_on_off["--min-on"], default=0.0, help="minimum engine on-time [s]")
    o.add_argument("--min-off", type=min_on_off["--min-off"], default=0.0, help="minimum engine off-time [s]")
    o.add_argument("--start-cost", type=start_cost, default=None,
                   help="fuel cost of a start [kg] (default: calibrated on the simulator's start, about 5 g "
                        "for the DP, 4 g beyond the NLP's modelled ramp)")
    o.add_argument("--objective", default="fuel", choices=["fuel", "cost"],
                   help="nlp, dp: what the plan minimises: fuel (default), or cost: fuel, engine maintenance and "
                        "the battery's weighted wear at --economics' prices")
    o.add_argument("--wear-weight", type=wear_weight, default=1.0,
                   help="--objective cost: the weight of the battery's wear (1: at its price, default)")
    o.add_argument("--wear-front", type=wear_front, default=None, metavar="W,W,...",
                   help="--objective cost: the fuel optimum and the cost optimum at each of these wear weights, "
                        "replayed: the trade-off between fuel and battery life (a figure with --out)")
    o.add_argument("--depot-charge", action="store_true",
                   help="nlp, dp: the shift ends at a depot whose charger (--economics' [depot]) charges the battery "
                        "back from the grid: the plan chooses its end SOC")
    o.add_argument("--economics", default=ECONOMICS, metavar="FILE",
                   help=f"nlp, dp: the prices of the cost objective and of the replay's cost keys (default {ECONOMICS})")
    o.add_argument("--out", help="folder for the plan (CSV) and figures")
    o.add_argument("--json", action="store_true", help="print one JSON object")


def _compare_parser(sub):
    c = sub.add_parser("compare", help="every strategy against the optimum, duty by duty: report, tables, figures")
    c.add_argument("--vehicle", default="cases/vehicles/hybrid744.toml", help="hybrid vehicle case (TOML)")
    c.add_argument("--baseline", default="cases/vehicles/loco744.toml",
                   help="vehicle of the conventional strategy (default the diesel 744)")
    c.add_argument("--duty", nargs="+", action="extend", default=None, metavar="FILE",
                   help="duty cases (default cases/duties/duty5.toml); e.g. --duty cases/duties/*.toml")
    c.add_argument("--strategies", default=",".join(COMPARE_STRATEGIES),
                   help=f"comma-separated (default all: {','.join(COMPARE_STRATEGIES)})")
    c.add_argument("--out", default="reports", help="report folder (default reports)")
    c.add_argument("--dt", type=plant_dt, default=0.1, help="plant step [s] (default 0.1)")
    c.add_argument("--step", type=step, default=1.0,
                   help="decision interval of NLP, DP and bound, control step of the MPC [s] (default 1)")
    c.add_argument("--workers", type=workers, default=None, help="processes (default: all cores)")
    c.add_argument("--economics", default=ECONOMICS, metavar="FILE",
                   help=f"prices, costs and emission factors of the cost keys and the payback (default {ECONOMICS})")
    c.add_argument("--tune-on", nargs="+", action="extend", default=None, metavar="FILE", dest="tune_on",
                   help="tune the strategies' free parameters on these duties, judge them on the other --duty ones")
    c.add_argument("--perturb", action="append", default=[], choices=["heavier", "extra-stop", "longer-dwells"],
                   help="also run every judged duty as it really happens (as ems simulate --perturb; repeatable, "
                        "applied in turn): the MPC previews it as planned, the plans and the bound are its hindsight")
    c.add_argument("--json", action="store_true", help="print the results object (results.json) instead")


def _reproduce_parser(sub):
    r = sub.add_parser("reproduce", help="the paper's study: 3 variants x 8 duties, report beside the paper's figures")
    r.add_argument("--cases", default="cases", help="case folder with vehicles/ and duties/ (default cases)")
    r.add_argument("--out", default="reports/paper", help="report folder (default reports/paper)")
    r.add_argument("--dt", type=plant_dt, default=0.1, help="time step [s] (default 0.1)")
    r.add_argument("--workers", type=workers, default=None, help="processes (default: all cores)")
    r.add_argument("--json", action="store_true", help="print the whole table as one JSON object")
    r.add_argument("--no-sensitivity", action="store_true",
                   help="skip the rows that run the study again with each modelling choice replaced")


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
    w.add_argument("--workers", type=workers, default=None, help="processes (default: all cores)")
    w.add_argument("--out", default="reports/sweep", help="folder of results.csv, results.parquet, figures "
                                                          "(run again to resume; default reports/sweep)")
    w.add_argument("--dt", type=plant_dt, default=0.1, help="plant step [s] (default 0.1)")
    w.add_argument("--step", type=step, default=1.0, help="decision interval of the bound [s] (default 1)")
    w.add_argument("--objective", choices=["fuel", "cost"], default="fuel",
                   help="fuel (default): fuel and gap to the bound; cost: also every run's costs and each "
                        "scenario's cost of ownership per year, the cost-optimal size per strategy")
    w.add_argument("--economics", default=None, metavar="FILE",
                   help=f"--objective cost: prices, costs and emission factors (default {ECONOMICS})")
    w.add_argument("--json", action="store_true", help="print one JSON object (the rows included)")


INTERRUPT_GRACE_S = 5.0   # after Ctrl-C, the most the command may take to end by its own exception handling


def _hard_interrupt():
    sys.stderr.write("ems: interrupted\n")
    sys.stderr.flush()
    os._exit(130)


def _on_sigint(signum, frame):
    """Ctrl-C: raise KeyboardInterrupt as Python does, and end the process ``INTERRUPT_GRACE_S`` later if that
    exception is swallowed (one raised inside a C callback, such as llvmlite's object cache while numba
    compiles, is printed as 'ignored' and the run goes on)."""
    timer = threading.Timer(INTERRUPT_GRACE_S, _hard_interrupt)
    timer.daemon = True
    timer.start()
    raise KeyboardInterrupt


def _unraisable(hook):
    """``sys.unraisablehook`` that keeps a swallowed KeyboardInterrupt off stderr (one line for Ctrl-C)."""
    def quiet(unraisable):
        if not isinstance(unraisable.exc_value, KeyboardInterrupt):
            hook(unraisable)
    return quiet


@contextlib.contextmanager
def _interrupts(command_line: bool):
    """On the command line (not when ``main`` is called from Python): ``_on_sigint`` for SIGINT and the quiet
    unraisable hook, both restored after."""
    if not command_line or threading.current_thread() is not threading.main_thread():
        yield
        return
    previous, hook = signal.signal(signal.SIGINT, _on_sigint), sys.unraisablehook
    sys.unraisablehook = _unraisable(hook)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        sys.unraisablehook = hook


def main(argv=None):
    """Run the command of ``argv``; the exit code: 0 done, 1 a run or solver that failed (one line on stderr
    saying why), 2 bad input (one line naming the file, field and value, or the option), 130 Ctrl-C."""
    with _interrupts(argv is None):
        return _main(argv)


def _main(argv):
    try:
        args = build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except (CaseError, UsageError, SizeError) as exc:
        sys.stderr.write(f"ems: error: {exc}\n")
        return 2
    except SolverError as exc:
        sys.stderr.write(f"ems: solver: {exc}\n")
        return 1
    except RunError as exc:
        sys.stderr.write(f"ems: run: {exc}\n")
        return 1
    except KeyboardInterrupt:  # Ctrl-C: one line, no traceback, the shell's code for SIGINT
        sys.stderr.write("ems: interrupted\n")
        return 130
    except BrokenPipeError:  # output piped into `head`: stop quietly
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    raise SystemExit(main())
