"""The NLP of ``ems.optimal.nlp`` for a fixed engine on/off sequence, in CasADi, solved by IPOPT (MUMPS).

The train's trajectory is given (``ems.optimal.demand``: the train control's run of the duty, interval by
interval, default 1 s). Per interval ``k`` the decisions are the generator set's DC power ``P_k``, the power
``r_k >= 0`` dissipated in the braking resistor (or left to the mechanical brakes) and a slack ``e_k >= 0``
of traction demand left unserved; the engine state ``u_k`` (1 on, 0 off) is a parameter. The battery
takes the rest of the DC-bus balance

    P_batt,k = P_trac,k + P_aux,k(u_k, P_k) + r_k - P_k - e_k .

The equations are the simulator's, through the CasADi backend (``ems.optimal.casadi_plant``):

* SOC ``soc_{k+1} = soc_after(soc_k, current_A(P_batt,k, soc_k), dt)`` (eqs. 11-12), the SOC window and
  ``-P_ch,max(soc_k) <= P_batt,k <= P_dis,max(soc_k)`` (``power_limits_W``: C-rate, cell voltage window,
  derating near the window's ends); the stored energy is the variable, in MJ from the start;
* the engine controller's power ramp (eqs. 1-10 meet the engine's inertia through it):
  ``-down dt <= P_k - P_{k-1} <= up dt`` between intervals of a run (the means of a linear ramp differ by
  ``up dt``); after a start the first interval's mean at most the simulator's ramp mean over it
  (``ems.optimal.start_cost.first_interval_cap_W``), and no ramp down into a stop (the simulator's engine
  controller drops the request at once); ``P_k`` up to the top of the operating line, on which the
  engine is within its maximum torque (eq. 2) and speed range, and below ``p_max_share`` of it except where
  the demand is beyond what the battery gives at full charge (the last few kW cost a quarter more fuel
  per kWh);
* no recuperation below 10 km/h: the demand offers no electric braking there;
* terminal SOC equal to the start unless another is asked for; with a depot charge (``opts.depot``) any end
  SOC from the window's bottom up to the start, the depot's grid energy priced as the terminal cost;
* fuel: the generator set's steady fuel rate at ``P_k`` (engine map with its Willans no-load line, generator
  and rectifier losses), through its convex envelope ``fuel_convex`` (``ems.optimal.casadi_plant`` says why):
  ``u_k f(0) + (fuel_convex(P_k) - f(0))``, the idle fuel wherever the engine is on; the engine-cooling
  aux through a straight line of mechanical against DC power; the unserved demand priced at 10 kg of fuel
  per kWh (50 times its cost), so that IPOPT's problem stays feasible where engine and battery fall short
  and the shortfall shows;
* with the cost objective (``opts.objective``, ``ems.optimal.objective``) the battery's weighted cycle wear
  through its convex, smooth proxy at each interval's SOC rate, in kilograms of fuel (the engine's
  maintenance is fixed with the sequence, so it is not a decision here);
* a tie-breaking term ``REG sum(P_k^2)`` (100 kW units) selects among the placements of the engine's energy
  that cost the same to within the battery's small losses; it moves the fuel by about 0.01 % and cuts
  IPOPT's iterations several-fold.

Variables and constraints are scaled to order one (powers in 100 kW, energy in MJ, fuel in 10 g). The
problem is built once per duty (the sequence is a parameter) and its functions are compiled to C when a
compiler is found (``ems.optimal.jit``). IPOPT's status is checked at every solve; a failure raises
``NlpError`` with it.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from ems.optimal.casadi_plant import plant_functions
from ems.optimal.demand import Demand
from ems.optimal.jit import CompiledNlp, compiler_available
from ems.optimal.objective import FUEL, NLP_SMOOTH_PER_H
from ems.optimal.start_cost import first_interval_cap_W
from sim import xp_casadi
from sim.backend import on
from sim.components import bus as bus_eq
from sim.units import J_PER_KWH

battery_power_W = on(bus_eq.battery_power_W, xp_casadi)   # the bus, ``sim.components.bus``

P_SCALE_W = 1e5   # powers in units of 100 kW,
E_SCALE_J = 1e6   # stored energy in MJ relative to the start (a 100 kW interval of 1 s moves it by 0.1),
F_SCALE = 100.0   # fuel in units of 10 g: gradients and multipliers of order one for IPOPT
REG = 1e-3        # tie-breaking regularisation REG * sum(q^2), see the module docstring
UNSERVED_KG_PER_J = 10.0 / J_PER_KWH  # penalty on traction demand not served: 10 kg of fuel per kWh, 50x its cost
UNSERVED_TOL_J = 3.6e5           # more unserved than 0.1 kWh: the plan cannot drive the duty
GOOD = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
# IPOPT from a warm start close to the optimum (the DP's plan): the barrier starts small and the start is not
# pushed off its active bounds, so that the solve does not first walk away from the point it was given
WARM_START = {"mu_init": 1e-4, "bound_push": 1e-8, "bound_frac": 1e-8, "barrier_tol_factor": 100.0}


class NlpError(RuntimeError):
    """No plan: ``solver`` (IPOPT, the DP or the input check) says ``status``; ``info``: the solve's figures."""

    def __init__(self, stage, status, message, solver="IPOPT", info=None):
        self.stage, self.status, self.solver = stage, status, solver
        self.info = info or {"status": status, "iterations": 0, "solve_s": 0.0}
        super().__init__(f"NLP {stage}: {solver} {status}: {message}")


