"""Option types and checks shared by the subcommands, and the errors ``ems.cli.main`` reports.

The errors live here, not in ``ems.cli``, so that the command modules can raise them without importing
the command line (no import cycle, and one class even when ``ems.cli`` runs as ``__main__``).
"""
from __future__ import annotations

import argparse
import math


class UsageError(ValueError):
    """An option value is wrong."""


class SolverError(RuntimeError):
    """An optimiser gave no usable answer (its status is in the message)."""


def number(name, *, lower, strict, integer=False):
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


def positive(name):
    return number(name, lower=0, strict=True)


def nonnegative(name):
    return number(name, lower=0, strict=False)


def count_named(name):
    return number(name, lower=1, strict=False, integer=True)


count = count_named("--log-every")


def horizon(text):
    """argparse type of --horizon: seconds > 0, or 'duty' (also 'inf') for the whole duty."""
    if text.strip().lower() in ("duty", "inf"):
        return math.inf
    return positive("--horizon")(text)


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


def check_step(args):
    """--step must be a whole number of plant steps (--dt): the optimisers' intervals are made of them."""
    from ems.optimal.demand import steps_per_interval
    try:
        steps_per_interval(args.step, args.dt)
    except ValueError:
        raise UsageError(f"--step: {args.step:g} s must be a whole multiple of --dt {args.dt:g} s") from None


def unique_duties(args):
    """--duty without repeats (default duty 5), every file read here: a bad one is one clear line before any
    worker starts."""
    from sim.cases.duties import load_duty
    duties = list(dict.fromkeys(args.duty or ["cases/duties/duty5.toml"]))
    for duty in duties:
        load_duty(duty)
    return duties
