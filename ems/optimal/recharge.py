"""Fuel at the start SOC: a run's SOC difference priced at the simulator's own cost of a real recharge.

Runs end at different SOCs; to compare their fuel, each is brought back to the battery's start SOC.
A deficit is made good the way a locomotive would make it good: after the run it stands (no traction),
its aux run as the simulator runs them (24 V grid, traction-motor blowers at their minimum, engine
cooling, the compressor as the reservoir asks), the engine starts (unless it still runs) and the
generator set is held at its best charging point (``sim.components.genset.best_charging_power_W``)
until the SOC is back at the start SOC. The recharge is the battery-preferred rule's after-duty charge
(``ems.rules.hybrid``, with its thresholds at the start SOC), run by the simulator's own compiled
segment (``sim.simulator.run_segment``) from the run's end state (``after_run``: its engine, air
reservoir, compressor and train) or from a standing locomotive (``at_soc``: for a plan, which has no
end state). Its fuel is the simulator's.

Why the recharge's whole fuel, aux included: a run that ends at its start SOC is done, and a run that
ends emptier is done only once it is recharged; during that recharge the locomotive is awake and the
engine pays its aux. Pricing it instead as the recharge's extra fuel over standing with the engine off
for the same time compares with a locomotive that is not at the start SOC either (standing with the
engine off, the battery feeds the aux and falls further), and it would leave out fuel a run that charges
in its own time pays. A run that charges itself after the duty (the rules do) pays exactly this recharge,
so ending emptier and being recharged here costs what charging in the run costs, plus any engine start
the run avoided: no run ranks better by ending emptier. (A start costs fuel through the ramp and the
spin-up from idle: the starter's energy is an input of the simulator's balance, not fuel.)

A surplus (a run ending above its start SOC) is credited conservatively at the recharge's marginal
fuel per stored joule (``marginal_rate``): the fuel that holding the best point, aux running, burns per
joule it stores, measured as the difference of two simulated recharges that end at the start SOC and
start ``RATE_SPAN_SOC`` apart, so that their start and ramp cancel. A surplus shortens a later recharge
by its stored energy but does not spare that recharge its start, so the credit is that marginal rate
and never the cost of a recharge of the same size (which includes the start and ramp): a surplus is
credited no more than the same deficit costs. The same rate prices what a recharge leaves within the
rule's threshold (``ems.rules.hybrid.SOC_TOL``) of the start SOC, and a deficit below it (the rule
does not start the engine for it): the correction is continuous at the start SOC and at most
``SOC_TOL`` times the capacity at that rate there.

A vehicle without a battery has no correction.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ems.rules.hybrid import SOC_TOL, BatteryPreferred
from sim import xp_numpy
from sim.backend import on
from sim.cases.duties import KIND_TRACE, DutyArrays
from sim.channels import N_CHANNELS
from sim.components import battery as bat_eq
from sim.driver import STANDING
from sim.plant import plant_of
from sim.simulator import run_segment
from sim.state import (
    FINISHED,
    N_ENERGY,
    N_STATE,
    RUNNING,
    S_AIR_BAR,
    S_DUTY_DONE,
    S_DUTY_END_T,
    S_ENGINE_ON,
    S_FUEL_KG,
    S_MODE,
    S_MOVE,
    S_OMEGA,
    S_SOC,
    S_STALL_T,
    S_STATUS,
    S_T,
    S_U_DC,
    S_V,
    STATUS_TEXT,
)

DT_S = 0.1                # plant step of a recharge with no run to continue [s] (the simulator's default)
RATE_BASE_SOC = 0.02      # the shorter rate recharge: long enough that the start and ramp are over
RATE_SPAN_SOC = 0.05      # the longer one starts this much lower: the held stretch the rate is taken over
MAX_RECHARGE_S = 6 * 3600.0  # a recharge that has not ended by then cannot (the set cannot feed the aux)
LOG_EVERY = 2**40         # the recharge logs its last step only (no channels are read)


class RechargeError(ValueError):
    """A recharge that cannot end (the generator set at its best point does not feed the aux)."""


@dataclass(frozen=True)
class Recharge:
    """The price of a run's SOC difference to its start SOC."""
    kg: float                 # fuel of the correction [kg]: > 0 a recharge, < 0 the credit of a surplus
    s: float                  # how long the recharge ran [s] (< 0: the recharge time a surplus saves)
    soc_from: float           # the run's end SOC [-]
    soc_to: float             # the start SOC it is brought back to [-]
    kg_per_kWh: float         # the marginal fuel per stored kWh (best point held, aux running)

    def keys(self, fuel_kg: float) -> dict:
        """The JSON keys of a run whose own fuel is ``fuel_kg`` [kg]: ``fuel_soc_corrected_kg``,
        ``recharge_kg`` and ``recharge_s``."""
        return {"fuel_soc_corrected_kg": fuel_kg + self.kg, "recharge_kg": self.kg, "recharge_s": self.s}


