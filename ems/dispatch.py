"""The compiled switch from a controller's ``kind`` to its decision function (see ``ems.base``).

Numba caches a kernel on disk only when the functions it calls are fixed at compile time, so the
simulator calls this one function, and every compiled strategy adds a branch here.
"""
import numba

from ems.base import (
    KIND_BATTERY_PREFERRED,
    KIND_CONVENTIONAL,
    KIND_DIESEL_PREFERRED,
    KIND_PLAN,
    KIND_SETPOINT,
    NO_CAP_W,
)
from ems.plan_follower import plan_decide
from ems.rules import (
    battery_preferred_decide,
    conventional_decide,
    diesel_preferred_decide,
)


@numba.njit(cache=True)
def decide(kind, p, cs, obs):
    """(engine_on, generator DC power request [W], battery charge cap [W], traction DC power cap [W],
    run finished) for controller ``kind``. Only a plan follower caps traction (to its reference run's)."""
    if kind == KIND_CONVENTIONAL:
        on, req, cap, fin = conventional_decide(p, cs, obs)
        return on, req, cap, NO_CAP_W, fin
    if kind == KIND_DIESEL_PREFERRED:
        on, req, cap, fin = diesel_preferred_decide(p, cs, obs)
        return on, req, cap, NO_CAP_W, fin
    if kind == KIND_BATTERY_PREFERRED:
        on, req, cap, fin = battery_preferred_decide(p, cs, obs)
        return on, req, cap, NO_CAP_W, fin
    if kind == KIND_PLAN:
        return plan_decide(p, cs, obs)
    if kind == KIND_SETPOINT:
        # cs = [engine_on, power request, finished], written by the Python side between segments
        return cs[0] != 0.0, cs[1], NO_CAP_W, NO_CAP_W, cs[2] != 0.0
    return False, 0.0, NO_CAP_W, NO_CAP_W, True
