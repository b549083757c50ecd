"""The controller interface: what the plant tells a strategy every step, what the strategy answers, the
protocol a strategy implements, and the compiled decision switch.

Every plant step (``sim.plant``, stage 4) the energy management sees an ``Observation`` and answers with
a ``Decision``: whether the engine runs, how much DC power the generator set should deliver, a cap on
battery charging and one on traction power. The battery, directly on the bus, takes the rest within its
limits, the braking resistor what nobody can take.

For speed the decision runs inside the compiled simulator. A strategy has

* typed parameters, ``parameters()``: an instance of a NamedTuple class of its own (floats and float
  arrays, SI units);
* a numba-compiled ``decide(params, state, obs) -> Decision``, registered for that class with
  ``register_decision(ParamsClass, decide)``;
* ``initial_state()``: a float array that ``decide`` may update (timers, latches), and
  ``engine_on_at_start()``.

The plant calls ``decide`` below, the compiled switch: numba picks the implementation registered for the
type of the parameters when it compiles the step (an ``overload``), so the plant never imports a
strategy, a new strategy touches only its own module and the strategy registry (``ems.registry``), and
each strategy's compiled step is cached on disk under its parameters' type (a function passed into
the step as a value would be keyed by an object that is new in every process, and never found again).

A strategy that must run Python (an MPC solving a QP) is a ``SetPointController``: it also has
``control_dt_s`` and ``update(plant_state, state)``, which the simulator calls every ``control_dt_s``
between segments of compiled steps. ``update`` reads the plant's state vector (``sim.state``) and
writes ``state``, which its compiled ``decide`` then reads. ``setpoint_decide`` is the simplest such
``decide``: the state is ``[engine on (1/0), generator DC power request [W], finished (1/0)]``, the
parameters ``NoParameters()``.
"""
from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np
from numba.extending import overload

from sim.numba_cache import cached_njit

NO_CAP_W = 1e30  # a charge or traction cap that leaves the plant's own limits alone [W]


class Observation(NamedTuple):
    """What the energy management sees at the start of a plant step (SI units)."""
    t_s: float            # time
    dt_s: float           # plant step
    mode: int             # train control mode (``sim.driver``: STANDING, ACCEL, COAST, BRAKE, CRUISE)
    p_need_W: float       # DC power the traction and the aux ask of the bus (< 0: braking on offer)
    p_trac_W: float       # DC power of the traction chain alone
    soc: float            # battery state of charge [-] (NaN without a battery)
    p_dis_max_W: float    # battery discharge limit this step
    p_ch_max_W: float     # battery charge limit this step
    duty_done: bool       # the duty has ended (the run may go on: after-duty charging, idling)
    engine_on: bool       # the engine ran in the previous step
    omega_radps: float    # engine speed
    v_mps: float          # train speed
    p_gen_max_W: float    # the engine's rated power
    move: int             # present movement (-1 before the first departure; kept while dwelling)


class Decision(NamedTuple):
    """A strategy's answer for one plant step."""
    engine_on: bool
    p_gen_request_W: float    # DC power asked of the generator set (ramped by the engine controller)
    p_charge_cap_W: float     # the battery takes no more than this (``NO_CAP_W``: its own limit)
    p_traction_cap_W: float   # largest DC power the traction chain may draw when motoring
    finished: bool            # the run may end (once the duty is done)


class Controller(Protocol):
    """What ``sim.simulator.simulate`` needs from a strategy."""
    name: str

    def parameters(self) -> tuple:
        """The typed parameters its registered ``decide`` receives (a NamedTuple, ``register_decision``)."""

    def initial_state(self) -> np.ndarray:
        """Float state of ``decide`` at t = 0."""

    def engine_on_at_start(self) -> bool:
        """Whether the engine is running (at idle) when the duty starts."""


class SetPointController(Controller, Protocol):
    """A controller with a Python side, called between segments of compiled steps."""
    control_dt_s: float

    def update(self, plant_state: np.ndarray, state: np.ndarray) -> None:
        """Read the plant's state vector (``sim.state``) and write the set-points in ``state``."""


class NoParameters(NamedTuple):
    """Parameters of a ``decide`` that needs none."""


def decide(params, state, obs):
    """The compiled decision switch (only callable from compiled code): the ``decide`` registered for the
    type of ``params`` (``register_decision``), applied to the controller's ``state`` and ``obs``."""
    raise NotImplementedError("sim.control.decide is called from compiled code only")


_REGISTERED: dict = {}  # parameters class -> its decide, filled at import time by the strategies' modules


def register_decision(params_class, fn):
    """Make ``decide`` call the compiled ``fn(params, state, obs) -> Decision`` for parameters of the
    NamedTuple class ``params_class``. Returns ``fn``."""
    if _REGISTERED.get(params_class) is fn:
        return fn
    if params_class in _REGISTERED:
        raise ValueError(f"{params_class.__name__} already has a decision: {_REGISTERED[params_class].__name__}")
    _REGISTERED[params_class] = fn

    @overload(decide)
    def _decide_for(params, state, obs):
        if getattr(params, "instance_class", None) is params_class:
            return lambda params, state, obs: fn(params, state, obs)
        return None
    return fn


SP_ON, SP_REQUEST, SP_FINISHED = range(3)  # the state of ``setpoint_decide``
N_SETPOINT = 3


@cached_njit()
def setpoint_decide(params, state, obs):
    """The set-points a Python controller wrote: engine on (1/0), generator DC power request [W],
    finished (1/0); no charge or traction cap."""
    return Decision(state[SP_ON] != 0.0, state[SP_REQUEST], NO_CAP_W, NO_CAP_W, state[SP_FINISHED] != 0.0)


register_decision(NoParameters, setpoint_decide)


def check_parameters(controller) -> None:
    """A TypeError naming the controller unless its parameters' class has a registered decision."""
    cls = type(controller.parameters())
    if cls not in _REGISTERED:
        raise TypeError(f"controller {getattr(controller, 'name', controller)!r}: its parameters "
                        f"({cls.__name__}) have no registered decision (sim.control.register_decision)")


def has_python_side(controller) -> bool:
    """Whether the simulator must call ``controller.update`` every ``control_dt_s``."""
    return callable(getattr(controller, "update", None))
