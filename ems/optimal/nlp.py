"""Fuel-optimal engine/battery split over a known duty: an NLP in CasADi, solved by IPOPT (MUMPS).

Problem
-------
The train's trajectory is given (``ems.optimal.demand``: the train control's run of the duty, interval by
interval, default 1 s). Per interval ``k`` the decisions are the generator set's DC power ``P_k`` and the
power ``r_k >= 0`` dissipated in the braking resistor (or left to the mechanical brakes); the engine state
``u_k`` is 1 (on) or 0 (off). The battery takes the rest of the DC-bus balance

    P_batt,k = P_trac,k + P_aux,k(u_k, P_k) + r_k - P_k .

The equations are the simulator's, through the CasADi backend (``ems.optimal.casadi_plant``):

* SOC ``soc_{k+1} = soc_after(soc_k, current_A(P_batt,k, soc_k), dt)`` (eqs. 11-12), the SOC window and
  ``-P_ch,max(soc_k) <= P_batt,k <= P_dis,max(soc_k)`` (``power_limits_W``: C-rate, cell voltage window,
  derating near the window's ends);
* the engine controller's power ramp ``-down dt <= P_k - P_{k-1} <= up dt`` from zero at the first
  interval and at every start (how the simulator's engine meets its inertia, eqs. 1-10); ``P_k`` up to
  the top of the operating line, on which the engine is within its maximum torque (eq. 2) and speed range;
* no recuperation below 10 km/h: the demand offers no electric braking there;
* terminal SOC equal to the start unless another is asked for;
* fuel: the generator set's steady fuel rate at ``P_k`` (engine map with its Willans no-load line, generator
  and rectifier losses), through its convex envelope ``fuel_convex`` (see ``ems.optimal.casadi_plant`` for why);
  the engine-cooling aux through a straight line of mechanical against DC power. Idling (on, ``P_k = 0``)
  burns the no-load fuel; the optimiser may choose it wherever the engine is on.

Engine on/off (discrete), in three honest steps
-----------------------------------------------
1. **Relaxation.** The engine may run a fraction of an interval (time sharing): fuel
   ``(P_k / P_max) f(0) + (fuel_convex(P_k) - f(0))``, i.e. on for ``P_k / P_max`` of the interval at full
   power, plus the envelope's load part. For every on/off sequence and powers the true fuel is at least
   this, so its optimum ``fuel_relaxed_kg`` is the fuel to beat (a local IPOPT optimum of a problem that is
   convex but for the battery's mild nonlinearity; ``ems.optimal.bound`` gives a certified bound). A tie-breaking
   term ``REG sum(P_k^2)`` (100 kW units) selects among the many placements of the engine's energy that
   cost the same to within the battery's small losses; it moves the relaxed fuel by about 0.01 % and
   cuts IPOPT's iterations several-fold.
2. **Rounding** (``ems.optimal.rounding``). The relaxed engine energy is turned into on-intervals at the best
   point (least fuel per DC kWh, ``sim.components.genset``): sum-up rounding (Sager, Bock, Diehl, Math.
   Program. 133 (2012) 1-23) of ``min(P_k / P_best, 1)`` in blocks of ``round_min_on_s`` (default 30 s; the
   user's ``min_on_s`` if longer), which keeps the running integrals of relaxed and rounded energy within half
   a block of each other. Blocks rather than single intervals, because every start costs the engine's ramp and
   speed-up, which the interval model does not see (the replay does: about 7 g per start for the C15). A
   minimum off-time delays the next block; off-gaps whose idling would cost less than the optional start cost
   are bridged; intervals the battery alone cannot serve are forced on.
3. **Re-solve** with that sequence fixed. While on, the power stays where the envelope is the fuel curve
   (``P_k >= p_convex_W``) except in the ramp after a start, and below ``p_max_share`` (97 %) of the
   maximum, whose last few kW cost a quarter more fuel per kWh. If that cannot meet the duty, or needs a
   mean power well above the best point, the relaxed energy was short of what the integer plan needs (its
   ramps, its full no-load fuel and aux): the rounding is repeated with more blocks (up to four tries,
   the best plan kept). ``fuel_kg`` is the plan's fuel from the generator set's own equations
   (``genset``) plus, per start, the fuel of the rotor's spin-up (``start_fuel_kg``, the one transient the
   interval model does not carry): the number the simulator's replay is checked against.

Demand the sources cannot serve
-------------------------------
A slack ``e_k >= 0`` of traction power left unserved, priced at 10 kg of fuel per kWh (50 times its
cost), keeps IPOPT's problem feasible where engine and battery together fall short (a low SOC before a
heavy acceleration); a plan that still leaves more than 0.1 kWh unserved cannot drive the duty and is
refused. Before any solve, a demand above the engine plus the battery's largest discharge at any SOC is
refused at once, with the time it happens.

IPOPT's status is checked at every solve; an infeasible problem (a terminal SOC no plan can reach, a
demand above both sources) or a failure raises ``NlpError`` with the status.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ems.optimal.casadi_plant import plant_functions
from ems.optimal.demand import Demand
from ems.optimal.jit import compiled_functions, compiler_available
from ems.optimal.rounding import bridge_short_gaps, sum_up_rounding
from sim.components.genset import best_charging_power_W
from sim.units import J_PER_KWH

P_SCALE_W = 1e5   # powers in units of 100 kW,
E_SCALE_J = 1e6   # stored energy in MJ relative to the start (a 100 kW interval of 1 s moves it by 0.1),
F_SCALE = 100.0   # fuel in units of 10 g: gradients and multipliers of order one for IPOPT
REG = 1e-3        # tie-breaking regularisation REG * sum(q^2), see the module docstring
UNSERVED_KG_PER_J = 10.0 / J_PER_KWH  # penalty on traction demand not served: 10 kg of fuel per kWh, 50x its cost
UNSERVED_TOL_J = 3.6e5           # more unserved than 0.1 kWh: the plan cannot drive the duty
GOOD = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


class NlpError(RuntimeError):
    """IPOPT did not deliver a usable solution; ``status`` is its return status."""

    def __init__(self, stage, status, message):
        self.stage, self.status = stage, status
        super().__init__(f"NLP {stage}: IPOPT {status}: {message}")


@dataclass(frozen=True)
class NlpOptions:
    soc_end: float | None = None     # terminal SOC; None: equal to the start
    start_cost_kg: float | None = None  # fuel per engine start (None: the rotor's spin-up, ``start_fuel_kg``)
    min_on_s: float = 0.0
    min_off_s: float = 0.0
    round_min_on_s: float = 30.0     # shortest block of the rounding, see the module docstring
    p_max_share: float = 0.97        # plans stay below this share of the generator set's maximum power
    max_iter: int = 1000
    tol: float = 1e-6
    jit: bool | None = None          # compile the NLP's functions (``ems.optimal.jit``; None: if a C compiler is found)


@dataclass
class Plan:
    """A fuel-optimal split, interval by interval (arrays of length N; ``soc`` has N + 1 points)."""
    dt_s: float
    t_s: np.ndarray
    on: np.ndarray
    p_gen_W: np.ndarray
    p_batt_W: np.ndarray
    p_res_W: np.ndarray
    p_aux_W: np.ndarray
    soc: np.ndarray
    fuel_kgps: np.ndarray            # the generator set's own fuel rate at the plan's power
    fuel_kg: float
    fuel_relaxed_kg: float
    status: str
    iterations: int
    solve_s: float
    build_s: float
    p_max_W: float                   # the plan's ceiling on the generator set's power
    stages: dict = field(default_factory=dict)   # per stage: status, iterations, solve_s, fuel_kg
    demand: Demand | None = None

    @property
    def steps(self) -> int:
        return len(self.t_s)

    @property
    def starts(self) -> int:
        return int(np.sum(np.diff(np.concatenate([[0.0], self.on])) > 0.5))


def _explain(status):
    return {
        "Infeasible_Problem_Detected": "no split meets the constraints (terminal SOC, power limits): the duty "
                                       "cannot be met with this battery and engine",
        "Maximum_Iterations_Exceeded": "not converged within the iteration limit",
        "Restoration_Failed": "could not find a feasible point (likely an infeasible duty or terminal SOC)",
    }.get(status, "no usable solution")


class SplitProblem:
    """The NLP of one duty, built once; solved relaxed (``theta = 1``) or with a fixed on/off sequence
    ``u`` (``theta = 0``), both as parameters of the same CasADi problem."""

    def __init__(self, vehicle, demand: Demand, opts: NlpOptions, functions=None):
        """``functions``: the plant's CasADi functions (default ``plant_functions(vehicle, dt)``; a test may
        pass others, e.g. an analytic fuel curve)."""
        bat = vehicle.battery
        if not bat.present:
            raise ValueError(f"vehicle {vehicle.name!r} has no battery: there is no split to optimise")
        self.vehicle, self.demand, self.opts = vehicle, demand, opts
        t0 = time.perf_counter()
        self.f = functions if functions is not None else plant_functions(vehicle, demand.dt_s)
        self.n = demand.n
        self.soc0 = bat.soc_initial
        self.soc_end = bat.soc_initial if opts.soc_end is None else opts.soc_end
        if not bat.soc_min <= self.soc_end <= bat.soc_max:
            raise ValueError(f"terminal SOC {self.soc_end:g} outside the battery's window "
                             f"[{bat.soc_min:g}, {bat.soc_max:g}]")
        self.c_j = bat.capacity_J
        self.solver = self._make_solver(self._formulate())
        self._set_bounds()
        self.build_s = time.perf_counter() - t0

    def _formulate(self):
        """The NLP's expressions (module docstring): returns {x, p, f, g} and sets ``outputs``, the function
        of the solution that ``unpack`` reads."""
        f, n, dt, demand = self.f, self.n, self.demand.dt_s, self.demand
        q = ca.MX.sym("q", n)          # generator set's DC power / P_SCALE
        r = ca.MX.sym("r", n)          # resistor / P_SCALE
        e = ca.MX.sym("e", n)          # traction demand the sources cannot serve / P_SCALE (penalised)
        z = ca.MX.sym("z", n + 1)      # stored energy relative to the start [MJ]
        u_par = ca.MX.sym("u", n)      # fixed on/off sequence
        theta = ca.MX.sym("theta")     # 1: relaxed, 0: fixed sequence
        p = q * P_SCALE_W
        self.p_max = self.opts.p_max_share * f.p_max_W
        u = theta * p / self.p_max + (1.0 - theta) * u_par
        f0 = float(f.fuel_convex(0.0))
        fuel = u * f0 + (f.fuel_convex.map(n)(p.T).T - f0)
        a, b = f.p_mech_line
        fan0 = float(f.engine_aux(1.0, a))
        fan = u * fan0 + (f.engine_aux.map(n)(np.ones((1, n)), (a + b * p).T).T - fan0)
        p_aux = ca.DM(demand.p_aux_base_W) + fan
        p_batt = ca.DM(demand.p_trac_W) + p_aux + r * P_SCALE_W - p - e * P_SCALE_W
        soc = self.soc0 + z * (E_SCALE_J / self.c_j)
        soc_next, _, _, p_dis, p_ch = f.battery.map(n)(soc[:n].T, p_batt.T)
        p_prev = ca.vertcat(0.0, p[:n - 1])
        g = ca.vertcat((soc_next.T - soc[1:]) * (self.c_j / E_SCALE_J),
                       (p_batt - p_dis.T) / P_SCALE_W,
                       (-p_batt - p_ch.T) / P_SCALE_W,
                       (p - p_prev) / P_SCALE_W)
        x = ca.vertcat(q, r, z, e)
        par = ca.vertcat(u_par, theta)
        obj = F_SCALE * (ca.sum1(fuel) + UNSERVED_KG_PER_J * P_SCALE_W * ca.sum1(e)) * dt + REG * ca.sumsqr(q)
        self.outputs = ca.Function("outputs", [x, par], [p, p_batt, r * P_SCALE_W, p_aux, soc, ca.sum1(fuel) * dt,
                                                         e * P_SCALE_W])
        return {"x": x, "p": par, "f": obj, "g": g}

    def _make_solver(self, nlp):
        """IPOPT (MUMPS) on the problem ``nlp``, its functions compiled if ``opts.jit`` (None: if a C compiler
        is found)."""
        opts = self.opts
        jit = compiler_available() if opts.jit is None else opts.jit
        ipopt = {"linear_solver": "mumps", "tol": opts.tol, "acceptable_tol": 1e-4, "max_iter": opts.max_iter,
                 "print_level": 0, "sb": "yes"}
        solver_opts = {"ipopt": ipopt, "print_time": False, "error_on_fail": False}
        self._jit_dir = None   # the compiled libraries' folder: goes with ``release`` or with this object
        if jit:
            solver_opts["specific_options"], self._jit_dir = compiled_functions("ems_nlp_split")
        return ca.nlpsol("split", "ipopt", nlp, solver_opts)

    def _set_bounds(self):
        """The constraints' bounds (SOC dynamics, battery limits, ramps) and the variables' (resistor, unserved
        demand, stored energy with its start and end fixed, the engine's power)."""
        bat, eng, demand, f, n = self.vehicle.battery, self.vehicle.engine, self.demand, self.f, self.n
        dt = demand.dt_s
        inf, one, zero = np.inf, np.ones(n), np.zeros(n)
        up, down = eng.ramp_up_Wps * dt / P_SCALE_W, eng.ramp_down_Wps * dt / P_SCALE_W
        self.up_W = eng.ramp_up_Wps * dt
        self.lbg = np.concatenate([zero, -inf * one, -inf * one, -down * one])
        self.ubg = np.concatenate([zero, zero, zero, up * one])
        self.r_max = (self.vehicle.brakes.resistor_max_W + np.maximum(-demand.p_trac_W, 0.0)) / P_SCALE_W
        self.e_max = np.maximum(demand.p_trac_W, 0.0) / P_SCALE_W
        z_lb = np.full(n + 1, (bat.soc_min - self.soc0) * self.c_j / E_SCALE_J)
        z_ub = np.full(n + 1, (bat.soc_max - self.soc0) * self.c_j / E_SCALE_J)
        z_lb[0] = z_ub[0] = 0.0
        z_lb[-1] = z_ub[-1] = (self.soc_end - self.soc0) * self.c_j / E_SCALE_J
        self.z_bounds = (z_lb, z_ub)
        # below p_max_share of the maximum, except where the demand is beyond what the battery gives at full charge
        p_dis_full = float(f.battery(bat.soc_max - 0.05, 0.0)[3])
        peak = demand.p_trac_W + demand.p_aux_base_W > p_dis_full + self.p_max
        self.q_max = np.where(peak, f.p_max_W, self.p_max) / P_SCALE_W

    def release(self):
        """Free the solver and remove its compiled libraries and their generated sources."""
        self.solver = None
        if self._jit_dir is not None:
            self._jit_dir.cleanup()
            self._jit_dir = None

    def must_on(self, soc):
        """Intervals the battery alone cannot serve at the SOC ``soc`` (N + 1 points), and the ramp before
        each of them, so that the engine is running early enough to reach what they need."""
        p_dis = np.asarray(self.f.battery.map(self.n)(soc[:-1], np.zeros(self.n))[3]).ravel()
        need = self.demand.p_trac_W + self.demand.p_aux_base_W > 0.98 * p_dis
        k_ramp = int(np.ceil(self.f.p_max_W / self.up_W))
        out = need.copy()
        for k in np.flatnonzero(need):
            out[max(k - k_ramp, 0):k] = True
        return out

    def check_sources_suffice(self):
        """Fail fast, before IPOPT, where the demand is beyond engine and battery together at any SOC."""
        soc = np.linspace(self.vehicle.battery.soc_min, self.vehicle.battery.soc_max, 91)
        p_dis = float(np.max(np.asarray(self.f.battery.map(len(soc))(soc, np.zeros(len(soc)))[3])))
        need = self.demand.p_trac_W + self.demand.p_aux_base_W - (p_dis + self.f.p_max_W)
        k = int(np.argmax(need))
        if need[k] > 1e3:
            raise NlpError("check", "Infeasible_Problem_Detected",
                           f"at t = {self.demand.t_s[k]:.0f} s the duty needs {need[k] / 1e3:.0f} kW more than the "
                           f"engine ({self.f.p_max_W / 1e3:.0f} kW) and the battery (at most {p_dis / 1e3:.0f} kW) "
                           f"give together")

    def _bounds(self, q_lb, q_ub):
        z_lb, z_ub = self.z_bounds
        return (np.concatenate([q_lb, np.zeros(self.n), z_lb, np.zeros(self.n)]),
                np.concatenate([q_ub, self.r_max, z_ub, self.e_max]))

    def solve(self, stage, x0, on=None, q_lb=None):
        """Solve relaxed (``on`` None) or for the fixed sequence ``on``; returns (x, stats)."""
        n = self.n
        q_max = self.q_max
        if on is None:
            par = np.concatenate([np.zeros(n), [1.0]])
            lbx, ubx = self._bounds(np.zeros(n), q_max)
        else:
            par = np.concatenate([on, [0.0]])
            lbx, ubx = self._bounds(np.where(on > 0.5, q_lb if q_lb is not None else 0.0, 0.0),
                                    np.where(on > 0.5, q_max, 0.0))
        t0 = time.perf_counter()
        sol = self.solver(x0=np.clip(x0, lbx, ubx), p=par, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg)
        stats = self.solver.stats()
        status = stats.get("return_status", "unknown")
        info = {"status": status, "iterations": int(stats.get("iter_count", -1)), "solve_s": time.perf_counter() - t0}
        if status not in GOOD:
            raise NlpError(stage, status, _explain(status))
        x = np.asarray(sol["x"]).ravel()
        info["model_fuel_kg"] = float(self.outputs(x, par)[5])
        return x, info

    def initial_guess(self):
        n, d = self.n, self.demand
        q0 = np.clip(d.p_trac_W + d.p_aux_base_W, 0.0, self.p_max) / P_SCALE_W
        return np.concatenate([q0, np.zeros(n), np.zeros(n + 1), np.zeros(n)])

    def unpack(self, x, on=None):
        par = np.concatenate([np.zeros(self.n), [1.0]]) if on is None else np.concatenate([on, [0.0]])
        return [np.asarray(v).ravel() for v in self.outputs(x, par)]

    def ramp_lower_bounds(self, on):
        """Least power of each on-interval: ``p_convex_W`` except while the ramp from a start cannot reach it."""
        lb = np.zeros(self.n)
        run = 0
        for k in range(self.n):
            run = run + 1 if on[k] > 0.5 else 0
            if run and run * self.up_W >= self.f.p_convex_W + self.up_W:
                lb[k] = self.f.p_convex_W / P_SCALE_W
        return lb


def start_fuel_kg(vehicle) -> float:
    """Fuel of one start's transient, which the interval model does not carry: the engine and generator
    rotor's kinetic energy from idle to the best point's speed (eq. 1 integrated), supplied at the
    engine's efficiency at that point. About 4 g for the C15."""
    from sim.components.genset import steady_points
    eng, gen = vehicle.engine, vehicle.generator
    pt = steady_points(eng, gen, [best_charging_power_W(eng, gen)])
    w, mdot = pt.speed_radps[0], pt.fuel_kgps[0]
    efficiency = pt.p_mech_W[0] / (mdot * eng.fuel_lhv_Jpkg)
    return 0.5 * eng.inertia_kgm2 * (w * w - eng.idle_speed_radps ** 2) / (efficiency * eng.fuel_lhv_Jpkg)


def optimize(vehicle, demand: Demand, opts: NlpOptions | None = None) -> Plan:
    """Relax, round, re-solve; see the module docstring."""
    opts = opts or NlpOptions()
    prob = SplitProblem(vehicle, demand, opts)
    try:
        return _optimize(prob, vehicle, demand, opts)
    finally:
        prob.release()


def _optimize(prob, vehicle, demand, opts):
    prob.check_sources_suffice()
    per_start = start_fuel_kg(vehicle) if opts.start_cost_kg is None else opts.start_cost_kg
    dt = demand.dt_s
    x_rel, st_rel = prob.solve("relaxed", prob.initial_guess())
    p_rel, _, _, _, soc_rel, fuel_rel, _ = prob.unpack(x_rel)
    p_best = best_charging_power_W(vehicle.engine, vehicle.generator)
    must_on = prob.must_on(soc_rel)
    stages = {"relaxed": st_rel}
    best = None
    scale = 1.0
    failure = None
    for attempt in range(4):
        # blocks at the best point; if the re-solve cannot meet the duty or needs a mean power well above the
        # best point, the relaxed energy was short of what the integer plan needs (its ramps, its full
        # no-load fuel and aux): add blocks in proportion and solve again
        on = sum_up_rounding(np.minimum(scale * p_rel / p_best, 1.0), dt,
                             block_s=max(opts.min_on_s, opts.round_min_on_s), min_off_s=opts.min_off_s, must_on=must_on)
        on = bridge_short_gaps(on, dt, per_start, float(prob.f.fuel_convex(0.0)))
        try:
            x_int, st_int = prob.solve("fixed on/off", x_rel, on=on, q_lb=prob.ramp_lower_bounds(on))
        except NlpError as exc:
            stages[f"fixed_{attempt}"] = {"status": exc.status, "iterations": 0, "solve_s": 0.0}
            failure = exc
            scale *= 1.2
            continue
        p_gen, p_batt, p_res, p_aux, soc, _, unserved = prob.unpack(x_int, on)
        if float(np.sum(unserved)) * dt > UNSERVED_TOL_J:
            stages[f"fixed_{attempt}"] = dict(st_int, unserved_kWh=float(np.sum(unserved)) * dt / J_PER_KWH)
            failure = NlpError("fixed on/off", "demand_not_served",
                               f"{float(np.sum(unserved)) * dt / J_PER_KWH:.2f} kWh of the traction demand cannot be "
                               f"served by engine and battery together (battery too small or terminal SOC too high)")
            scale *= 1.2
            continue
        true_rate = np.asarray(prob.f.genset.map(prob.n)(p_gen)[0]).ravel() * on
        starts = int(np.sum(np.diff(np.r_[0.0, on]) > 0.5))
        fuel = float(np.sum(true_rate) * dt) + starts * per_start
        stages[f"fixed_{attempt}"] = dict(st_int, fuel_kg=fuel, starts=starts)
        if best is None or fuel < best[0]:
            best = (fuel, on, p_gen, p_batt, p_res, p_aux, soc, true_rate, st_int)
        mean_on = float(np.mean(p_gen[on > 0.5])) if np.any(on > 0.5) else 0.0
        if mean_on <= 1.05 * p_best:
            break
        scale *= mean_on / p_best
    if best is None:
        raise failure
    fuel, on, p_gen, p_batt, p_res, p_aux, soc, true_rate, st_int = best
    fixed = [v for k, v in stages.items() if k.startswith("fixed")]
    return Plan(dt_s=dt, t_s=demand.t_s, on=on, p_gen_W=p_gen * on, p_batt_W=p_batt, p_res_W=p_res, p_aux_W=p_aux,
                soc=soc, fuel_kgps=true_rate, fuel_kg=fuel, fuel_relaxed_kg=float(fuel_rel[0]),
                status=st_int["status"], iterations=st_rel["iterations"] + sum(v["iterations"] for v in fixed),
                solve_s=st_rel["solve_s"] + sum(v["solve_s"] for v in fixed), build_s=prob.build_s,
                p_max_W=prob.p_max, stages=stages, demand=demand)
