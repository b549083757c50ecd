"""Global reference for the engine/battery split: dynamic programming over SOC and engine state.

The same problem as ``ems.optimal.nlp`` (the reference trajectory's demand per interval, ``ems.optimal.demand``), solved on
a grid by Bellman's backward recursion, with the simulator's equations evaluated on arrays (numpy
backend, ``sim.backend.on``):

* state: SOC on a grid (default 601 points over the battery's window: with 1-s steps the SOC moves far
  less than a grid step, and on 301 points the interpolated cost-to-go is 0.6 % off; 601 to 1201 points
  change the fuel by 0.1 %) and the engine's state in the previous interval (off / on), so that a start
  can be charged;
* control per interval: engine off, or on at one of ``levels`` DC powers from idle (0) to the maximum
  (default 51) and at the best point (``sim.components.genset``, so that the grid does not miss it), with the
  generator set's steady fuel rate at that power (``sim.components.genset.steady_points``: operating line,
  inverted generator map, fuel map with its Willans no-load line) and the engine-cooling aux
  (``sim.components.aux.engine_aux_W``), and the standby saving a running engine gives up
  (``ems.optimal.demand.aux_on_W``);
* transition: ``P_batt = P_trac + P_aux - P``; braking power beyond the battery's charge limit goes to the
  resistor or the mechanical brakes; a discharge beyond ``power_limits_W`` at the interval's traction
  peak (``demand.p_trac_max_W``, not only its mean) is infeasible;
  ``soc' = soc_after(soc, current_A(P_batt, soc), dt)`` (eqs. 11-12);
* cost: fuel over the interval, plus the fuel of a start when the engine goes from off to on: by default
  what the simulator's start (starter, ramp, spin-up) burns beyond the same DC energy at the best point
  (``ems.optimal.start_cost.start_cost_kg``, calibrated on the simulator's generator-set stage; about 5 g
  for the C15), so that the DP does not plan starts its replay pays for; ``start_cost_kg`` overrides it;
* the objective (``DpOptions.objective``, ``ems.optimal.objective``): the fuel, or with the cost objective
  the fuel plus the engine's maintenance per second on and the battery's weighted cycle wear of each
  transition (its proxy at the transition's SOC rate), all in kilograms of fuel; ``objective_kg`` is the
  plan's figure of it (its ``fuel_kg`` stays the fuel);
* terminal: the SOC must end within one grid step of the start value (or of ``soc_end``);
  ``fuel_soc_corrected_kg`` adds the simulator's recharge of the difference to the start SOC
  (``ems.optimal.recharge.at_soc``), for comparisons at the same end SOC. With a depot charge
  (``DpOptions.depot``, ``ems.optimal.objective.DepotTerminal``) it may end anywhere from the window's bottom
  up to a grid step above the start, the depot's grid energy from there priced as the terminal cost, and
  ``fuel_soc_corrected_kg`` is the plan's fuel (the grid makes good the rest).

Grid tolerance
--------------
Linear interpolation of the cost-to-go between SOC grid points is the DP's main error, and it shrinks as
the grid is refined. ``solve`` therefore solves again on the nested grid with every interval halved
(``2 soc_points - 1`` points over the same window), and again, until two successive figures at the start
SOC differ by at most ``DpOptions.tolerance_rel`` of the finer one or the next grid would exceed
``DpOptions.max_soc_points``. The plan returned is the finest grid's, and ``grid_tolerance_kg`` is the
difference of its figure and the one before it (``grid["refinements"]`` lists every grid and figure). The
refinement rather than a coarsening: on some duties half of the default grid is still far from converged,
so that a coarser second solve would report the coarse grid's error, not this one's. If the error falls at
least in proportion to the grid step (and keeps its sign), the finest figure is within the tolerance of the
grid-free optimum. Each refinement doubles the points and so the time; ``DpOptions.grid_tolerance=False``
skips them (the plan is then the ``soc_points`` grid's and ``grid_tolerance_kg`` None), e.g. where the DP
only seeds the NLP.

Infeasible states carry the cost ``INFEASIBLE_KG`` (not infinity, so that linear interpolation between a
feasible and an infeasible grid point stays a very large, finite number); a cost-to-go at or above half of it
is read as infeasible, and SOCs outside the grid are infeasible (no extrapolation). The optimal trajectory is
found forward from the exact start SOC by evaluating every control against the interpolated cost-to-go.

Not modelled here (documented differences from the NLP): the engine's power ramp (the DP may jump from off
to full power; the start cost carries what the simulator's ramp costs) and a minimum on-time.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ems.optimal.demand import Demand, aux_on_W, engine_aux_W
from ems.optimal.objective import FUEL, DepotTerminal, Objective, split_cost_kg
from ems.optimal.start_cost import start_cost_kg
from sim import xp_numpy
from sim.backend import on
from sim.components import battery as bat_eq
from sim.components import bus as bus_eq

battery_power_W = on(bus_eq.battery_power_W, xp_numpy)   # the bus, ``sim.components.bus``

INFEASIBLE_KG = 1e9


class DpError(RuntimeError):
    def __init__(self, status, message):
        self.status = status
        super().__init__(f"DP: {status}: {message}")


@dataclass(frozen=True)
class DpOptions:
    soc_points: int = 601  # the first grid: 601 -> 1201 points moves 0.1 % on duty 5, 1.1 % on duty 1
    levels: int = 51
    start_cost_kg: float | None = None   # None: calibrated on the simulator (``ems.optimal.start_cost``)
    levels_W: tuple | None = None        # explicit on-levels [W] instead of ``levels`` (and the best point)
    grid_tolerance: bool = True          # refine the SOC grid for ``grid_tolerance_kg`` (module docstring)
    tolerance_rel: float = 0.003         # refine until two grids' figures differ by at most this share
    max_soc_points: int = 2401           # the finest grid the refinement may reach (time doubles per step)
    soc_end: float | None = None         # terminal SOC (within one grid step); None: the start SOC
    objective: Objective = FUEL          # what the plan minimises (``ems.optimal.objective``)
    depot: DepotTerminal | None = None   # a depot charge after the shift: any end SOC up to the start, its cost


@dataclass
class DpPlan:
    """The DP's optimal trajectory, interval by interval, in the shape of ``ems.optimal.nlp.Plan`` (so that the plan
    follower replays it)."""
    dt_s: float
    t_s: np.ndarray
    on: np.ndarray
    p_gen_W: np.ndarray
    p_batt_W: np.ndarray             # battery terminal power, the braking surplus beyond its charge limit cut
    p_res_W: np.ndarray              # that surplus: braking resistor and mechanical brakes
    p_aux_W: np.ndarray              # aux, engine cooling included
    soc: np.ndarray
    fuel_kgps: np.ndarray
    fuel_kg: float                   # steady fuel of the intervals plus ``starts * start_cost_kg``
    fuel_soc_corrected_kg: float
    starts: int
    start_cost_kg: float
    solve_s: float                   # with the refined grid's solve when the grid tolerance is computed
    grid: dict
    p_max_W: float
    demand: Demand
    grid_tolerance_kg: float | None = None  # |fuel at the start SOC, this grid - the one before| (None: skipped)
    objective_kg: float | None = None  # the objective's figure (``ems.optimal.objective``), kg of fuel

    @property
    def steps(self) -> int:
        return len(self.t_s)


def _controls(vehicle, levels, levels_W=None):
    """DC power, fuel rate and engine-cooling aux of each control: index 0 is 'off', then the on-levels
    (``levels_W``, or ``levels`` powers from idle to the maximum and the best point, so that the grid does
    not miss the most efficient power)."""
    from sim.components.genset import (
        best_charging_power_W,
        max_dc_power_W,
        steady_points,
    )
    eng, gen = vehicle.engine, vehicle.generator
    if levels_W is not None:
        p = np.asarray(levels_W, dtype=float)
        if np.any(p < 0) or np.any(p > max_dc_power_W(eng, gen)):
            raise DpError("grid", f"levels_W must lie in [0, {max_dc_power_W(eng, gen):.0f}] W")
    else:
        p = np.sort(np.append(np.linspace(0.0, max_dc_power_W(eng, gen), levels), best_charging_power_W(eng, gen)))
    pts = steady_points(eng, gen, p)
    if not np.all(pts.feasible):
        raise DpError("grid", "an on-level lies beyond the engine's maximum torque")
    fan = engine_aux_W(vehicle, 1.0, pts.p_mech_W)
    return np.concatenate([[0.0], p]), np.concatenate([[0.0], pts.fuel_kgps]), np.concatenate([[0.0], fan])


def solve(vehicle, demand: Demand, opts: DpOptions | None = None) -> DpPlan:
    """The DP's optimum on ``opts``' grid, refined until its grid tolerance is met (module docstring), unless
    ``opts.grid_tolerance`` is False."""
    opts = opts or DpOptions()
    if not vehicle.battery.present:
        raise DpError("input", f"vehicle {vehicle.name!r} has no battery: there is no split to optimise")
    t0 = time.perf_counter()
    plan = _solve_on_grid(vehicle, demand, opts)
    if opts.grid_tolerance:
        refinements = [[opts.soc_points, plan.fuel_soc_corrected_kg]]
        points = opts.soc_points
        while 2 * points - 1 <= max(opts.max_soc_points, 2 * opts.soc_points - 1):
            points = 2 * points - 1   # every interval halved: the nested grid
            fine = _solve_on_grid(vehicle, demand, replace(opts, soc_points=points))
            tolerance_kg = abs(plan.fuel_soc_corrected_kg - fine.fuel_soc_corrected_kg)
            plan = fine
            refinements.append([points, plan.fuel_soc_corrected_kg])
            if tolerance_kg <= opts.tolerance_rel * plan.fuel_soc_corrected_kg:
                break
        plan.grid_tolerance_kg = tolerance_kg
        plan.grid.update(soc_points=opts.soc_points, plan_soc_points=points, refined_soc_points=points,
                         refined_fuel_soc_corrected_kg=plan.fuel_soc_corrected_kg, refinements=refinements)
    plan.solve_s = time.perf_counter() - t0
    return plan


def _solve_on_grid(vehicle, demand: Demand, opts: DpOptions) -> DpPlan:
    """Backward recursion, then the forward pass from the exact start SOC."""
    from ems.optimal.recharge import at_soc
    t0 = time.perf_counter()
    bellman = _Bellman(vehicle, demand, opts)
    soc, choice = bellman.forward(bellman.backward())
    dt, p_c, fan_c = demand.dt_s, bellman.p_c, bellman.fan_c
    engine_on = (choice > 0).astype(float)
    p_gen = p_c[choice]
    fuel_rate = bellman.fuel_c[choice]
    starts = int(np.sum(np.diff(np.concatenate([[0.0], engine_on])) > 0.5))
    p_aux = aux_on_W(demand, engine_on, fan_c[choice])
    p_ch = bellman.limits(soc[:-1], dt, bellman.bat)[1]
    residual = battery_power_W(demand.p_trac_W, p_aux, p_gen, 0.0)
    pb = np.maximum(residual, -p_ch)       # as in ``_Bellman.transition``
    p_res = pb - residual
    fuel = float(np.sum(fuel_rate) * dt + starts * bellman.start)
    terminal_kg = 0.0 if opts.depot is None else float(opts.depot.kg(soc[-1]))
    at_start = fuel if opts.depot is not None else fuel + at_soc(vehicle, soc[-1], engine_on=bool(engine_on[-1])).kg
    return DpPlan(dt_s=dt, t_s=demand.t_s, on=engine_on, p_gen_W=p_gen, p_batt_W=pb, p_res_W=p_res, p_aux_W=p_aux,
                  soc=soc, fuel_kgps=fuel_rate, fuel_kg=fuel,
                  fuel_soc_corrected_kg=at_start,
                  starts=starts, start_cost_kg=bellman.start, solve_s=time.perf_counter() - t0,
                  grid={"soc_points": opts.soc_points, "levels": opts.levels}, p_max_W=float(p_c[-1]),
                  demand=demand, objective_kg=fuel + split_cost_kg(opts.objective, soc, engine_on, dt) + terminal_kg)


class _AuxOfControls:
    """Every control's aux in interval ``k`` (``ems.optimal.demand.aux_on_W``), indexed as ``aux_c[k]``."""

    def __init__(self, demand: Demand, on_c, fan_c):
        self.base, self.standby, self.on_c, self.fan_c = demand.p_aux_base_W, demand.standby_W, on_c, fan_c

    def __getitem__(self, k):
        return self.base[k] + self.fan_c + self.on_c * self.standby[k]


