"""Rule-based strategies (paper section V.B, Table IV).

Every decision function returns ``(engine_on, generator DC power request [W], battery charge cap [W],
run finished)``. The battery, directly on the bus, takes what the generator set and the loads leave,
within its own limits and the strategy's charge cap (a cap below the battery's own limit sends the
surplus to the braking resistor); this is how "charging stops at 95 %" is expressed.

``conventional``: the diesel 744 (no battery). The generator set follows the bus demand (traction plus
aux), ramped by the engine controller. The engine idles for ``idle_shutdown_s`` (15 min, paper section
V.B) after every stop and after the end of the duty, then stops; it restarts when traction is asked for.
The run ends when the engine has stopped after the end of the duty, so that the final 15 minutes of
idling are in the fuel (the reported duty duration ends with the duty, see ``sim.results``).

``diesel-preferred``: the hybrid 744 with the engine as its preferred source. While the train moves the
generator set follows the bus demand up to its maximum; the battery covers what the engine cannot give
yet (its power ramp and speed-up, Fig. 27) and any demand above its maximum. In deceleration the engine
gives nothing but what the aux needs and the battery takes the recuperated energy; at standstill the
engine charges the battery at its best point (least fuel per DC kWh, ``sim.components.genset``). Charging
stops at 95 % SOC. The engine follows the diesel's start-stop rule (it stops after 15 min standing,
not while it still charges, and restarts on traction demand); our reading: the paper gives the 15 min
as protection of the engine, which holds for the smaller engine too. After the duty the engine charges
the battery to 95 % at its best point and the run ends there; that charging is in fuel and duration
(``after_duty_s``).

``battery-preferred``: the engine is off while SOC stays above 50 %; below, it starts and charges at its
best point until SOC is back at 95 %, then stops. After the duty it charges to 95 % the same way and
the run ends once SOC is there. The engine is off when the duty starts.

Options common to both hybrids: the thresholds, the charging power (default: the best point), an
optional minimum on-time (default 0, as in the paper). Engine starts are counted by the simulator.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ems.base import (
    KIND_BATTERY_PREFERRED,
    KIND_CONVENTIONAL,
    KIND_DIESEL_PREFERRED,
    NO_CAP_W,
    OBS_DT,
    OBS_DUTY_DONE,
    OBS_ENGINE_ON,
    OBS_MODE,
    OBS_P_CH_MAX,
    OBS_P_DIS_MAX,
    OBS_P_NEED,
    OBS_SOC,
)
from sim.driver import STANDING
from sim.numba_cache import cached_njit

jit = cached_njit()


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
    return on, max(obs[OBS_P_NEED], 0.0), NO_CAP_W, finished


@dataclass(frozen=True)
class _Hybrid:
    """Parameters shared by the two hybrid rules (defaults: the paper's values)."""
    capacity_Wh: float               # battery capacity, for the charge cap at the stop threshold
    p_max_W: float                   # largest DC power of the generator set (``sim.components.genset``)
    p_charge_W: float                # charging power: the best point by default (``for_vehicle``)
    soc_stop: float = 0.95           # charging stops here (paper)
    soc_end: float = 0.95            # the run ends once SOC is back here (paper)
    min_on_s: float = 0.0            # minimum engine on-time (paper: none)

    def engine_on_at_start(self) -> bool:
        return True

    @classmethod
    def for_vehicle(cls, vehicle, **options):
        from sim.components.genset import best_charging_power_W, max_dc_power_W
        if not vehicle.battery.present:
            raise ValueError(f"strategy {cls.name!r} needs a battery; vehicle {vehicle.name!r} has none")
        eng, gen = vehicle.engine, vehicle.generator
        p_max = max_dc_power_W(eng, gen)
        if options.get("p_charge_W") is None:
            options["p_charge_W"] = best_charging_power_W(eng, gen)
        return cls(capacity_Wh=vehicle.battery.capacity_Wh, p_max_W=p_max, **options)


@dataclass(frozen=True)
class DieselPreferred(_Hybrid):
    idle_shutdown_s: float = 900.0   # the diesel's start-stop rule, kept for the smaller engine
    name: str = "diesel-preferred"
    kind: int = KIND_DIESEL_PREFERRED

    def parameters(self) -> np.ndarray:
        return np.array([self.capacity_Wh, self.p_max_W, self.p_charge_W, self.soc_stop, self.soc_end,
                         self.min_on_s, self.idle_shutdown_s])

    def initial_state(self) -> np.ndarray:
        return np.zeros(2)  # [time standing, time since the engine started]


@dataclass(frozen=True)
class BatteryPreferred(_Hybrid):
    soc_start: float = 0.50          # the engine starts below this SOC (paper)
    name: str = "battery-preferred"
    kind: int = KIND_BATTERY_PREFERRED

    def parameters(self) -> np.ndarray:
        return np.array([self.capacity_Wh, self.p_max_W, self.p_charge_W, self.soc_stop, self.soc_end,
                         self.min_on_s, self.soc_start])

    def engine_on_at_start(self) -> bool:
        return False

    def initial_state(self) -> np.ndarray:
        return np.zeros(2)  # [charging, time since the engine started]


@jit
def charge_cap_W(soc, soc_stop, capacity_Wh, dt):
    """Charge power [W] that brings the stored energy to ``soc_stop`` within this step (0 above it)."""
    return max((soc_stop - soc) * capacity_Wh * 3600.0 / dt, 0.0)


@jit
def bus_takes_W(p_request, p_need, cap):
    """A generator request [W] no larger than the loads ``p_need`` plus what the battery may still take
    (``cap``): nothing the generator delivers goes to the braking resistor."""
    return min(p_request, max(p_need + cap, 0.0))


@jit
def charging_request_W(p_charge, p_max, p_need, cap, p_dis_max):
    """Generator request while charging: the charging power, no more than the loads plus what the battery
    may still take, no less than what the loads need beyond the battery's discharge limit."""
    p = bus_takes_W(p_charge, p_need, cap)
    p = max(p, p_need - p_dis_max)
    return min(max(p, 0.0), p_max)


@jit
def diesel_preferred_decide(p, cs, obs):
    """Diesel-preferred hybrid; see the module docstring. p = parameters(), cs = [standing s, on s]."""
    capacity, p_max, p_charge, soc_stop, soc_end, min_on, idle_s = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    dt, soc, p_need = obs[OBS_DT], obs[OBS_SOC], obs[OBS_P_NEED]
    mode = int(obs[OBS_MODE])
    was_on = obs[OBS_ENGINE_ON] != 0.0
    done = obs[OBS_DUTY_DONE] != 0.0
    cap = min(charge_cap_W(soc, soc_stop, capacity, dt), obs[OBS_P_CH_MAX])
    cs[1] = cs[1] + dt if was_on else 0.0
    if done:
        target_cap = charge_cap_W(soc, soc_end, capacity, dt)
        charge = soc < soc_end - 1e-4
        on = charge or (was_on and cs[1] < min_on)
        req = charging_request_W(p_charge, p_max, p_need, min(target_cap, obs[OBS_P_CH_MAX]),
                                 obs[OBS_P_DIS_MAX]) if on else 0.0
        return on, req, target_cap, not on
    if mode == STANDING:
        cs[0] += dt
        charge = soc < soc_stop - 1e-4
        on = was_on and (charge or cs[0] < idle_s or cs[1] < min_on)
        req = charging_request_W(p_charge, p_max, p_need, cap, obs[OBS_P_DIS_MAX]) if charge \
            else min(max(p_need, 0.0), p_max)
        return on, req, cap, False
    cs[0] = 0.0
    # moving: follow the demand; in braking the demand is negative, so the battery takes the recuperation
    return True, min(max(p_need, 0.0), p_max), cap, False


@jit
def battery_preferred_decide(p, cs, obs):
    """Battery-preferred hybrid; see the module docstring. p = parameters(), cs = [charging, on s]."""
    capacity, p_max, p_charge, soc_stop, soc_end, min_on, soc_start = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    dt, soc, p_need = obs[OBS_DT], obs[OBS_SOC], obs[OBS_P_NEED]
    was_on = obs[OBS_ENGINE_ON] != 0.0
    done = obs[OBS_DUTY_DONE] != 0.0
    cs[1] = cs[1] + dt if was_on else 0.0
    stop = soc_end if done else soc_stop
    if soc < soc_start or (done and soc < soc_end - 1e-4):
        cs[0] = 1.0
    elif soc >= stop - 1e-4:
        cs[0] = 0.0
    on = cs[0] != 0.0 or (was_on and cs[1] < min_on)
    cap = min(charge_cap_W(soc, stop, capacity, dt), obs[OBS_P_CH_MAX])
    req = charging_request_W(p_charge, p_max, p_need, cap, obs[OBS_P_DIS_MAX]) if on else 0.0
    return on, req, cap, done and not on


STRATEGIES = {"conventional": Conventional, "diesel-preferred": DieselPreferred,
              "battery-preferred": BatteryPreferred}


def make_controller(name: str, vehicle=None, **options):
    """The rule strategy ``name`` for ``vehicle`` (the hybrids read the battery and the generator set)."""
    try:
        cls = STRATEGIES[name]
    except KeyError:
        raise ValueError(f"unknown strategy {name!r} (known: {', '.join(sorted(STRATEGIES))})") from None
    if issubclass(cls, _Hybrid):
        if vehicle is None:
            raise ValueError(f"strategy {name!r} needs the vehicle")
        return cls.for_vehicle(vehicle, **options)
    return cls(**options)