NO_CORRECTION = Recharge(0.0, 0.0, math.nan, math.nan, math.nan)


def after_run(result) -> Recharge:
    """The recharge that brings a simulated run (``sim.results.Result``) back to its start SOC, continued
    from the run's end state with the run's duty and plant step; ``NO_CORRECTION`` without a battery. A rule's
    recharge ends with the rule's own cool-down (``cooldown_s``, ``ems.rules.cooldown``), as its run does, so
    that a rule cannot rank better by leaving its recharge, and the cool-down after it, to the correction;
    the MPC and the plans, whose runs have no cool-down, recharge without one."""
    vehicle = result.vehicle
    if not vehicle.battery.present:
        return NO_CORRECTION
    st = _standing(np.array(result.state, dtype=np.float64))
    return _price(vehicle, st, result.duty.arrays, np.array(result.arrivals, dtype=np.float64), result.dt_s,
                  float(st[S_SOC]), cooldown_s=float(getattr(result.controller, "cooldown_s", 0.0)))


def at_soc(vehicle, soc_end: float, *, engine_on: bool = False, dt_s: float = DT_S) -> Recharge:
    """The recharge from ``soc_end`` [-] back to the start SOC of a locomotive standing alone (no train),
    its engine running at idle (``engine_on``) or stopped, its reservoir full: for a plan or a summary,
    which have no end state. ``NO_CORRECTION`` without a battery."""
    if not vehicle.battery.present:
        return NO_CORRECTION
    duty, arrivals = _standing_duty(dt_s)
    return _price(vehicle, _standing_state(vehicle, soc_end, engine_on, dt_s), duty, arrivals, dt_s, soc_end)


def fuel_at_start_soc_kg(vehicle, summary: dict) -> float:
    """A run's fuel [kg] (``sim.results.Result.summary``) at the start SOC, recharged by ``at_soc`` with the
    engine stopped (every strategy stops it when it finishes); a vehicle without a battery has none.
    ``after_run`` prices a run with its own end state."""
    if not vehicle.battery.present:
        return summary["fuel_kg"]
    return summary["fuel_kg"] + at_soc(vehicle, summary["soc_end"]).kg


def run_keys(result) -> dict:
    """``Recharge.keys`` of a simulated run (``after_run``)."""
    return after_run(result).keys(float(result.summary()["fuel_kg"]))


def marginal_rate(vehicle, target: float, dt_s: float = DT_S) -> tuple[float, float]:
    """Fuel and time per joule stored [kg/J, s/J] while the recharge holds the best point, aux running:
    the difference of two recharges of a standing locomotive (engine stopped) to ``target`` [-], from
    ``target - RATE_BASE_SOC`` and ``RATE_SPAN_SOC`` lower, whose start and ramp cancel. The window is
    moved up if it would reach within 1 % of the battery's lowest SOC."""
    bat = vehicle.battery
    hi = max(target, bat.soc_min + 0.01 + RATE_BASE_SOC + RATE_SPAN_SOC)
    duty, arrivals = _standing_duty(dt_s)
    runs = []
    for soc0 in (hi - RATE_BASE_SOC, hi - RATE_BASE_SOC - RATE_SPAN_SOC):
        fuel, duration, soc1 = _hold(vehicle, _standing_state(vehicle, soc0, False, dt_s), duty, arrivals.copy(),
                                     hi, dt_s)
        runs.append((fuel, duration, (soc1 - soc0) * bat.capacity_J))
    (f1, t1, e1), (f2, t2, e2) = runs
    return (f2 - f1) / (e2 - e1), (t2 - t1) / (e2 - e1)


