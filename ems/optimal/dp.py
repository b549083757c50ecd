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
  (``sim.components.aux.engine_aux_W``);
* transition: ``P_batt = P_trac + P_aux - P``; braking power beyond the battery's charge limit goes to the
  resistor or the mechanical brakes; a discharge beyond ``power_limits_W`` is infeasible;
  ``soc' = soc_after(soc, current_A(P_batt, soc), dt)`` (eqs. 11-12);
* cost: fuel over the interval, plus the fuel of a start (``ems.optimal.nlp.start_fuel_kg``, the rotor's spin-up;
  an option) when the engine goes from off to on;
* terminal: the SOC must end within one grid step of the start value; ``fuel_soc_corrected_kg`` adds the
  simulator's recharge of the difference (``ems.optimal.recharge.at_soc``), for comparisons at the same end SOC.

Infeasible states carry the cost ``INFEASIBLE_KG`` (not infinity, so that linear interpolation between a
feasible and an infeasible grid point stays a very large, finite number); a cost-to-go at or above half of it
is read as infeasible, and SOCs outside the grid are infeasible (no extrapolation). The optimal trajectory is
found forward from the exact start SOC by evaluating every control against the interpolated cost-to-go.

Not modelled here (documented differences from the NLP): the engine's power ramp (the DP may jump from off
to full power; the simulator's ramp makes the replay differ a little) and a minimum on-time.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ems.optimal.demand import Demand, engine_aux_W
from sim import xp_numpy
from sim.backend import on
from sim.components import battery as bat_eq

INFEASIBLE_KG = 1e9


class DpError(RuntimeError):
    def __init__(self, status, message):
        self.status = status
        super().__init__(f"DP: {status}: {message}")


@dataclass(frozen=True)
class DpOptions:
    soc_points: int = 601  # 301 leaves 0.6 % of interpolation error on 1-s steps; 601 -> 1201 moves 0.1 %
    levels: int = 51
    start_cost_kg: float | None = None   # None: the rotor's spin-up (``ems.optimal.nlp.start_fuel_kg``)
    levels_W: tuple | None = None        # explicit on-levels [W] instead of ``levels`` (and the best point)


@dataclass
class DpPlan:
    """The DP's optimal trajectory, interval by interval, in the shape of ``ems.optimal.nlp.Plan`` (so that the plan
    follower replays it)."""
    dt_s: float
    t_s: np.ndarray
    on: np.ndarray
    p_gen_W: np.ndarray
    p_batt_W: np.ndarray
    soc: np.ndarray
    fuel_kgps: np.ndarray
    fuel_kg: float
    fuel_soc_corrected_kg: float
    starts: int
    solve_s: float
    grid: dict
    p_max_W: float
    demand: Demand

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
    """Backward recursion, then the forward pass from the exact start SOC."""
    opts = opts or DpOptions()
    if not vehicle.battery.present:
        raise DpError("input", f"vehicle {vehicle.name!r} has no battery: there is no split to optimise")
    from ems.optimal.recharge import at_soc
    t0 = time.perf_counter()
    bellman = _Bellman(vehicle, demand, opts)
    soc, choice = bellman.forward(bellman.backward())
    dt, p_c, fan_c = demand.dt_s, bellman.p_c, bellman.fan_c
    engine_on = (choice > 0).astype(float)
    p_gen = p_c[choice]
    fuel_rate = bellman.fuel_c[choice]
    starts = int(np.sum(np.diff(np.concatenate([[0.0], engine_on])) > 0.5))
    pb = demand.p_trac_W + demand.p_aux_base_W + fan_c[choice] - p_gen
    fuel = float(np.sum(fuel_rate) * dt + starts * bellman.start)
    return DpPlan(dt_s=dt, t_s=demand.t_s, on=engine_on, p_gen_W=p_gen, p_batt_W=pb, soc=soc, fuel_kgps=fuel_rate,
                  fuel_kg=fuel, fuel_soc_corrected_kg=fuel + at_soc(vehicle, soc[-1], engine_on=bool(engine_on[-1])).kg,
                  starts=starts,
                  solve_s=time.perf_counter() - t0, grid={"soc_points": opts.soc_points, "levels": opts.levels},
                  p_max_W=float(p_c[-1]), demand=demand)


