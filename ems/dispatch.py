"""The compiled switch from a controller's ``kind`` to its decision function (see ``ems.base``).

Numba caches a kernel on disk only when the functions it calls are fixed at compile time, so the
simulator calls this one function, and every compiled strategy adds a branch here.
"""

from ems.base import (
    KIND_BATTERY_PREFERRED,
    KIND_CONVENTIONAL,
    KIND_DIESEL_PREFERRED,
    KIND_PLAN,
    KIND_SETPOINT,
    NO_CAP_W,
    OBS_DT,
    OBS_P_CH_MAX,
    OBS_P_DIS_MAX,
    OBS_P_NEED,
    OBS_SOC,
    SP_FALLBACK,
    SP_FINISHED,
    SP_ON,
    SP_REQUEST,
    SP_RULE_STATE,
    SP_SOC_CAP,
    SP_TRAC_CAP,
    SP_TRIM,
)
from ems.optimal.plan_follower import plan_decide
from ems.rules.strategies import (
    battery_preferred_decide,
    bus_takes_W,
    charge_cap_W,
    charging_request_W,
    conventional_decide,
    diesel_preferred_decide,
)
from sim.numba_cache import cached_njit


@cached_njit()
def setpoint_decide(p, cs, obs):
    """A set-point controller's decision (``ems.base``, ``SP_*``), written by its Python side between
    segments; ``p`` are the battery-preferred rule's parameters when the controller has a fallback or an
    SOC cap (capacity ``p[0]``, largest generator power ``p[1]``)."""
    on, req, fin = cs[SP_ON] != 0.0, cs[SP_REQUEST], cs[SP_FINISHED] != 0.0
    if cs.shape[0] > SP_FALLBACK and cs[SP_FALLBACK] != 0.0:
        on, req, cap, fin = battery_preferred_decide(p, cs[SP_RULE_STATE:], obs)
        return on, req, cap, NO_CAP_W, fin
    trac_cap = cs[SP_TRAC_CAP] if cs.shape[0] > SP_TRAC_CAP else NO_CAP_W
    if cs.shape[0] > SP_SOC_CAP and cs[SP_SOC_CAP] > 0.0:
        cap = min(charge_cap_W(obs[OBS_SOC], cs[SP_SOC_CAP], p[0], obs[OBS_DT]), obs[OBS_P_CH_MAX])
        if on:
            req = charging_request_W(req, p[1], obs[OBS_P_NEED], cap, obs[OBS_P_DIS_MAX])
        return on, req, cap, trac_cap, fin
    if cs.shape[0] > SP_TRIM and cs[SP_TRIM] != 0.0:
        req = bus_takes_W(req, obs[OBS_P_NEED], obs[OBS_P_CH_MAX])
    return on, req, NO_CAP_W, trac_cap, fin


@cached_njit()
def decide(kind, p, cs, obs):
    """(engine_on, generator DC power request [W], battery charge cap [W], traction DC power cap [W],
    run finished) for controller ``kind``. A plan follower caps traction at its reference run's, a set-point
    controller where it says (``SP_TRAC_CAP``); the rules never do."""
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
        return setpoint_decide(p, cs, obs)
    return False, 0.0, NO_CAP_W, NO_CAP_W, True
