"""The equivalent consumption minimisation strategy (ECMS) and its adaptive form (A-ECMS).

Method
------
At every plant step the strategy chooses the engine's state and the generator set's DC power ``P`` that
minimise the equivalent fuel rate

    J(P) = mdot(P) + s * P_int(P) / Q_lhv                                             [kg/s]

where ``mdot(P)`` is the steady generator set's fuel rate at ``P`` (``sim.components.genset.steady_points``:
operating line, inverted generator, fuel map; 0 with the engine off), ``Q_lhv`` the fuel's lower heating
value and ``P_int`` the battery's internal (chemical) power, ``U_oc I`` for the terminal power the bus
leaves it (``sim.components.battery.open_circuit_V``, ``current_A``: eqs. 11-12, so the battery's loss is
in it). The terminal power is the bus balance (``sim.components.bus.battery_power_W``) with the aux the
engine's running adds (its cooling, ``sim.components.aux.engine_aux_W``, as the DP and the bound book it),
clipped at the battery's charge limit of this step (the surplus goes to the braking resistor, as the
plant sends it); a power beyond its discharge limit is not a candidate. ``s`` is the equivalence factor
(dimensionless): the fuel energy one joule of stored energy is worth. It is Pontryagin's costate on the
stored energy, times ``Q_lhv``: for a duty whose battery limits do not bind, the split that minimises
this Hamiltonian at every instant with the right constant ``s`` is the fuel-optimal one, which is why the
strategy is the standard real-time benchmark of hybrid energy management.

The candidates are the engine off and ``LEVELS`` DC powers from idle (0) to the set's largest, with the
best point (least fuel per DC energy) added, their fuel and cooling aux precomputed once into the
parameters (``candidates``). The search is a loop over them with the battery's open-circuit voltage and
resistance computed once per step (``sim.components.battery.current_at_A``), so that the step costs well
under a microsecond on top of a rule's (``benchmarks/ecms_speed.py``). The grid's 12 kW spacing costs
little: the fuel hardly moves with the number of levels where the factor is off the jump described below.

Engine start, stop and minimum on-time
--------------------------------------
A start costs ``start_cost_kg``: the calibrated fuel of the simulator's start beyond the same energy at
the best point (``ems.optimal.start_cost.start_cost_kg``, the DP's, since this model too runs the set at
its steady point from the first instant; 5.2 g for the C15). An instantaneous cost cannot weigh a
one-off cost against a rate without knowing how long the rate will last, which a causal strategy does
not know. The strategy therefore buys a start by the break-even rule of the rent-or-buy problem (which
there never pays more than twice what knowing the future would): a stopped engine starts once the
saving it has forgone, ``(J_off - J_on)`` summed over the present spell in which running is the cheaper,
has reached the start's cost (at once if the battery alone cannot feed the bus). A running engine stops
by the same rule turned round: once running has cost a start more than stopping would have, summed over
the present spell in which stopping is the cheaper (a stop itself is free, but a restart is not;
stopping as soon as off is the cheaper, or after 0.3 of a start's cost, burned 0.6 and 0.13 kg more over
duties 1-4, each duty with its own factor). Once
started, the engine runs at least ``min_on_s`` (default 10 s: the ramp to the best point takes about 3 s;
5, 10 and 30 s were within 0.01 kg of each other over duties 1-4), always at the cheapest on-candidate;
the stop's sum runs during the minimum on-time too.

The equivalence factor
----------------------
``ecms``: a constant ``s``. ``Ecms.for_duty`` (called by ``ems compare``, ``ems sweep`` and ``ems simulate``
with the duty as planned) finds the duty's factor when the option is not given, by bisection for a
charge-sustaining run (``charge_sustaining_factor``): the run's end SOC rises with ``s``, and the factor is
the one whose run ends within ``SOC_TOL`` of its start SOC. On five of the eight shipped duties no factor
does: the end SOC jumps across the start SOC within 1e-6 of the factor, because with a constant factor
charging at a standstill costs the same at every SOC, so that just above a threshold (about 2.58-2.61 for
the hybrid 744, the best point's price plus the charging loss) every standstill charges up to the charge
derating and just below it none does; the search then takes the cheaper of the two runs at the start SOC.
Without a duty (``for_vehicle``) the default is the price of stored energy made at the best point,
``Q_lhv mdot_best / (P_best - cooling)`` (``best_point_factor``, 2.573 for the hybrid 744).

``a-ecms``: ``s`` adapted online from the SOC's deviation from its target, proportional-integral with
anti-windup, clamped to ``[s_min, s_max]``, and needing no knowledge of the duty:

    e = soc_target - soc,   s = clip(s_initial + kp e + ki_per_s integral(e dt), s_min, s_max)

The integral is held within what the clamp leaves the proportional part (integrator clamping), so it never
winds up beyond the clamp: the factor leaves the clamp as soon as the error turns. The factor is frozen
after the duty's end. Defaults: the initial factor is the best point's price (``best_point_factor``), the
target the battery's start SOC, the clamp [1.5, 4.0] (below the set's least marginal price, 2.2, every
factor makes the same decisions, and above 4 only the set's last 13 kW, at a marginal price of 11, would
change). The gains and the target were tuned on duties 1-4 only (least fuel at the start SOC summed over
them; the grid and its figures are in the commit that set them), and judged on duties 5-8; a lower target
than the start SOC was worse at every gain. ``ems compare --tune-on`` tunes them again on the duties given
(``tuning_grid``).

Cool-down
---------
``cooldown_s`` (default 0): a running engine that the strategy would stop idles unloaded that long first,
serving only the aux (``ems.rules.cooldown.cooling_request_W``); if the strategy wants it loaded again
meanwhile, it runs loaded and the cool-down starts again at the next stop. The default is 0, as for the
MPC and the optimisers, and not the paper's rules' 900 s: ECMS is compared with the optimum, which is
not bound by the rule, and its short blocks do not survive a long cool-down: with 900 s every spell of
idling ends in a peak that wants the engine loaded again, so the engine never stops and the run burns more
than the battery-preferred rule's (measured on duty 5, README). A strategy bound by the cool-down should charge in few long
blocks, as the rules do. After the duty a running engine completes its minimum on-time, then its
cool-down, then stops, and the run finishes (``Decision.finished``).

Both strategies start with the engine off and leave the charge and traction caps to the plant.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ems.rules.charging import bus_takes_W
from ems.rules.cooldown import COOLDOWN_RANGE, cooling_request_W
from ems.rules.hybrid import DEPOT_RANGE
from sim.components import battery as bat_eq
from sim.control import NO_CAP_W, Decision, register_decision
from sim.numba_cache import cached_njit

jit = cached_njit()
stage = cached_njit(inline="always")   # inlined into the decision: no call, no reference counting per candidate

LEVELS = 33        # on-candidates from idle to the set's largest DC power (12 kW apart for the C15), and the best point
MIN_ON_S = 10.0    # default minimum on-time [s] (module docstring)
BRACKET = 1e-6     # the factor's bisection stops when its bracket is this narrow (a jump of the end SOC, below)
SOC_TOL = 0.001    # a charge-sustaining run ends within this of its start SOC (0.2 kWh of the hybrid 744's 207)
FACTOR_RANGE = (0.5, 10.0, "", "fuel energy per stored energy; the best point's price is 2.57 for the hybrid 744")

# the state: time on [s]; time since the engine was last wanted loaded [s]; the duty's end seen (1/0); the
# engine-cooling aux the previous step's request adds [W]; the equivalence factor; the SOC error's integral [s];
# the saving a stopped engine has forgone and the excess a running one has cost in the present spell [kg]
T_ON, T_COOL, END_SEEN, FAN_W, FACTOR, INTEGRAL, GAIN, EXCESS = range(8)
N_STATE = 8


class EcmsParams(NamedTuple):
    p_W: np.ndarray           # on-candidates: DC power of the generator set, ascending [W]
    fuel_kgps: np.ndarray     # its steady fuel rate [kg/s]
    fan_W: np.ndarray         # the engine-cooling aux running at it adds [W]
    bat: tuple                # battery parameters (``sim.cases.params.BatteryParams``)
    q_lhv_Jpkg: float         # fuel's lower heating value
    p_max_W: float            # largest DC power of the set
    start_cost_kg: float      # fuel of a start beyond its energy at the best point
    min_on_s: float
    cooldown_s: float
    s_initial: float          # equivalence factor at the start [-]
    s_min: float              # its clamp
    s_max: float
    kp: float                 # proportional gain [-] per unit of SOC error
    ki_per_s: float           # integral gain [1/s] per unit of SOC error
    soc_target: float


@stage
def best_on(p, base_W, soc, scale, p_dis_max, p_ch_max):
    """The cheapest on-candidate: (index, its equivalent fuel rate [kg/s]); the largest power and +inf when
    none keeps the battery within its discharge limit. ``base_W``: the bus demand without the engine's
    cooling; ``scale``: the factor over the heating value [kg/J]."""
    best_k, best_j = p.p_W.shape[0] - 1, math.inf
    u_oc, r = bat_eq.open_circuit_V(soc, p.bat), bat_eq.resistance_ohm(p.bat)
    for k in range(p.p_W.shape[0]):
        pb = base_W + p.fan_W[k] - p.p_W[k]
        if pb > p_dis_max:
            continue
        clipped = pb < -p_ch_max
        if clipped:
            pb = -p_ch_max
        j = p.fuel_kgps[k] + scale * u_oc * bat_eq.current_at_A(pb, u_oc, r)
        if j < best_j:
            best_k, best_j = k, j
        if clipped:  # higher powers only feed the resistor: the same battery power for more fuel
            break
    return best_k, best_j


@stage
def off_cost(p, base_W, soc, scale, p_dis_max, p_ch_max):
    """Equivalent fuel rate [kg/s] with the engine off; +inf when the battery alone cannot feed the bus."""
    if base_W > p_dis_max:
        return math.inf
    pb = max(base_W, -p_ch_max)
    return scale * bat_eq.open_circuit_V(soc, p.bat) * bat_eq.current_A(pb, soc, p.bat)


@jit
def adapted_factor(p, cs, soc, dt):
    """The equivalence factor after this step's SOC (module docstring): PI on ``soc_target - soc``, the integral
    held within what the clamp leaves the proportional part (anti-windup), clamped; constant when both gains
    are 0 (``ecms``)."""
    e = p.soc_target - soc
    cs[INTEGRAL] += e * dt
    if p.ki_per_s > 0.0:
        lo = (p.s_min - p.s_initial - p.kp * e) / p.ki_per_s
        hi = (p.s_max - p.s_initial - p.kp * e) / p.ki_per_s
        cs[INTEGRAL] = min(max(cs[INTEGRAL], lo), hi)
    return min(max(p.s_initial + p.kp * e + p.ki_per_s * cs[INTEGRAL], p.s_min), p.s_max)


@jit
def ecms_decide(p, cs, obs):
    """ECMS and A-ECMS; see the module docstring."""
    dt, soc, done, was_on = obs.dt_s, obs.soc, obs.duty_done, obs.engine_on
    cs[T_ON] = cs[T_ON] + dt if was_on else 0.0
    if not done:
        cs[FACTOR] = adapted_factor(p, cs, soc, dt)
    scale = cs[FACTOR] / p.q_lhv_Jpkg
    base = obs.p_need_W - (cs[FAN_W] if was_on else 0.0)
    k, j_on = best_on(p, base, soc, scale, obs.p_dis_max_W, obs.p_ch_max_W)
    j_off = off_cost(p, base, soc, scale, obs.p_dis_max_W, obs.p_ch_max_W)
    if done and cs[END_SEEN] == 0.0:
        cs[END_SEEN] = 1.0     # a running engine completes its minimum on-time, then cools down from here
        cs[T_COOL] = 0.0
    must_run = was_on and cs[T_ON] < p.min_on_s
    if done:
        wanted = must_run
    elif was_on:
        cs[GAIN] = 0.0
        excess = j_on - j_off
        cs[EXCESS] = cs[EXCESS] + excess * dt if excess > 0.0 else 0.0
        wanted = must_run or cs[EXCESS] <= p.start_cost_kg
    else:
        cs[EXCESS] = 0.0
        gain = j_off - j_on
        cs[GAIN] = cs[GAIN] + gain * dt if gain > 0.0 else 0.0
        wanted = math.isinf(j_off) or cs[GAIN] >= p.start_cost_kg
    if wanted:
        cs[T_COOL] = 0.0
        on = True
        req = bus_takes_W(p.p_W[k], obs.p_need_W, obs.p_ch_max_W)   # nothing for the resistor
        req = min(max(req, obs.p_need_W - obs.p_dis_max_W, 0.0), p.p_max_W)
    elif was_on and cs[T_COOL] < p.cooldown_s:
        cs[T_COOL] += dt
        on = True
        req = cooling_request_W(obs.p_need_W, obs.p_trac_W, p.p_max_W)
    else:
        on, req = False, 0.0
    cs[FAN_W] = np.interp(req, p.p_W, p.fan_W) if on else 0.0
    return Decision(on, req, NO_CAP_W, NO_CAP_W, done and not on)


register_decision(EcmsParams, ecms_decide)


# ---- the generator set's candidates, from the plant's equations ------------------------------------
def candidates(vehicle, levels: int = LEVELS):
    """On-candidates of ``vehicle``'s generator set: (DC power [W], steady fuel rate [kg/s], engine-cooling
    aux [W]) at ``levels`` powers from idle to the largest and at the best point, ascending."""
    from ems.optimal.demand import engine_aux_W
    from sim.components.genset import (
        best_charging_power_W,
        max_dc_power_W,
        steady_points,
    )
    eng, gen = vehicle.engine, vehicle.generator
    p = np.unique(np.append(np.linspace(0.0, max_dc_power_W(eng, gen), levels), best_charging_power_W(eng, gen)))
    pts = steady_points(eng, gen, p)
    if not np.all(pts.feasible):
        raise ValueError(f"vehicle {vehicle.name!r}: an ECMS candidate lies beyond the engine's full-load torque")
    return p, np.asarray(pts.fuel_kgps, dtype=float), np.asarray(engine_aux_W(vehicle, 1.0, pts.p_mech_W), dtype=float)


def best_point_factor(vehicle) -> float:
    """The price of stored energy made at the best point, as an equivalence factor [-]: the fuel energy
    ``Q_lhv mdot`` the set burns there per joule it gives the bus beyond its own cooling. About 2.6 for the
    hybrid 744: an ECMS with it charges where the set's marginal cost beats the best point's."""
    from ems.optimal.demand import engine_aux_W
    from sim.components.genset import best_charging_power_W, steady_points
    eng, gen = vehicle.engine, vehicle.generator
    p = best_charging_power_W(eng, gen)
    pt = steady_points(eng, gen, [p])
    net = p - float(engine_aux_W(vehicle, 1.0, pt.p_mech_W[0]))
    return float(eng.fuel_lhv_Jpkg * pt.fuel_kgps[0] / net)


# ---- the strategies --------------------------------------------------------------------------------
@dataclass(frozen=True)
class _EcmsBase:
    p_W: np.ndarray = field(repr=False, compare=False)
    fuel_kgps: np.ndarray = field(repr=False, compare=False)
    fan_W: np.ndarray = field(repr=False, compare=False)
    bat: tuple = field(repr=False, compare=False)
    q_lhv_Jpkg: float
    p_max_W: float
    start_cost_kg: float
    min_on_s: float = MIN_ON_S
    cooldown_s: float = 0.0           # not the rules' 900 s (module docstring)
    depot_charge: float = 0.0         # 1: the depot charges the battery to its start SOC after the shift (ems.depot)

    def engine_on_at_start(self) -> bool:
        return False

    def initial_state(self) -> np.ndarray:
        cs = np.zeros(N_STATE)
        cs[FACTOR] = self.parameters().s_initial
        return cs

    @classmethod
    def _plant(cls, vehicle) -> dict:
        """What both read from the vehicle: candidates, battery, heating value, start cost."""
        from ems.optimal.start_cost import start_cost_kg
        from sim.components.genset import max_dc_power_W
        if not vehicle.battery.present:
            raise ValueError(f"strategy {cls.name!r} needs a battery; vehicle {vehicle.name!r} has none")
        p, fuel, fan = candidates(vehicle)
        return dict(p_W=p, fuel_kgps=fuel, fan_W=fan, bat=vehicle.battery, q_lhv_Jpkg=float(vehicle.engine.fuel_lhv_Jpkg),
                    p_max_W=max_dc_power_W(vehicle.engine, vehicle.generator), start_cost_kg=start_cost_kg(vehicle))

    @classmethod
    def option_ranges(cls, vehicle) -> dict:
        """Each option's range (lo, hi, unit, why), checked by the command line before the run."""
        return {"min_on_s": (0.0, 3600.0, "s", "an hour at most"), "cooldown_s": COOLDOWN_RANGE,
                "depot_charge": DEPOT_RANGE}

    def _params(self, s_initial, s_min, s_max, kp, ki_per_s, soc_target) -> EcmsParams:
        return EcmsParams(self.p_W, self.fuel_kgps, self.fan_W, self.bat, float(self.q_lhv_Jpkg), float(self.p_max_W),
                          float(self.start_cost_kg), float(self.min_on_s), float(self.cooldown_s), float(s_initial),
                          float(s_min), float(s_max), float(kp), float(ki_per_s), float(soc_target))


