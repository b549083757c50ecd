"""The compiled switch from a controller's ``kind`` to its decision function (see ``ems.base``).

Numba caches a kernel on disk only when the functions it calls are fixed at compile time, so the
simulator calls this one function, and every compiled strategy adds a branch here.
"""
import numba

from ems.base import KIND_CONVENTIONAL, KIND_SETPOINT
from ems.rules import conventional_decide


@numba.njit(cache=True)
def decide(kind, p, cs, obs):
    """(engine_on, generator DC power request [W], run finished) for controller ``kind``."""
    if kind == KIND_CONVENTIONAL:
        return conventional_decide(p, cs, obs)
    if kind == KIND_SETPOINT:
        # cs = [engine_on, power request, finished], written by the Python side between segments
        return cs[0] != 0.0, cs[1], cs[2] != 0.0
    return False, 0.0, True