def _price(vehicle, st, duty_arrays, arrivals, dt_s, soc_end, cooldown_s: float = 0.0) -> Recharge:
    """The price of ending at ``soc_end``: a deficit is recharged from the state ``st`` (``_hold``) and what the
    recharge leaves within the rule's threshold of the start SOC is priced at the marginal rate; a surplus is
    credited at the marginal rate (module docstring)."""
    bat = vehicle.battery
    target = float(bat.soc_initial)
    kg_per_J, s_per_J = marginal_rate(vehicle, target, dt_s)
    fuel, duration, soc = 0.0, 0.0, soc_end
    if soc_end < target - SOC_TOL:   # the rule would not start the engine for less
        fuel, duration, soc = _hold(vehicle, st, duty_arrays, arrivals, target, dt_s, cooldown_s)
    rest_J = (target - soc) * bat.capacity_J       # > 0: left below the target; < 0: a surplus
    return Recharge(fuel + rest_J * kg_per_J, duration + rest_J * s_per_J, soc_end, target, kg_per_J * 3.6e6)


def _hold(vehicle, st, duty_arrays, arrivals, target, dt_s, cooldown_s: float = 0.0):
    """Run the battery-preferred rule's after-duty charge to ``target`` and its cool-down ``cooldown_s`` from
    the state ``st`` (changed in place) in the simulator's compiled segment: (fuel [kg], duration [s], SOC
    reached [-])."""
    rule = BatteryPreferred.for_vehicle(vehicle, soc_start=0.0, soc_stop=target, soc_end=target,
                                        cooldown_s=cooldown_s)
    cs, cp, plant = np.array(rule.initial_state(), dtype=np.float64), rule.parameters(), plant_of(vehicle)
    fuel0, t0 = st[S_FUEL_KG], st[S_T]
    acc, log = np.zeros(N_ENERGY), np.empty((4, N_CHANNELS))
    while st[S_STATUS] == RUNNING:
        run_segment(st, acc, cs, log, LOG_EVERY, 2**62, t0 + MAX_RECHARGE_S, arrivals, plant, duty_arrays, cp, dt_s)
    if st[S_STATUS] != FINISHED:
        raise RechargeError(f"the recharge of {vehicle.name!r} from SOC {st[S_SOC]:.4f} to {target:.4f} ended "
                           f"with status {STATUS_TEXT[int(st[S_STATUS])]!r} after {st[S_T] - t0:.0f} s")
    return float(st[S_FUEL_KG] - fuel0), float(st[S_T] - t0), float(st[S_SOC])


def _standing(st):
    """A run's end state as the start of its recharge: standing, the duty over, running again."""
    st[S_V], st[S_MODE], st[S_STALL_T] = 0.0, STANDING, 0.0
    st[S_DUTY_DONE], st[S_STATUS] = 1.0, RUNNING
    return st


def _standing_state(vehicle, soc, engine_on, dt_s):
    """The state of a locomotive standing alone at ``soc`` after a duty of one step, as
    ``sim.simulator.simulate`` starts one (engine at idle or stopped, reservoir at its cut-out pressure)."""
    st = np.zeros(N_STATE)
    st[S_T] = st[S_DUTY_END_T] = dt_s
    st[S_MOVE] = -1.0
    st[S_ENGINE_ON] = 1.0 if engine_on else 0.0
    st[S_OMEGA] = vehicle.engine.idle_speed_radps if engine_on else 0.0
    st[S_SOC] = soc
    st[S_U_DC] = on(bat_eq.open_circuit_V, xp_numpy)(soc, vehicle.battery)
    st[S_AIR_BAR] = vehicle.aux.p_off_bar
    return _standing(st)


def _standing_duty(dt_s):
    """A speed trace of one plant step at standstill (no train, level track), and its arrivals (none)."""
    empty = np.zeros(0)
    t = np.array([0.0, dt_s])
    duty = DutyArrays(
        kind=KIND_TRACE, start_dwell_s=0.0, start_wagons=0.0, move_s_end_m=empty, move_x_start_m=empty,
        move_dir=empty, move_cap_mps=empty, move_dwell_s=empty, move_wagon_kg=empty,
        move_wagon_type=np.zeros(0, dtype=np.int64), move_wagons=empty, lim_offset=np.zeros(1, dtype=np.int64),
        lim_s_m=empty, lim_v_mps=empty, grd_offset=np.zeros(1, dtype=np.int64), grd_s_m=empty, grd_permille=empty,
        crv_offset=np.zeros(1, dtype=np.int64), crv_s_m=empty, crv_radius_m=empty,
        trace_t_s=t, trace_v_mps=np.zeros(2), trace_grade_permille=np.zeros(2), trace_wagon_kg=np.zeros(2),
        trace_wagon_type=0, trace_curve_radius_m=np.zeros(2))
    return duty, -np.ones(1)