@dataclass(frozen=True)
class Ecms(_EcmsBase):
    """ECMS with a constant equivalence factor ``s`` (module docstring)."""
    s: float | None = None            # for_vehicle: the best point's price; for_duty: the duty's factor
    name: str = "ecms"
    search: object = field(default=None, repr=False, compare=False)   # the factor's search (for_duty), if any

    def parameters(self) -> EcmsParams:
        return self._params(self.s, self.s, self.s, 0.0, 0.0, self.bat.soc_initial)

    def report_keys(self) -> dict:
        """The factor for a run's row and ``--json``: ``equivalence_factor``; if it was searched for the duty,
        ``factor_soc_end`` (its run's end SOC), ``factor_converged`` and ``factor_runs``."""
        out = {"equivalence_factor": float(self.s)}
        if self.search is not None:
            out.update(factor_soc_end=self.search.soc_end, factor_converged=self.search.converged,
                       factor_runs=self.search.runs)
        return out

    @classmethod
    def for_vehicle(cls, vehicle, **options):
        """The controller with ``s`` given, or the best point's price (``best_point_factor``)."""
        plant = cls._plant(vehicle)
        if options.get("s") is None:
            options["s"] = best_point_factor(vehicle)
        return cls(**plant, **options)

    @classmethod
    def for_duty(cls, vehicle, duty, *, dt_s: float = 0.1, **options):
        """The controller for ``duty`` as planned: with ``s`` given, that one; otherwise the duty's
        charge-sustaining factor (``charge_sustaining_factor``, found with the other options)."""
        if options.get("s") is not None:
            return cls.for_vehicle(vehicle, **options)
        search = charge_sustaining_factor(vehicle, duty, dt_s=dt_s, **options)
        return cls.for_vehicle(vehicle, **{**options, "s": search.s}, search=search)

    @classmethod
    def option_ranges(cls, vehicle) -> dict:
        return {**super().option_ranges(vehicle), "s": FACTOR_RANGE}


