"""The diesel 744's rule (paper section V.B): load following with idle shutdown.

The generator set follows the bus demand (traction plus aux), ramped by the engine controller. The
engine idles for ``idle_shutdown_s`` (15 min, paper section V.B) after every stop in the duty and for
``cooldown_s`` after the end of the duty (the cool-down of every engine, ``ems.rules.cooldown``: 15 min by
default, as the paper), then stops; it restarts when traction is asked for. The run ends when the engine
has stopped after the end of the duty, so that the final idling is in the fuel (the reported duty
duration ends with the duty, see ``sim.results``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ems.rules.cooldown import COOLDOWN_RANGE, COOLDOWN_S
from sim.control import NO_CAP_W, Decision, register_decision
from sim.driver import STANDING
from sim.numba_cache import cached_njit

T_QUIET, DUTY_END_SEEN = range(2)  # the rule's state: time since traction was last asked for [s], flag


class ConventionalParams(NamedTuple):
    idle_shutdown_s: float   # the start-stop rule: the engine stops after standing this long in the duty
    cooldown_s: float        # and idles this long after the duty's end


@cached_njit()
def conventional_decide(p, cs, obs):
    """Load following; the engine stops after ``p.idle_shutdown_s`` without traction demand in the duty, and
    ``p.cooldown_s`` after the duty's end."""
    traction_wanted = obs.mode != STANDING and not obs.duty_done
    on = obs.engine_on
    if obs.duty_done and cs[DUTY_END_SEEN] == 0.0:
        cs[DUTY_END_SEEN] = 1.0  # end of the duty: a running engine idles its 15 minutes from here
        cs[T_QUIET] = 0.0
    if traction_wanted:
        cs[T_QUIET] = 0.0
        on = True
    else:
        cs[T_QUIET] += obs.dt_s
        if cs[T_QUIET] >= (p.cooldown_s if obs.duty_done else p.idle_shutdown_s):
            on = False
    finished = obs.duty_done and not on
    return Decision(on, max(obs.p_need_W, 0.0), NO_CAP_W, NO_CAP_W, finished)


register_decision(ConventionalParams, conventional_decide)


@dataclass(frozen=True)
class Conventional:
    """Diesel 744: load following with 15-minute idle shutdown."""
    idle_shutdown_s: float = 900.0  # paper, section V.B
    cooldown_s: float = COOLDOWN_S  # the same cool-down as every engine's (``ems.rules.cooldown``)
    name: str = "conventional"

    def parameters(self) -> ConventionalParams:
        return ConventionalParams(float(self.idle_shutdown_s), float(self.cooldown_s))

    def initial_state(self) -> np.ndarray:
        return np.zeros(2)

    def engine_on_at_start(self) -> bool:
        return True

    @classmethod
    def for_vehicle(cls, vehicle, **options):
        return cls(**options)

    @classmethod
    def option_ranges(cls, vehicle) -> dict:
        """Each option's range (lo, hi, unit, why), checked by the command line before the run."""
        return {"idle_shutdown_s": IDLE_SHUTDOWN_RANGE, "cooldown_s": COOLDOWN_RANGE}


# a day at most: a longer idle before shutdown is a slip (minutes typed as seconds, or hours as minutes)
IDLE_SHUTDOWN_RANGE = (0.0, 86400.0, "s", "idling before the engine stops: a day at most")
