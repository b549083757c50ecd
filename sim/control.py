"""The controller interface: what the plant tells a strategy every step, what the strategy answers, and
the protocol a strategy implements.

Every plant step (``sim.plant``, stage 4) the energy management sees an ``Observation`` and answers with
a ``Decision``: whether the engine runs, how much DC power the generator set should deliver, a cap on
battery charging and one on traction power. The battery, directly on the bus, takes the rest within its
limits, the braking resistor what nobody can take.

For speed the decision runs inside the compiled simulator. A strategy hands the simulator

* ``decide``: a numba-compiled function ``decide(params, state, obs) -> Decision``;
* ``parameters()``: its typed parameters (a ``NamedTuple`` of floats and float arrays), passed to
  ``decide`` unchanged;
* ``initial_state()``: a float array that ``decide`` may update (timers, latches);
* ``engine_on_at_start()``.

The simulator compiles its time loop once per ``decide`` function (numba specialises on the function
passed in and caches each specialisation on disk), so a new strategy needs no change here or in the
plant: its own module and the strategy registry (``ems.registry``) are all it touches.

A strategy that must run Python (an MPC solving a QP) is a ``SetPointController``: it also has
``control_dt_s`` and ``update(plant_state, state)``, which the simulator calls every ``control_dt_s``
between segments of compiled steps. ``update`` reads the plant's state vector (``sim.state``) and
writes ``state``, which its compiled ``decide`` then reads. ``setpoint_decide`` is the simplest such
``decide``: the state is ``[engine on (1/0), generator DC power request [W], finished (1/0)]``.
"""
from __future__ import annotations

from typing import Callable, NamedTuple, Protocol

import numpy as np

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
    decide: Callable          # numba-compiled ``decide(params, state, obs: Observation) -> Decision``

    def parameters(self) -> tuple:
        """The typed parameters ``decide`` receives (a NamedTuple)."""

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


SP_ON, SP_REQUEST, SP_FINISHED = range(3)  # the state of ``setpoint_decide``
N_SETPOINT = 3


@cached_njit()
def setpoint_decide(params, state, obs):
    """The set-points a Python controller wrote: engine on (1/0), generator DC power request [W],
    finished (1/0); no charge or traction cap."""
    return Decision(state[SP_ON] != 0.0, state[SP_REQUEST], NO_CAP_W, NO_CAP_W, state[SP_FINISHED] != 0.0)


def has_python_side(controller) -> bool:
    """Whether the simulator must call ``controller.update`` every ``control_dt_s``."""
    return callable(getattr(controller, "update", None))
