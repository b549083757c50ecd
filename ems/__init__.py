"""Energy management of a series-hybrid shunting locomotive: everything that decides the split between the
engine and the battery, and the public Python API.

The public names (``__all__``) are those of ``ems.api``: load or build a vehicle and a duty, simulate a
strategy, optimise the split (NLP, DP), bound it, run the MPC, compare, sweep and reproduce the paper's
study; their results are ``ems.runs``' objects with ``to_dict()`` (the command line's JSON) and
``to_pandas()``. They are imported when first used, so ``import ems`` (and the command line) stays quick.

Examples
--------
>>> import ems
>>> vehicle = ems.load_vehicle("cases/vehicles/hybrid744.toml")
>>> run = ems.simulate(vehicle, ems.load_duty("cases/duties/duty6.toml"), "battery-preferred")
>>> run.summary.completed
True
"""
__all__ = [
    "load_vehicle", "vehicle_from_dict", "load_duty", "duty_from_dict", "perturb", "strategies",
    "simulate", "run_mpc", "optimize", "wear_front", "lower_bound", "own_bound", "gap_pct", "compare", "reproduce",
    "sweep", "Run", "Optimum", "WearFront", "LowerBound", "Comparison", "Reproduction", "Sweep", "RunSummary",
    "CaseError",
]


def __getattr__(name):
    if name in __all__:
        from ems import api
        return getattr(api, name)
    raise AttributeError(f"module 'ems' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *__all__])
