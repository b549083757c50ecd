"""Rule-based strategies.

``conventional``: the diesel 744 (no battery). The generator set follows the bus demand (traction plus
aux), ramped by the engine controller. The engine idles for ``idle_shutdown_s`` (15 min, paper section
V.B) after every stop and after the end of the duty, then stops; it restarts when traction is asked for.
The run ends when the engine has stopped after the end of the duty, so that the final 15 minutes of
idling are in the fuel (the reported duty duration ends with the duty, see ``sim.results``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from ems.base import (KIND_CONVENTIONAL, OBS_DT, OBS_DUTY_DONE, OBS_ENGINE_ON, OBS_MODE, OBS_P_NEED)

jit = numba.njit(cache=True)


@dataclass(frozen=True)
class Conventional:
    """Diesel 744: load following with 15-minute idle shutdown."""
    idle_shutdown_s: float = 900.0  # paper, section V.B
    name: str = "conventional"
    kind: int = KIND_CONVENTIONAL

    def parameters(self) -> np.ndarray:
        return np.array([self.idle_shutdown_s])

    def initial_state(self) -> np.ndarray:
        return np.zeros(2)  # [time since traction was last asked for, end of duty seen]

    def engine_on_at_start(self) -> bool:
        return True


@jit
def conventional_decide(p, cs, obs):
    """Returns (engine_on, generator DC power request [W], run finished)."""
    dt = obs[OBS_DT]
    traction_wanted = obs[OBS_MODE] != 0.0 and obs[OBS_DUTY_DONE] == 0.0
    on = obs[OBS_ENGINE_ON] != 0.0
    if obs[OBS_DUTY_DONE] != 0.0 and cs[1] == 0.0:
        cs[1] = 1.0  # end of the duty: a running engine idles its 15 minutes from here
        cs[0] = 0.0
    if traction_wanted:
        cs[0] = 0.0
        on = True
    else:
        cs[0] += dt
        if cs[0] >= p[0]:
            on = False
    finished = obs[OBS_DUTY_DONE] != 0.0 and not on
    return on, max(obs[OBS_P_NEED], 0.0), finished


STRATEGIES = {"conventional": Conventional}


def make_controller(name: str, **options):
    try:
        cls = STRATEGIES[name]
    except KeyError:
        raise ValueError(f"unknown strategy {name!r} (known: {', '.join(sorted(STRATEGIES))})") from None
    return cls(**options)