def _explain(status):
    return {
        "Infeasible_Problem_Detected": "no split meets the constraints (terminal SOC, power limits, ramp) with "
                                       "this engine sequence",
        "Maximum_Iterations_Exceeded": "not converged within the iteration limit",
        "Restoration_Failed": "could not find a feasible point (likely an infeasible duty or terminal SOC)",
    }.get(status, "no usable solution")


class SplitProblem:
    """The NLP of one duty for a fixed on/off sequence ``u`` (a parameter: built once, solved for any)."""

    def __init__(self, vehicle, demand: Demand, opts, functions=None):
        """``opts``: ``ems.optimal.nlp.NlpOptions``; ``functions``: the plant's CasADi functions (default
        ``plant_functions(vehicle, dt)``; a test may pass others, e.g. an analytic fuel curve)."""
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
        self._make_solver(self._formulate())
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
        u = ca.MX.sym("u", n)          # the fixed on/off sequence
        p = q * P_SCALE_W
        self.p_max = self.opts.p_max_share * f.p_max_W
        f0 = float(f.fuel_convex(0.0))
        fuel = u * f0 + (f.fuel_convex.map(n)(p.T).T - f0)
        a, b = f.p_mech_line
        fan0 = float(f.engine_aux(1.0, a))
        fan = u * fan0 + (f.engine_aux.map(n)(np.ones((1, n)), (a + b * p).T).T - fan0)
        p_aux = ca.DM(demand.p_aux_base_W) + fan + u * ca.DM(demand.standby_W)   # ``demand.aux_on_W``
        # the bus (``sim.components.bus``) with the unserved traction demand ``e`` taken off
        p_batt = battery_power_W(ca.DM(demand.p_trac_W) - e * P_SCALE_W, p_aux, p, r * P_SCALE_W)
        soc = self.soc0 + z * (E_SCALE_J / self.c_j)
        soc_next, _, _, p_dis, p_ch = f.battery.map(n)(soc[:n].T, p_batt.T)
        p_prev = ca.vertcat(0.0, p[:n - 1])
        g = ca.vertcat((soc_next.T - soc[1:]) * (self.c_j / E_SCALE_J),
                       (p_batt - p_dis.T) / P_SCALE_W,
                       (-p_batt - p_ch.T) / P_SCALE_W,
                       (p - p_prev) / P_SCALE_W)
        x = ca.vertcat(q, r, z, e)
        obj = F_SCALE * (ca.sum1(fuel) + UNSERVED_KG_PER_J * P_SCALE_W * ca.sum1(e)) * dt + REG * ca.sumsqr(q)
        priced = getattr(self.opts, "objective", FUEL)
        if priced.wear_kg_per_share > 0.0:
            obj += F_SCALE * ca.sum1(priced.wear_kg(soc[:n], soc[1:], dt, xp_casadi, NLP_SMOOTH_PER_H))
        depot = getattr(self.opts, "depot", None)
        if depot is not None and depot.kg_per_J > 0.0:
            # the depot's grid energy, linear in the end SOC between the window's bottom and the start (its
            # charge losses make it slightly convex: the plan's own figure takes the exact curve)
            bottom = self.vehicle.battery.soc_min
            per_soc_kg = depot.kg(np.array([bottom]))[0] / (self.soc0 - bottom)
            obj += F_SCALE * per_soc_kg * (self.soc0 - soc[n])
        self.outputs = ca.Function("outputs", [x, u], [p, p_batt, r * P_SCALE_W, p_aux, soc, ca.sum1(fuel) * dt,
                                                       e * P_SCALE_W])
        return {"x": x, "p": u, "f": obj, "g": g}

    def _make_solver(self, nlp):
        """IPOPT (MUMPS) on the problem ``nlp``; if ``opts.jit`` (None: if a C compiler is found) its functions
        are compiled in the background (``ems.optimal.jit``) and the solver is the compiled one from the first
        solve on."""
        opts = self.opts
        jit = compiler_available() if opts.jit is None else opts.jit
        ipopt = {"linear_solver": "mumps", "tol": opts.tol, "acceptable_tol": 1e-4, "max_iter": opts.max_iter,
                 "print_level": 0, "sb": "yes", **WARM_START, **dict(opts.ipopt)}
        self._solver_opts = {"ipopt": ipopt, "print_time": False, "error_on_fail": False}
        self.solver = ca.nlpsol("split", "ipopt", nlp, self._solver_opts)
        self.compiled = CompiledNlp(self.solver, "ems_nlp_split") if jit else None
        self._compiled_loaded = False
        self.compile_wait_s = 0.0   # how long the first solve waited for the compiler
        self.compile_error = None   # the compiler's message if it failed (the symbolic solver is used then)

    def _ready_solver(self):
        """The solver to call: the compiled one once its library is there (waiting for the compiler); if the
        compiler failed, the symbolic one, with the compiler's message in ``compile_error``."""
        if self.compiled is not None and not self._compiled_loaded:
            t0 = time.perf_counter()
            try:
                self.solver = ca.nlpsol("split", "ipopt", self.compiled.wait(), self._solver_opts)
            except RuntimeError as exc:
                self.compile_error = str(exc).strip().splitlines()[0][:300] if str(exc).strip() else repr(exc)
            self._compiled_loaded = True
            self.compile_wait_s = time.perf_counter() - t0
        return self.solver

    def _set_bounds(self):
        """The bounds that do not depend on the sequence: SOC dynamics and battery limits, resistor, unserved
        demand, stored energy with its start and end fixed, the engine's power ceiling."""
        bat, eng, demand, f, n = self.vehicle.battery, self.vehicle.engine, self.demand, self.f, self.n
        dt = demand.dt_s
        self.up_W, self.down_W = eng.ramp_up_Wps * dt, eng.ramp_down_Wps * dt
        self.first_W = min(first_interval_cap_W(self.vehicle, dt, self.opts.sim_dt_s), self.up_W)
        self.r_max = (self.vehicle.brakes.resistor_max_W + np.maximum(-demand.p_trac_W, 0.0)) / P_SCALE_W
        self.e_max = np.maximum(demand.p_trac_W, 0.0) / P_SCALE_W
        z_lb = np.full(n + 1, (bat.soc_min - self.soc0) * self.c_j / E_SCALE_J)
        z_ub = np.full(n + 1, (bat.soc_max - self.soc0) * self.c_j / E_SCALE_J)
        z_lb[0] = z_ub[0] = 0.0
        z_lb[-1] = z_ub[-1] = (self.soc_end - self.soc0) * self.c_j / E_SCALE_J
        if getattr(self.opts, "depot", None) is not None:   # any end SOC up to the start: the depot charges it back
            z_ub[-1] = 0.0
        self.z_bounds = (z_lb, z_ub)
        # below p_max_share of the maximum, except where the demand is beyond what the battery gives at full charge
        p_dis_full = float(f.battery(bat.soc_max - 0.05, 0.0)[3])
        peak = demand.p_trac_W + demand.p_aux_base_W > p_dis_full + self.p_max
        self.q_max_W = np.where(peak, f.p_max_W, self.p_max)

    def release(self):
        """Free the solver and remove its compiled libraries and their generated sources."""
        self.solver = None
        if self.compiled is not None:
            self.compiled.cleanup()
            self.compiled = None

    def check_sources_suffice(self):
        """Fail fast, before the DP and IPOPT, where the demand is beyond engine and battery together at any SOC."""
        soc = np.linspace(self.vehicle.battery.soc_min, self.vehicle.battery.soc_max, 91)
        p_dis = float(np.max(np.asarray(self.f.battery.map(len(soc))(soc, np.zeros(len(soc)))[3])))
        need = self.demand.p_trac_W + self.demand.p_aux_base_W - (p_dis + self.f.p_max_W)
        k = int(np.argmax(need))
        if need[k] > 1e3:
            raise NlpError("check", "Infeasible_Problem_Detected",
                           f"at t = {self.demand.t_s[k]:.0f} s the duty needs {need[k] / 1e3:.0f} kW more than the "
                           f"engine ({self.f.p_max_W / 1e3:.0f} kW) and the battery (at most {p_dis / 1e3:.0f} kW) "
                           f"give together", solver="input check")

    def reach_W(self, on):
        """The most power each interval can have under the ramp for the sequence ``on`` [W]."""
        reach = np.zeros(self.n)
        prev = 0.0
        for k in range(self.n):
            if on[k] > 0.5:
                prev = min(self.q_max_W[k], self.first_W if prev <= 0.0 else prev + self.up_W)
                prev = max(prev, 1e-9)
            else:
                prev = 0.0
            reach[k] = prev
        return reach

    def ramp_bounds(self, on):
        """Bounds of ``P_k - P_{k-1}`` for the sequence ``on`` (module docstring): the first interval of a run at
        most ``first_W`` above zero, no ramp down into a stop."""
        on = np.asarray(on) > 0.5
        was = np.concatenate([[False], on[:-1]])
        ub = np.where(on & ~was, self.first_W, self.up_W)
        lb = np.where(~on & was, -np.inf, -self.down_W)
        return lb / P_SCALE_W, ub / P_SCALE_W

    def solve(self, stage, x0, on, q_lb=None):
        """Solve for the fixed sequence ``on`` from ``x0``, powers at least ``q_lb`` (in P_SCALE units) while on.
        Returns (x, stats); an IPOPT failure raises ``NlpError`` with its status and figures."""
        n = self.n
        on = np.asarray(on, dtype=float)
        z_lb, z_ub = self.z_bounds
        q_ub = np.where(on > 0.5, self.q_max_W / P_SCALE_W, 0.0)
        q_lb = np.where(on > 0.5, np.zeros(n) if q_lb is None else np.minimum(q_lb, q_ub), 0.0)
        lbx = np.concatenate([q_lb, np.zeros(n), z_lb, np.zeros(n)])
        ubx = np.concatenate([q_ub, self.r_max, z_ub, self.e_max])
        r_lb, r_ub = self.ramp_bounds(on)
        zero, inf = np.zeros(n), np.full(n, np.inf)
        lbg = np.concatenate([zero, -inf, -inf, r_lb])
        ubg = np.concatenate([zero, zero, zero, r_ub])
        solver = self._ready_solver()
        t0 = time.perf_counter()
        sol = solver(x0=np.clip(x0, lbx, ubx), p=on, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        stats = solver.stats()
        status = stats.get("return_status", "unknown")
        info = {"status": status, "iterations": int(stats.get("iter_count", -1)), "solve_s": time.perf_counter() - t0}
        if status not in GOOD:
            raise NlpError(stage, status, _explain(status), info=info)
        x = np.asarray(sol["x"]).ravel()
        info["model_fuel_kg"] = float(self.outputs(x, on)[5])
        return x, info

    def initial_guess(self):
        """A start with no information: the engine covering the demand, the SOC at its start."""
        n, d = self.n, self.demand
        q0 = np.clip(d.p_trac_W + d.p_aux_base_W, 0.0, self.p_max) / P_SCALE_W
        return np.concatenate([q0, np.zeros(n), np.zeros(n + 1), np.zeros(n)])

    def pack(self, p_gen_W, p_res_W, soc):
        """The variables' vector from powers [W] and an SOC path (N + 1), no unserved demand."""
        z = (np.asarray(soc) - self.soc0) * self.c_j / E_SCALE_J
        return np.concatenate([np.asarray(p_gen_W) / P_SCALE_W, np.asarray(p_res_W) / P_SCALE_W, z, np.zeros(self.n)])

    def unpack(self, x, on):
        """(P_gen, P_batt, P_res, P_aux, soc, model fuel [kg], unserved) of the solution ``x`` for ``on``."""
        return [np.asarray(v).ravel() for v in self.outputs(x, np.asarray(on, dtype=float))]

    def true_fuel_rate(self, p_gen_W, on):
        """The generator set's own fuel rate [kg/s] at the powers ``p_gen_W`` where ``on``."""
        return np.asarray(self.f.genset.map(self.n)(p_gen_W)[0]).ravel() * on