@dataclass(frozen=True)
class AdaptiveEcms(_EcmsBase):
    """A-ECMS: the factor adapted online from the SOC (module docstring); defaults tuned on duties 1-4."""
    s_initial: float | None = None    # for_vehicle: the best point's price
    s_min: float = 1.5                # the clamp (module docstring)
    s_max: float = 4.0
    kp: float = 1.0                   # tuned on duties 1-4 (module docstring)
    ki_per_s: float = 0.001
    soc_target: float | None = None   # for_vehicle: the battery's start SOC
    name: str = "a-ecms"

    def parameters(self) -> EcmsParams:
        return self._params(self.s_initial, self.s_min, self.s_max, self.kp, self.ki_per_s, self.soc_target)

    @classmethod
    def tuning_grid(cls, vehicle) -> list[dict]:
        """Candidates for ``ems compare --tune-on`` (``ems.studies.tuning``): the gains around the defaults
        (kp 0.3-3, ki_per_s 0-2e-3) and the target SOC 5 points below the start's."""
        target = float(vehicle.battery.soc_initial)
        return [{"kp": kp, "ki_per_s": ki, "soc_target": t} for kp in (0.3, 1.0, 3.0) for ki in (0.0, 1e-3, 2e-3)
                for t in (target, target - 0.05)]

    @classmethod
    def for_vehicle(cls, vehicle, **options):
        plant = cls._plant(vehicle)
        if options.get("s_initial") is None:
            options["s_initial"] = best_point_factor(vehicle)
        if options.get("soc_target") is None:
            options["soc_target"] = float(vehicle.battery.soc_initial)
        out = cls(**plant, **options)
        problem = cls.option_problem({f: getattr(out, f) for f in ("s_initial", "s_min", "s_max")})
        if problem:
            raise ValueError(f"strategy {cls.name!r}: {problem}")
        return out

    @classmethod
    def option_ranges(cls, vehicle) -> dict:
        bat = vehicle.battery
        return {**super().option_ranges(vehicle), "s_initial": FACTOR_RANGE, "s_min": FACTOR_RANGE,
                "s_max": FACTOR_RANGE,
                "kp": (0.0, 1000.0, "", "factor per unit of SOC error: 0 (no proportional part) to 1000"),
                "ki_per_s": (0.0, 10.0, "1/s", "factor per unit of SOC error and second: 0 (no integral) to 10"),
                "soc_target": (bat.soc_min, bat.soc_max, "", "the battery's SOC window")}

    @classmethod
    def option_problem(cls, options: dict) -> str | None:
        """Why the clamp is empty or leaves out the initial factor, or None."""
        lo, hi = options.get("s_min", cls.s_min), options.get("s_max", cls.s_max)
        if not lo < hi:
            return f"s_min ({lo:g}) must be below s_max ({hi:g})"
        s0 = options.get("s_initial")
        if s0 is not None and not lo <= s0 <= hi:
            return f"s_initial ({s0:g}) must lie within [s_min, s_max] = [{lo:g}, {hi:g}]"
        return None


