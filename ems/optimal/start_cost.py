"""What an engine start costs the optimisers, calibrated on the simulator's own generator-set stage.

The DP (``ems.optimal.dp``) and the NLP (``ems.optimal.nlp``) plan in intervals of ``dt`` at steady operating
points. The simulator's start is not steady: the starter brings the rotor to idle, the engine controller ramps
the DC request (``ramp_up_Wps``), and the engine's torque accelerates the rotor from idle to the operating-line
speed (eqs. 1-10). What the start burns beyond the optimiser's own model of it is charged as a fixed fuel per
start, ``start_cost_kg``, computed here and not typed in:

1. **The simulator's start.** ``sim.sources.genset_step`` (stage 5 of ``sim.plant``) is stepped at the
   simulator's step ``sim_dt_s`` from a stopped engine that is asked for the best charging point
   (``sim.components.genset.best_charging_power_W``) and held there for ``HOLD_S``, long enough for speed and
   power to settle (a longer hold adds steady running, which cancels below). The engine-cooling aux is the
   simulator's (``engine_aux_W`` of the previous step's engine power, off in the step of the start). Summed:
   fuel ``F_sim`` and net DC energy (generator minus its cooling) ``E_sim``. The starter's energy to idle is not
   fuel (the simulator books it apart) and is not counted.
2. **The model's start**, the same request as the optimiser's intervals carry it, each interval at the steady
   operating point (``steady_points``) with its cooling: the DP's at the best point from the first interval
   (``ramp_dt_s=None``), the NLP's along its interval ramp (``ramp_powers_W``): ``F_model``, ``E_model``.
3. Each is set against the steady fuel of its net DC energy at the best point, ``E f_best / P_net,best``: the
   energy a start withholds is made up by the plan elsewhere, at about the best point. The start cost is the
   difference of the two excesses,

       c = (F_sim - E_sim f_best / P_net,best) - (F_model - E_model f_best / P_net,best).

   For the DP (second term zero) that is the rotor's spin-up from idle to the best point's speed plus the
   ramp's running at low load; for the NLP, whose interval ramp already books most of the latter, it is
   mostly the spin-up. A plan that starts towards another power than the best point differs from this by the
   ramp's few seconds at that power, which the calibration does not follow.

``start_fuel_kg`` (the spin-up alone, from the rotor's kinetic energy) is the hand check of the first part.
"""
from __future__ import annotations

import numpy as np

from ems.optimal.demand import engine_aux_W
from sim.components.genset import best_charging_power_W, steady_points
from sim.sources import genset_step

HOLD_S = 20.0     # a start and its hold [s]: speed and power settle within the ramp's 4 s for the C15
SIM_DT_S = 0.1    # the simulator's default step [s] (``sim.simulator.simulate``)


def start_fuel_kg(vehicle) -> float:
    """Fuel [kg] of the rotor's spin-up alone: the engine and generator rotor's kinetic energy from idle to the
    best point's speed (eq. 1 integrated), supplied at the engine's efficiency at that point. About 3 g for
    the C15."""
    eng, gen = vehicle.engine, vehicle.generator
    pt = steady_points(eng, gen, [best_charging_power_W(eng, gen)])
    w, mdot = pt.speed_radps[0], pt.fuel_kgps[0]
    efficiency = pt.p_mech_W[0] / (mdot * eng.fuel_lhv_Jpkg)
    return 0.5 * eng.inertia_kgm2 * (w * w - eng.idle_speed_radps ** 2) / (efficiency * eng.fuel_lhv_Jpkg)


def first_interval_cap_W(vehicle, dt_s: float, sim_dt_s: float = SIM_DT_S) -> float:
    """Mean DC request [W] of the simulator's ramp over the first interval ``dt_s`` after a start: the ramp
    (``sim.components.engine_control.ramp_W``) from zero gives ``j up sim_dt`` in the step ``j``, whose mean
    over the interval's ``dt / sim_dt`` steps is ``up (dt + sim_dt) / 2``. Later intervals' means differ by
    ``up dt``, as the ramp constraint between intervals has it."""
    return vehicle.engine.ramp_up_Wps * 0.5 * (dt_s + sim_dt_s)