class _Bellman:
    """The recursion's data (SOC grid, controls with their fuel and aux, the battery's limits on the grid,
    the start cost) and its steps."""

    def __init__(self, vehicle, demand: Demand, opts: DpOptions):
        from ems.optimal.nlp import start_fuel_kg
        self.demand, self.bat = demand, vehicle.battery
        self.dt = demand.dt_s
        self.current = on(bat_eq.current_A, xp_numpy)
        self.soc_after = on(bat_eq.soc_after, xp_numpy)
        self.limits = on(bat_eq.power_limits_W, xp_numpy)
        self.grid = np.linspace(self.bat.soc_min, self.bat.soc_max, opts.soc_points)
        self.p_dis, self.p_ch = self.limits(self.grid, self.dt, self.bat)
        self.p_c, self.fuel_c, self.fan_c = _controls(vehicle, opts.levels, opts.levels_W)
        self.start = start_fuel_kg(vehicle) if opts.start_cost_kg is None else opts.start_cost_kg
        self.step = self.grid[1] - self.grid[0]
        self.soc0 = self.bat.soc_initial

    def transition(self, k, soc, pdis, pch):
        """Next SOC [len(soc), C] for every control at the SOCs ``soc``; NaN where infeasible."""
        demand, grid, bat = self.demand, self.grid, self.bat
        pb = demand.p_trac_W[k] + demand.p_aux_base_W[k] + self.fan_c[None, :] - self.p_c[None, :]
        pb = np.maximum(pb, -pch[:, None])     # braking surplus: resistor and mechanical brakes
        ok = pb <= pdis[:, None] + 1e-6
        s = np.broadcast_to(soc[:, None], pb.shape)
        nxt = self.soc_after(s, self.current(pb, s, bat), self.dt, bat)
        return np.where(ok & (nxt >= grid[0] - 1e-12) & (nxt <= grid[-1] + 1e-12), nxt, np.nan)

    def lookahead(self, k, nxt, j_next):
        """Interval cost + interpolated cost-to-go for previous engine state off / on: [2, len, C]."""
        grid = self.grid
        cost_off = np.where(np.isnan(nxt[:, :1]), INFEASIBLE_KG,
                            np.interp(np.nan_to_num(nxt[:, :1]), grid, j_next[0]))
        cost_on = np.where(np.isnan(nxt[:, 1:]), INFEASIBLE_KG,
                           np.interp(np.nan_to_num(nxt[:, 1:]), grid, j_next[1]))
        run = np.concatenate([cost_off, cost_on + self.fuel_c[None, 1:] * self.dt], axis=1)
        from_off = run.copy()
        from_off[:, 1:] += self.start
        return np.stack([from_off, run])

    def backward(self):
        """Cost-to-go [n + 1, 2, len(grid)] per interval, previous engine state and grid SOC."""
        n, grid = self.demand.n, self.grid
        # terminal cost: zero within one grid step of the start SOC
        j = np.full((2, len(grid)), INFEASIBLE_KG)
        j[:, np.abs(grid - self.soc0) <= self.step * (1 + 1e-9)] = 0.0
        costs = np.empty((n + 1, 2, len(grid)))
        costs[n] = j
        for k in range(n - 1, -1, -1):
            nxt = self.transition(k, grid, self.p_dis, self.p_ch)
            j = np.minimum(self.lookahead(k, nxt, j).min(axis=2), INFEASIBLE_KG)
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
            nxt = self.transition(k, np.array([soc[k]]), pdis, pch)
            total = self.lookahead(k, nxt, costs[k + 1])[state, 0]
            c = int(np.argmin(total))
            if total[c] >= 0.5 * INFEASIBLE_KG:
                raise DpError("infeasible", f"no control keeps the duty feasible at t = {demand.t_s[k]:.0f} s "
                                            f"(SOC {soc[k]:.3f}): the battery and engine cannot meet the demand "
                                            f"and the terminal SOC on this grid")
            choice[k] = c
            soc[k + 1] = nxt[0, c]
            state = 1 if c > 0 else 0
        return soc, choice