# ---- the duty's factor --------------------------------------------------------------------------
@dataclass(frozen=True)
class FactorSearch:
    s: float                 # the factor chosen
    soc_end: float           # its run's end SOC
    soc_start: float
    runs: int                # simulator runs the search took
    converged: bool          # |soc_end - soc_start| <= tol
    tried: tuple             # (s, soc_end) of every run, in order


def charge_sustaining_factor(vehicle, duty, *, dt_s: float = 0.1, tol: float = SOC_TOL, lo: float = 1.0,
                             hi: float = 6.0, max_runs: int = 40, **options) -> FactorSearch:
    """The equivalence factor whose ECMS run of ``duty`` ends at its start SOC within ``tol``, by bisection
    on ``s`` in ``[lo, hi]`` (widened while the end SOC does not change sign across it): the end SOC rises
    with ``s`` (a dearer stored joule charges more and spends less).

    The end SOC can jump across the start SOC: with a constant factor the cost of charging at a standstill
    hardly depends on the SOC, so above a threshold factor the engine charges every standstill to the
    charge derating and below it none. Where the bracket has closed to ``BRACKET`` around such a jump, both
    of its ends are the factor to that precision, and the search returns the one whose run burns less at
    the start SOC (``ems.optimal.recharge``; ``converged`` False). Other ``options`` are the controller's."""
    from ems.optimal.recharge import after_run
    from sim.simulator import simulate
    from sim.state import FINISHED, S_DUTY_DONE, S_FUEL_KG, S_SOC, S_STATUS
    options = {k: v for k, v in options.items() if k != "s"}
    plant = Ecms._plant(vehicle)
    soc0 = float(vehicle.battery.soc_initial)
    runs = {}

    def end_soc(s):
        r = simulate(vehicle, duty, Ecms(**plant, **options, s=s), dt_s=dt_s, log_every=1 << 30)
        # finished with the duty done; not ``completed``, which judges a trace's following on the log, not kept here
        if int(r.state[S_STATUS]) != FINISHED or r.state[S_DUTY_DONE] == 0.0:
            raise ValueError(f"ECMS with s = {s:g} did not complete {duty.name}: {r.summary()['status']}")
        runs[s] = r
        return float(r.state[S_SOC]) - soc0

    f_lo, f_hi = end_soc(lo), end_soc(hi)
    while f_lo > 0.0 and lo > FACTOR_RANGE[0] and len(runs) < max_runs:
        lo = max(lo / 1.5, FACTOR_RANGE[0])
        f_lo = end_soc(lo)
    while f_hi < 0.0 and hi < FACTOR_RANGE[1] and len(runs) < max_runs:
        hi = min(hi * 1.5, FACTOR_RANGE[1])
        f_hi = end_soc(hi)
    while f_lo <= 0.0 <= f_hi and len(runs) < max_runs and hi - lo > BRACKET and min(-f_lo, f_hi) > tol:
        mid = 0.5 * (lo + hi)
        f = end_soc(mid)
        if f < 0.0:
            lo, f_lo = mid, f
        else:
            hi, f_hi = mid, f

    def soc_end(s):
        return float(runs[s].state[S_SOC])
    s = min(runs, key=lambda s: abs(soc_end(s) - soc0))
    converged = abs(soc_end(s) - soc0) <= tol
    if not converged and hi - lo <= BRACKET:
        s = min((lo, hi), key=lambda s: after_run(runs[s]).keys(float(runs[s].state[S_FUEL_KG]))["fuel_soc_corrected_kg"])
    tried = tuple((x, soc_end(x)) for x in runs)
    return FactorSearch(s, soc_end(s), soc0, len(runs), converged, tried)

