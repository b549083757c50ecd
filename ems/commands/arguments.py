"""Option types and checks shared by the subcommands, and the errors ``ems.cli.main`` reports.

The errors live here, not in ``ems.cli``, so that the command modules can raise them without importing
the command line (no import cycle, and one class even when ``ems.cli`` runs as ``__main__``).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path


class UsageError(ValueError):
    """An option value is wrong."""


class SolverError(RuntimeError):
    """An optimiser gave no usable answer (its status is in the message)."""


class RunError(RuntimeError):
    """A run completed but its figures cannot be trusted (``ems.commands.checks``): exit 1 with the reason."""


def number(name, *, lower, strict, integer=False, practical=None, unit="", why=""):
    """argparse type: a finite number above ``lower`` (``strict``: not equal to it) and, if given, within the
    closed ``practical`` range (lo, hi) [``unit``], whose reason ``why`` the message gives."""
    kind = "a whole number" if integer else "a number"
    def parse(text):
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be {kind}, got {text!r}") from None
        if not (math.isfinite(v) and (v > lower if strict else v >= lower)):
            raise argparse.ArgumentTypeError(f"{name} must be {'>' if strict else '>='} {lower:g}, got {text!r}")
        if practical is not None and not practical[0] <= v <= practical[1]:
            u = f" {unit}" if unit else ""
            raise argparse.ArgumentTypeError(f"{name} must be in [{practical[0]:g}, {practical[1]:g}]{u}"
                                             f"{f' ({why})' if why else ''}, got {text!r}")
        return v
    return parse


def positive(name, practical=None, unit="", why=""):
    return number(name, lower=0, strict=True, practical=practical, unit=unit, why=why)


def nonnegative(name, practical=None, unit="", why=""):
    return number(name, lower=0, strict=False, practical=practical, unit=unit, why=why)


def count_named(name, practical=None, why=""):
    return number(name, lower=1, strict=False, integer=True, practical=practical, why=why)


# ---- the options' practical ranges (each with its reason; sim.limits bounds the runs they make) -------
# the plant step: below 1 ms a shift is tens of millions of steps; above 1 s the engine's speed-up and
# power ramps (1-3 s) and the train control's braking are not resolved (duty 5, battery-preferred: fuel
# 1 % below the 0.1 s run at 1 s, 2.3 % at 2 s, and the time lost a factor 8 off)
PLANT_DT_S = (0.001, 1.0)
# the optimisers' decision interval and the MPC's control step: a whole number of plant steps, at most a
# minute (an engine start, a stop's braking and the ramps are averaged out over longer intervals)
DECISION_S = (0.1, 60.0)
# the MPC's preview: up to 4 h (longer than any shipped duty: use 'duty' for the whole duty); the QP grows
# with it (one interval per coarse_s)
HORIZON_S = (1.0, 4 * 3600.0)
REPEAT = (1, 100)            # rounds of a duty in a shift (100 of the shortest shipped duty: 80 h, over sim.limits)
LOG_EVERY = (1, 1_000_000)   # log every N-th step: beyond a million steps nothing but the last row is logged
WORKERS = (1, 256)           # processes: each holds a few hundred MB; more than 256 is a slip
# the DP's grids, measured on duty 5 (hybrid 744, fuel at the start SOC; 601 points, 51 levels: 9.72 kg):
# 301 SOC points 9.75 kg, 201 points 9.81 kg (+0.9 %), 101 points 12.41 kg (+28 %), 51 points 14.41 kg
# (+48 %): below 201 points the optimum means nothing. 5 engine levels give 9.74 kg (+0.2 %), 11 levels
# 9.72 kg. The upper limits bound the DP's tables in memory (points x levels x intervals).
SOC_POINTS = (201, 5001)
LEVELS = (5, 501)
MIN_ON_OFF_S = (0.0, 3600.0)  # minimum engine on/off time: an hour at most (longer is minutes typed as seconds)
START_COST_KG = (0.0, 1.0)    # fuel of an engine start: the simulator's is about 5 g; 1 kg is 200 starts

plant_dt = positive("--dt", PLANT_DT_S, "s", "the plant step: 1 ms to 1 s resolve the engine and the train")
decision_dt = positive("--dt", DECISION_S, "s", "the decision interval: a whole number of plant steps, "
                                                "at most a minute")
step = positive("--step", DECISION_S, "s", "the decision interval: a whole number of plant steps, "
                                           "at most a minute")
repeat = count_named("--repeat", REPEAT, "rounds of a duty in a shift")
workers = count_named("--workers", WORKERS, "processes")
soc_points = count_named("--soc-points", SOC_POINTS, "a coarser SOC grid gives optima that mean nothing; "
                                                     "a finer one does not fit in memory")
levels = count_named("--levels", LEVELS, "fewer engine power levels give optima that mean nothing; "
                                         "more do not fit in memory")
count = count_named("--log-every", LOG_EVERY)
min_on_off = {name: nonnegative(name, MIN_ON_OFF_S, "s", "an hour at most") for name in ("--min-on", "--min-off")}
start_cost = nonnegative("--start-cost", START_COST_KG, "kg", "a start burns about 5 g")
# the cost objective's wear weight: 0 (the wear free) to 1000 times the battery's price (beyond, the fuel is
# a rounding error of the objective and the plans stop moving); a front of at most 12 weights (each is a
# solve and a replay)
WEAR_WEIGHT = (0.0, 1000.0)
WEAR_FRONT_POINTS = 12
wear_weight = nonnegative("--wear-weight", WEAR_WEIGHT, "", "0: the wear free, 1: the battery at its price")


def wear_front(text):
    """argparse type of --wear-front: comma-separated wear weights (``WEAR_WEIGHT``), 1 to
    ``WEAR_FRONT_POINTS`` of them, no two equal."""
    parse = nonnegative("--wear-front", WEAR_WEIGHT, "", "0: the wear free, 1: the battery at its price")
    weights = [parse(t.strip()) for t in text.split(",") if t.strip()]
    if not 1 <= len(weights) <= WEAR_FRONT_POINTS or len(set(weights)) != len(weights):
        raise argparse.ArgumentTypeError(f"--wear-front must be 1 to {WEAR_FRONT_POINTS} different weights separated "
                                         f"by commas, got {text!r}")
    return weights


def horizon(text):
    """argparse type of --horizon: seconds > 0 (``HORIZON_S``), or 'duty' (also 'inf') for the whole duty."""
    if text.strip().lower() in ("duty", "inf"):
        return math.inf
    return positive("--horizon", HORIZON_S, "s", "longer previews: 'duty' for the whole duty")(text)


def options(pairs):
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


def check_options(strategy, opts: dict, vehicle) -> dict:
    """``--option`` values of ``strategy`` (``options``' dict) checked against the strategy's own ranges for
    ``vehicle`` (``ems.registry.check_options``) before any work: an unknown option or a value outside its
    range is a UsageError naming it. Returns ``opts`` (whole numbers where the range is of whole numbers)."""
    from ems import registry
    try:
        return registry.check_options(strategy, opts, vehicle,
                                      hint="; horizon: --horizon" if registry.get(strategy).family == "mpc" else "")
    except ValueError as exc:
        raise UsageError(f"--option: {exc}") from None


def check_step(args):
    """--step must be a whole number of plant steps (--dt): the optimisers' intervals are made of them."""
    from ems.optimal.demand import steps_per_interval
    try:
        steps_per_interval(args.step, args.dt)
    except ValueError:
        raise UsageError(f"--step: {args.step:g} s must be a whole multiple of --dt {args.dt:g} s") from None


def check_run_size(duty, dt_s, log_every=1):
    """The run of ``duty`` at the plant step ``dt_s`` [s] fits in ``sim.limits`` (steps, logged bytes), judged
    by the duty's shortest possible duration before anything runs; a UsageError on --dt otherwise."""
    from sim.cases.duties import KIND_TRACE, shortest_duration_s
    from sim.channels import N_CHANNELS
    from sim.limits import SizeError, check_steps
    a = duty.arrays
    duration = float(a.trace_t_s[-1]) if a.kind == KIND_TRACE else shortest_duration_s(a)[0]
    try:
        check_steps(duration, dt_s, log_every, N_CHANNELS, f"{duty.path} at least")
    except SizeError as exc:
        raise UsageError(f"--dt: {exc}") from None


def unique_duties(args):
    """--duty without repeats (default duty 5), every file read here and its run's size checked at --dt: a
    bad one is one clear line before any worker starts."""
    from sim.cases.duties import load_duty
    duties = list(dict.fromkeys(args.duty or ["cases/duties/duty5.toml"]))
    for duty in duties:
        check_run_size(load_duty(duty), args.dt)
    return duties


ECONOMICS = "cases/economics/cz_2024.toml"   # the shipped economics file (cases/SOURCES.md#economics)


def economics_file(path) -> Path:
    """The file of ``--economics``: as given, except that the default, when the working folder has no
    ``cases/`` (``ems`` run from elsewhere with every other file named), is the shipped file of the checkout
    ``ems`` runs from, so that such a command line keeps working."""
    p = Path(path)
    if str(path) == ECONOMICS and not p.exists():
        shipped = Path(__file__).resolve().parents[2] / ECONOMICS
        if shipped.is_file():
            return shipped
    return p
