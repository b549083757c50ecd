"""The generator set's steady operating points as seen from the DC bus, from the plant's own equations.

For a DC power request ``P_dc`` the plant's engine controller (``sim.plant``, step 5) asks the rectifier
for ``P_ac = P_dc / eta_rect``, runs the engine at the operating-line speed for ``P_ac`` (Fig. 12) and
loads it with the generator torque that gives ``P_ac`` (eqs. 29-31 inverted). In steady state (no speed
change) the engine's torque is that load torque, so its fuel rate is ``fuel(omega, M)`` (eq. 2 map).
``charging_points`` evaluates this chain on an array of powers with the numpy backend of the same
equations; the best point for charging is the power of least fuel per DC energy delivered.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sim.components import engine as eng_eq
from sim.components import engine_control as ctl_eq
from sim.components import generator as gen_eq
from sim import xp_numpy
from sim.backend import on


class ChargingPoints(NamedTuple):
    p_dc_W: np.ndarray            # DC power delivered by the generator set
    fuel_kgps: np.ndarray         # steady fuel rate at that power
    speed_radps: np.ndarray
    torque_Nm: np.ndarray
    feasible: np.ndarray          # the torque is within the full-load curve


def steady_points(engine, generator, p_dc_W) -> ChargingPoints:
    """Steady operating points of the generator set at the DC powers ``p_dc_W`` (array)."""
    rect_ac = on(gen_eq.rectifier_ac_power_W, xp_numpy)
    speed = on(ctl_eq.optimal_speed_radps, xp_numpy)
    torque_for = on(gen_eq.torque_for_power_Nm, xp_numpy)
    fuel = on(eng_eq.fuel_rate_kgps, xp_numpy)
    maxtrq = on(eng_eq.max_torque_Nm, xp_numpy)
    p_dc = np.asarray(p_dc_W, dtype=float)
    p_ac = rect_ac(p_dc, generator)
    w = np.clip(speed(p_ac, engine), engine.idle_speed_radps, engine.max_speed_radps)
    m = torque_for(w, p_ac, generator)
    return ChargingPoints(p_dc, fuel(w, m, 1.0, engine), w, m, m <= maxtrq(w, engine) + 1e-9)


def charging_points(engine, generator, n: int = 400) -> ChargingPoints:
    """Steady operating points of the generator set for ``n`` DC powers from 0 to its maximum."""
    return steady_points(engine, generator, np.linspace(0.0, max_dc_power_W(engine, generator), n))


def max_dc_power_W(engine, generator) -> float:
    """Largest steady DC power of the generator set [W]: the top of the operating line through the rectifier."""
    return float(engine.oline_power_W[-1] * generator.rectifier_efficiency)


def best_charging_power_W(engine, generator) -> float:
    """DC power [W] at which the generator set burns the least fuel per DC energy (lowest specific fuel
    consumption seen from the bus)."""
    pts = charging_points(engine, generator)
    ok = pts.feasible & (pts.p_dc_W > 0.0)
    sfc = np.where(ok, pts.fuel_kgps / np.where(ok, pts.p_dc_W, 1.0), np.inf)
    return float(pts.p_dc_W[int(np.argmin(sfc))])
