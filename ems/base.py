"""The controller interface shared by rule strategies, plan followers and MPC.

A controller decides, every plant step, whether the engine runs and how much DC power the generator
set should deliver; the battery (directly on the bus) takes the rest, within its limits, and the
braking resistor what nobody can take. For speed the decision runs inside the compiled simulator:
a controller is described to it by ``kind`` (which compiled decision function, see
``ems.dispatch``), a float parameter vector and a float state vector that the function may update.
A controller that must run Python (an MPC solving a QP) uses the set-point kind: it has
``control_dt_s`` and ``update(state, cs)``, which the simulator calls every ``control_dt_s`` between
segments of compiled steps; ``update`` reads the simulator's state vector (``sim.state``) and writes the
set-point vector ``cs`` (indices ``SP_*``), which the compiled step uses until the next call:
engine on (1/0), generator DC power request [W], finished (1/0), and optionally an SOC above which the
battery takes no more charge (0: none; the request is then trimmed to the loads plus what the battery
may take, as the rules' charging does), a fallback flag: while it is set, the compiled
battery-preferred rule (``ems.rules.strategies``) decides instead, with the controller's ``parameters()`` as its
parameters and ``cs[SP_RULE_STATE:]`` as its state, and a traction cap: the largest DC power [W] the
traction chain may draw when motoring (``NO_CAP_W``: none; not applied while the fallback decides).
And a trim flag: while it is set (and the fallback is not), the generator request is trimmed to the
loads plus what the battery may take, as the rules' charging is, so that the engine never feeds the
braking resistor, whatever the controller's prediction said (a braking it did not foresee).
The plant equations such a controller needs come from ``sim.backend.on``.

Observation vector passed to the decision function each step (indices ``OBS_*``).
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

OBS_T, OBS_DT, OBS_MODE, OBS_P_NEED, OBS_P_TRAC, OBS_SOC, OBS_P_DIS_MAX, OBS_P_CH_MAX, OBS_DUTY_DONE, \
    OBS_ENGINE_ON, OBS_OMEGA, OBS_V, OBS_P_GEN_MAX, OBS_MOVE = range(14)
N_OBS = 14  # OBS_MOVE: index of the present movement (-1 before the first departure; kept while dwelling)

KIND_CONVENTIONAL = 0
KIND_SETPOINT = 1
KIND_DIESEL_PREFERRED = 2
KIND_BATTERY_PREFERRED = 3
KIND_PLAN = 4

SP_ON, SP_REQUEST, SP_FINISHED, SP_SOC_CAP, SP_FALLBACK, SP_TRAC_CAP, SP_TRIM, SP_RULE_STATE = range(8)
N_SP = SP_RULE_STATE + 2  # the battery-preferred rule's state has two entries

NO_CAP_W = 1e30  # a charge or traction cap that leaves the plant's own limits alone


class Controller(Protocol):
    """What ``sim.simulator.simulate`` needs from a controller."""
    name: str
    kind: int

    def parameters(self) -> np.ndarray:
        """Float parameters of the compiled decision function."""

    def initial_state(self) -> np.ndarray:
        """Float state of the compiled decision function at t = 0."""

    def engine_on_at_start(self) -> bool:
        """Whether the engine is running (at idle) when the duty starts."""