class _Bellman:
    """The recursion's data (SOC grid, controls with their fuel and aux, the battery's limits on the grid,
    the start cost) and its steps."""

    def __init__(self, vehicle, demand: Demand, opts: DpOptions):
        self.demand, self.bat = demand, vehicle.battery
        self.dt = demand.dt_s
        self.current = on(bat_eq.current_A, xp_numpy)
        self.soc_after = on(bat_eq.soc_after, xp_numpy)
        self.limits = on(bat_eq.power_limits_W, xp_numpy)
        self.grid = np.linspace(self.bat.soc_min, self.bat.soc_max, opts.soc_points)
        self.p_dis, self.p_ch = self.limits(self.grid, self.dt, self.bat)
        self.p_c, self.fuel_c, self.fan_c = _controls(vehicle, opts.levels, opts.levels_W)
        self.on_c = (np.arange(len(self.p_c)) > 0).astype(float)   # control 0 is 'off'
        self.aux_c = _AuxOfControls(demand, self.on_c, self.fan_c)
        self.fuel_dt = self.fuel_c[1:] * self.dt       # an on-level's fuel over the interval
        self.start = start_cost_kg(vehicle) if opts.start_cost_kg is None else opts.start_cost_kg
        self.step = self.grid[1] - self.grid[0]
        self.soc0 = self.bat.soc_initial
        self.objective, self.depot = opts.objective, opts.depot
        self.peak_W = np.maximum(demand.p_trac_max_W - demand.p_trac_W, 0.0)   # each interval's peak above its mean
        self.soc_end = self.soc0 if opts.soc_end is None else opts.soc_end
        if not self.bat.soc_min <= self.soc_end <= self.bat.soc_max:
            raise DpError("input", f"terminal SOC {self.soc_end:g} outside the battery's window "
                                   f"[{self.bat.soc_min:g}, {self.bat.soc_max:g}]")

    def split_cost_kg(self, soc, soc_next, engine_on):
        """What the objective prices beyond the fuel (``ems.optimal.objective``) for intervals from ``soc`` to
        ``soc_next`` with the engine ``engine_on`` (arrays that broadcast), in kg of fuel; None for the fuel
        objective."""
        if not self.objective.prices_split:
            return None
        return self.objective.interval_kg(soc, soc_next, engine_on, self.dt, xp_numpy)

    def transition(self, k, soc, pdis, pch):
        """Next SOC [len(soc), C] for every control at the SOCs ``soc``, whether it is feasible, and what the
        objective prices beyond the fuel (``split_cost_kg``; None for the fuel objective)."""
        bat = self.bat
        raw = battery_power_W(self.demand.p_trac_W[k], self.aux_c[k][None, :], self.p_c[None, :], 0.0)
        pb = np.maximum(raw, -pch[:, None])    # braking surplus: resistor and mechanical brakes
        # the battery must give the interval's traction peak, not only its mean (a plan without the engine
        # would otherwise be traction-limited in its replay at the plant step); the bus is linear in the
        # traction, so the peak's battery power is the mean's plus the difference
        ok = raw + self.peak_W[k] <= pdis[:, None] + 1e-6
        s = soc[:, None]   # broadcast against the controls: the SOC's own terms once per SOC
        nxt = self.soc_after(s, self.current(pb, s, bat), self.dt, bat)
        ok &= (nxt >= self.grid[0] - 1e-12) & (nxt <= self.grid[-1] + 1e-12)
        return nxt, ok, self.split_cost_kg(s, nxt, self.on_c[None, :])

    def _next_costs(self, nxt, ok, split, j_next):
        """Interpolated cost-to-go of the next SOCs (engine off: control 0; on: the others), the interval's fuel
        (and ``split``, the objective's other costs) added, ``INFEASIBLE_KG`` where infeasible:
        ([len, 1], [len, C - 1])."""
        grid = self.grid
        next_off = np.interp(nxt[:, :1], grid, j_next[0])
        next_on = np.interp(nxt[:, 1:], grid, j_next[1]) + self.fuel_dt[None, :]
        if split is not None:
            next_off, next_on = next_off + split[:, :1], next_on + split[:, 1:]
        cost_off = np.where(ok[:, :1], next_off, INFEASIBLE_KG)
        cost_on = np.where(ok[:, 1:], next_on, INFEASIBLE_KG)
        return cost_off, cost_on

    def lookahead(self, nxt, ok, split, j_next):
        """Interval cost + interpolated cost-to-go for previous engine state off / on: [2, len, C]."""
        cost_off, cost_on = self._next_costs(nxt, ok, split, j_next)
        return np.stack([np.concatenate([cost_off, cost_on + self.start], axis=1),
                         np.concatenate([cost_off, cost_on], axis=1)])

    def cost_to_go(self, nxt, ok, split, j_next):
        """The recursion's step: cost-to-go [2, len] for previous engine state off / on; the minimum of
        ``lookahead`` without building its array (a start costs the same at every on-level)."""
        cost_off, cost_on = self._next_costs(nxt, ok, split, j_next)
        best_on = cost_on.min(axis=1)
        j = np.stack([np.minimum(cost_off[:, 0], best_on + self.start), np.minimum(cost_off[:, 0], best_on)])
        return np.minimum(j, INFEASIBLE_KG)

    def backward(self):
        """Cost-to-go [n + 1, 2, len(grid)] per interval, previous engine state and grid SOC."""
        n, grid = self.demand.n, self.grid
        # terminal cost: zero within one grid step of the terminal SOC
        j = np.full((2, len(grid)), INFEASIBLE_KG)
        j[:, np.abs(grid - self.soc_end) <= self.step * (1 + 1e-9)] = 0.0
        if self.depot is not None:
            below = grid <= self.soc_end + self.step * (1 + 1e-9)
            j[:, below] = self.depot.kg(grid[below])
        costs = np.empty((n + 1, 2, len(grid)))
        costs[n] = j
        for k in range(n - 1, -1, -1):
            j = self.cost_to_go(*self.transition(k, grid, self.p_dis, self.p_ch), j)
            costs[k] = j
        return costs

    def forward(self, costs):
        """The optimal trajectory from the exact start SOC: (soc [n + 1], control index [n])."""
        demand, n = self.demand, self.demand.n
        soc = np.empty(n + 1)
        soc[0] = self.soc0
        choice = np.zeros(n, dtype=int)
        state = 0  # engine off before the first interval
        for k in range(n):
            pdis, pch = self.limits(np.array([soc[k]]), self.dt, self.bat)
            nxt, ok, split = self.transition(k, np.array([soc[k]]), pdis, pch)
            total = self.lookahead(nxt, ok, split, costs[k + 1])[state, 0]
            c = int(np.argmin(total))
            if total[c] >= 0.5 * INFEASIBLE_KG:
                raise DpError("infeasible", f"no control keeps the duty feasible at t = {demand.t_s[k]:.0f} s "
                                            f"(SOC {soc[k]:.3f}): the battery and engine cannot meet the demand "
                                            f"and the terminal SOC on this grid")
            choice[k] = c
            soc[k + 1] = nxt[0, c]
            state = 1 if c > 0 else 0
        return soc, choice