def ramp_powers_W(vehicle, p_W: float, dt_s: float, n: int, sim_dt_s: float = SIM_DT_S) -> np.ndarray:
    """The NLP's ramp after a start towards ``p_W`` [W], ``n`` intervals of ``dt_s``: the first interval at
    ``first_interval_cap_W``, each next one ``up dt`` higher, none above ``p_W``."""
    up = vehicle.engine.ramp_up_Wps * dt_s
    return np.minimum(first_interval_cap_W(vehicle, dt_s, sim_dt_s) + up * np.arange(n), p_W)


def simulated_start(vehicle, p_W: float, hold_s: float = HOLD_S, sim_dt_s: float = SIM_DT_S):
    """The simulator's generator-set stage from a stopped engine asked for ``p_W`` [W] over ``hold_s``: (fuel [kg],
    net DC energy [J]: generator output minus the engine cooling as the simulator's aux stage asks for it)."""
    eng, gen = vehicle.engine, vehicle.generator
    was_on, omega, p_ramp, p_eng = False, 0.0, 0.0, 0.0
    fuel = energy = 0.0
    for _ in range(int(round(hold_s / sim_dt_s))):
        fan = float(engine_aux_W(vehicle, 1.0 if was_on else 0.0, p_eng))
        gs = genset_step(was_on, omega, p_ramp, True, p_W, eng, gen, sim_dt_s)
        fuel += gs.mdot * sim_dt_s
        energy += (gs.p_gen_dc - fan) * sim_dt_s
        was_on, omega, p_ramp, p_eng = True, gs.omega1, gs.p_ramp, gs.t_eng * gs.w_mean
    return fuel, energy


def modelled_start(vehicle, p_W: float, hold_s: float = HOLD_S, ramp_dt_s: float | None = None,
                   sim_dt_s: float = SIM_DT_S):
    """The same start in the optimiser's steady intervals: (fuel [kg], net DC energy [J]). ``ramp_dt_s`` None:
    at ``p_W`` from the first instant (the DP); otherwise the NLP's interval ramp (``ramp_powers_W``)."""
    if ramp_dt_s is None:
        p, dt = np.array([p_W]), hold_s
    else:
        n = int(round(hold_s / ramp_dt_s))
        p, dt = ramp_powers_W(vehicle, p_W, ramp_dt_s, n, sim_dt_s), ramp_dt_s
    pts = steady_points(vehicle.engine, vehicle.generator, p)
    fan = engine_aux_W(vehicle, 1.0, pts.p_mech_W)
    return float(np.sum(pts.fuel_kgps) * dt), float(np.sum(p - fan) * dt)


def start_cost_kg(vehicle, ramp_dt_s: float | None = None, sim_dt_s: float = SIM_DT_S) -> float:
    """Fuel [kg] per engine start beyond the optimiser's own model of it (module docstring, steps 1-3):
    ``ramp_dt_s`` None for a model that starts at full power (the DP), the interval length for one that ramps
    in intervals (the NLP)."""
    eng, gen = vehicle.engine, vehicle.generator
    p_best = best_charging_power_W(eng, gen)
    pt = steady_points(eng, gen, [p_best])
    per_joule = pt.fuel_kgps[0] / (p_best - float(engine_aux_W(vehicle, 1.0, pt.p_mech_W[0])))
    f_sim, e_sim = simulated_start(vehicle, p_best, sim_dt_s=sim_dt_s)
    f_mod, e_mod = modelled_start(vehicle, p_best, ramp_dt_s=ramp_dt_s, sim_dt_s=sim_dt_s)
    return (f_sim - e_sim * per_joule) - (f_mod - e_mod * per_joule)
