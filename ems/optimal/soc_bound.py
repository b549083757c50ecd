"""A lower bound on the fuel of any split of one run's trajectory that keeps the SOC window: a linear
programme over intervals, each interval's fuel bounded by its own Lagrangian dual.

``ems.optimal.bound`` prices the stored energy at ONE price over the whole run and so cannot see the SOC: its
minimiser may store braking energy in a battery that is already full, or draw on one that is empty. This
bound keeps the stored energy at the boundaries of intervals of ``m`` plant steps (``interval_s``, 10 s by
default) as variables of a linear programme whose every constraint holds for every split of the trajectory
(the data of ``ems.optimal.bound_demand``) that keeps the battery's SOC window and ends at or above the
run's end SOC. Its optimum is therefore at most the fuel of every such split. With ``K`` intervals,
``E_k`` the stored energy at the start of interval ``k`` [kWh], ``X_k = E_k - E_{k+1}`` the stored energy the
interval uses, ``t_k`` its fuel [kg]:

    min sum_k t_k  subject to (1)-(6).

Each constraint, and why every split satisfies it (its own ``t_k``, ``X_k``, ``E_k``, with ``Y_k``, ``z_k`` as
below):

1. **interval duals**: ``t_k >= g_k(mu) - mu Y_k`` for every price ``mu >= 0`` of a grid, ``g_k(mu)`` the least
   over the interval's steps of ``sum (fuel + mu l dt)`` (``ems.optimal.bound._Dual.step_costs`` and the
   engine-state recursion restricted to the interval, ``ems.optimal.bound.ramp_interval_totals``). Weak
   duality, step by step exactly as ``ems.optimal.bound`` argues for the whole run (fuel at least the
   generator set's convex envelope, stored energy at least ``l`` at the largest open-circuit voltage, the
   ramp after a start, the cooling's one-step lag): ``fuel_k + mu Y_k >= g_k(mu)``. Two relaxations make it
   hold per interval: the interval may start in any engine state and end in any (each split's own states
   are among those the minimum runs over), and the cooling load a running step puts on the NEXT step's bus
   is dropped at an interval's last step (its stored energy belongs to the next interval; ``l`` rises with
   the bus power, so dropping a load only lowers the estimate). So each line is below the interval's least
   fuel for the energy ``Y_k``, for every price, and the lines' upper envelope is a convex, piecewise-linear
   under-estimate of it;
2. **compressor**: ``X_k = Y_k + z_k``, ``z_k >= 0``, ``sum_k z_k >= s_c C_min``: the compressor's least
   energy ``C_min`` beyond what steps that may be dissipating can take for free costs stored energy at
   least at the least slope ``s_c`` of ``l`` (``ems.optimal.bound``'s compressor argument, per step), so that
   ``z_k``, the stored energy interval ``k`` spends on it at that slope, is non-negative, is not counted in
   ``g_k``'s energy, and sums to at least the whole run's figure;
3. **SOC window**: ``soc_lo C <= E_k <= soc_hi C`` at every boundary (the window of ``bound_demand``: the
   battery's, widened to the run's own extremes); inside an interval the SOC is free, a relaxation;
4. **end**: ``E_K >= soc_end C``;
5. **charge derating**: ``E_max - E_{k+1} >= beta_k (E_max - E_k)``, ``E_max = soc_max C``,
   ``beta_k = (1 - alpha dt)^{m_k}``, ``alpha = P_ch / ((soc_max - soc_derate_charge) C)``. The plant limits a
   step's charge to ``k_ch(soc) (U_oc i + R i^2)`` at the step's start SOC
   (``sim.components.battery.power_limits_W``, ``sim.sources.bus_balance``), with ``k_ch = min(1, (soc_max -
   soc) / (soc_max - soc_derate_charge))``, the current at most the rated one and ``U_oc`` at most its
   largest, so at most ``k_ch P_ch`` (``P_ch``: the rated current at the largest OCV). The stored energy
   rises by less than the terminal power (``U_oc I = p - R I^2``), so per step ``E_max - E' >= (1 - alpha dt)
   (E_max - E)`` wherever ``E <= E_max`` (for SOC below the derating ``k_ch = 1 <= (E_max - E) / ((soc_max -
   soc_derate_charge) C)``), and by induction over the interval's steps. A run that starts in the window
   never leaves it (the limits fall to zero at its ends), so this holds throughout;
6. **discharge derating**: ``E_{k+1} - E_min >= beta'_k (E_k - E_min)``, the same argument with ``k_dis`` and
   the discharge current at most ``k_dis`` times the rated one (``U I - R I^2`` is concave and rises with
   ``I`` below ``U / 2R``), so the stored energy falls by at most ``k_dis U_max I_rated dt`` a step;
7. **the SOC-blind bound itself**: ``sum_k t_k >= G(lambda*) - lambda* sum_k Y_k`` at the price
   ``lambda*`` that ``ems.optimal.bound.lower_bound`` found, ``G`` its inner minimum over the whole run
   (the same weak duality over the whole run, without the interval relaxations of 1). With 2 and 4 it gives
   ``sum t_k >= ems.optimal.bound``'s figure, so this bound is never below that one.

8. **SOC cells** (``cell_soc``; None skips them): ``t_k >= c - mu X_k - kappa E_k`` with ``kappa >= 0`` and
   ``c = min_i (g_{k,i}(mu) + kappa e_i)``, ``g_{k,i}`` the interval's dual with the battery's estimates over
   the SOCs an interval starting in cell ``i`` (lower edge ``e_i``) can reach (``ems.optimal.bound._Battery``
   of that range: its largest open-circuit voltage, its derating factors at their most permissive; the
   reach: at most the rated charge, and what the engine at full power and the braking give, per step, up;
   the rated current at the largest voltage down). On cell ``i`` the line is at most ``g_{k,i}(mu) - mu
   X_k`` (it falls with ``E``, largest at the lower edge), and ``g_{k,i}(mu) - mu X_k <= fuel_k`` there by
   constraint 1's argument with those estimates (the stored energy the interval uses, compressor
   included, is at least the model's at the cell's voltage: ``l`` falls with the open-circuit voltage for
   every terminal power). The cells cover the window, so every split satisfies one of them, hence the line.

Constraints 1, 2 and 7 rest on ``ems.optimal.bound``'s per-step estimates and share its one unproved
assumption, the quasi-static generator set (``NOT_PROVED``): the figure is a lower bound, not certified.

What it still does not see: the battery's open-circuit voltage and power limits as functions of the SOC
inside the window (``l`` is taken at the largest open-circuit voltage in every interval, the rated limits
everywhere but in the derating bands); the SOC inside an interval. Finer intervals tighten 3-6 and loosen the
boundary relaxations of 1, so the interval length is a choice, not a refinement (every choice is a bound;
``ems optimize --method soc-bound`` reports the one it used). A dynamic programme over SOC cells would see the
open-circuit voltage per cell, but its rounding of the next SOC up to a cell edge, which keeps it a bound,
gives away up to a cell of stored energy in every interval: over duty 5's 516 ten-second intervals even a
0.01 % cell would hand out 2 kWh, more than the gap it would close. The linear programme has no such
rounding: the stored energy is exact at every boundary.

Measured (hybrid 744, the battery-preferred run's trajectory, 10-s intervals, 23 prices): duty 5 9.6097 kg and
duty 6 5.1404 kg, both EQUAL to ``ems.optimal.bound`` (9.6097, 5.1404): on neither does the window bind at
the optimum (its SOC stays within 0.81-0.95 and 0.89-0.95), and the cells of constraint 8 (0.02 wide) add
nothing on either (125 s on duty 5 with them, 16 s without); without constraint 7 the programme gives 9.527 (60-s intervals: 9.543) and 5.099
(5.107; 300 s: 5.110): the interval relaxations of 1 cost more than the window gains. Where the window binds
it is far tighter: a battery 0.1 % below its top with a minute of braking, then a minute of motoring,
1.042 kg against 0.028 (``tests/test_soc_bound.py``).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ems.optimal.bound import (
    NOT_PROVED,
    BoundError,
    _Battery,
    _Dual,
    lower_bound,
    ramp_interval_totals,
)
from ems.optimal.bound_demand import BoundDemand

J_PER_KWH = 3.6e6
# stored-energy prices of the interval duals [kg/kWh]: from nothing (a full battery dumping braking energy) to
# above any engine's fuel per stored kWh (the C15's best is about 0.2 kg/kWh of DC energy), dense near it
PRICES_KG_PER_KWH = (0.0, 0.02, 0.05, 0.08, 0.1, 0.12, 0.14, 0.16, 0.18, 0.19, 0.2, 0.205, 0.21, 0.215, 0.22,
                     0.225, 0.23, 0.24, 0.25, 0.27, 0.3, 0.35, 0.4)
INTERVAL_S = 10.0
# the prices of the SOC cells' duals (constraint 8): fewer, each costs one pass over the run per cell
CELL_PRICES_KG_PER_KWH = (0.0, 0.1, 0.16, 0.19, 0.2, 0.21, 0.22, 0.23, 0.25, 0.3, 0.4)
CELL_SOC = 0.02       # the SOC cells' width near the start SOC (coarser away from it)


@dataclass
class SocBound:
    lower_bound_kg: float
    status: str
    solve_s: float
    trajectory: str
    soc_end: float
    interval_s: float
    intervals: int
    prices: int                      # price lines per interval
    flat_bound_kg: float             # ems.optimal.bound's figure (constraint 7)
    duals_s: float                   # time of the interval duals (the LP's is the rest)
    soc: np.ndarray = field(repr=False, default=None)    # the LP's SOC at the interval boundaries
    certified: bool = False
    not_proved: tuple = field(default=NOT_PROVED)
    bound_for: str = ("the fuel of every engine/battery split of the trajectory that keeps the SOC window and "
                      "ends at or above the end SOC")


def interval_duals(dual: _Dual, m_steps: int, prices_kgpJ) -> np.ndarray:
    """``g_k(mu)`` [kg] for each interval of ``m_steps`` steps (rows) and price (columns): constraint 1 of the
    module docstring (the cooling load of each interval's last step dropped)."""
    n = len(dual.base)
    last = np.zeros(n, dtype=bool)
    last[m_steps - 1::m_steps] = True
    slope = np.where(last, 0.0, dual.slope_next)
    cols = []
    for mu in prices_kgpJ:
        c_off, _, c_on, _ = dual.step_costs(float(mu), slope)
        cols.append(ramp_interval_totals(c_off, c_on, m_steps))
    return np.stack(cols, axis=1)


def soc_cells(dem: BoundDemand, cell_soc=CELL_SOC):
    """The edges of the SOC cells of constraint 8: ``cell_soc`` wide from 0.15 below the start SOC up to the
    window's top, 0.1 wide below that (every edge a choice: each cell's dual holds for any)."""
    lo, hi = dem.soc_lo, dem.soc_hi
    fine = np.arange(dem.soc0 - 0.15, hi, cell_soc) if cell_soc > 0 else np.array([])
    coarse = np.arange(lo, dem.soc0 - 0.15, 0.1)
    edges = np.union1d(np.concatenate([coarse, fine]), [lo, hi])
    return edges[(edges >= lo) & (edges <= hi)]


def cell_duals(dual: _Dual, vehicle, dem: BoundDemand, m_steps: int, prices_kgpJ, edges) -> np.ndarray:
    """``g_{k,i}(mu)`` [kg] (cells i, intervals k, prices): constraint 8 of the module docstring, the battery's
    estimates taken over the SOCs an interval that starts in cell ``i`` can reach."""
    bat, dt, n = vehicle.battery, dem.sim_dt_s, dem.n
    starts = np.arange(0, n, m_steps)
    p_max = float(dual.caps[-1])
    # the most the SOC can rise in an interval: each step charges at most the rated limit and at most what the
    # engine at full power and the braking give beyond the bus's other loads (the stored energy rises by less
    # than the terminal power); fall: at most the rated current at the largest open-circuit voltage
    charge_W = np.minimum(-dual.bt.b_lo, np.maximum(p_max - dual.base, 0.0))
    rise = float(np.max(np.add.reduceat(charge_W, starts))) * dt / bat.capacity_J
    fall = dual.bt.u * bat.max_discharge_current_A * m_steps * dt / bat.capacity_J
    out = []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        rng = (max(lo - fall, bat.soc_min), min(hi + rise, bat.soc_max))
        out.append(interval_duals(dual.with_battery(_Battery(bat, rng)), m_steps, prices_kgpJ))
    return np.stack(out)


def _cell_cuts(gc, edges_kwh, mus):
    """Lines ``t_k >= c - mu X_k - kappa E_k`` below every cell's dual (constraint 8): for each interval,
    price and slope ``kappa >= 0`` (the staircase's secants), ``c = min_i (g_{k,i}(mu) + kappa e_i)`` with
    ``e_i`` the cell's lower edge, so that the line is below ``g_{k,i}(mu) - mu X`` on all of cell ``i``
    (it falls with ``E``: its largest value on the cell is at the lower edge). Returns (interval, c, mu,
    kappa) arrays, one entry per cut."""
    n_cells, k_n, n_mu = gc.shape
    lo = edges_kwh[:-1]
    width = np.diff(lo) if n_cells > 1 else np.array([1.0])
    out_k, out_c, out_mu, out_kap = [], [], [], []
    g = np.where(np.isfinite(gc), gc, np.inf)
    for l in range(n_mu):
        gl = g[:, :, l]                                   # (I, K)
        sec = np.maximum((gl[:-1] - gl[1:]) / width[:, None], 0.0) if n_cells > 1 else np.zeros((0, k_n))
        sec = np.where(np.isfinite(sec), sec, 0.0)
        for kap in list(sec) + [np.zeros(k_n)]:
            c = np.min(gl + kap[None, :] * lo[:, None], axis=0)
            ok = np.isfinite(c) & (kap > 0.0)
            ks = np.flatnonzero(ok)
            out_k.append(ks)
            out_c.append(c[ks])
            out_mu.append(np.full(len(ks), mus[l]))
            out_kap.append(kap[ks])
    return (np.concatenate(out_k), np.concatenate(out_c), np.concatenate(out_mu), np.concatenate(out_kap))


def _derate_factor(rate_per_s, dt_s, steps):
    return (1.0 - rate_per_s * dt_s) ** steps if rate_per_s * dt_s < 1.0 else 0.0


def soc_lower_bound(vehicle, dem: BoundDemand, *, interval_s: float = INTERVAL_S,
                    prices_kg_per_kWh=PRICES_KG_PER_KWH, cell_soc: float | None = CELL_SOC,
                    cell_prices_kg_per_kWh=CELL_PRICES_KG_PER_KWH, flat_cut: bool = True) -> SocBound:
    """The linear programme of the module docstring for the trajectory ``dem`` (``bound_demand``)."""
    from scipy.optimize import linprog
    from scipy.sparse import coo_matrix

    bat = vehicle.battery
    if not bat.present:
        raise BoundError("input", f"vehicle {vehicle.name!r} has no battery")
    t0 = time.perf_counter()
    flat = lower_bound(vehicle, dem)
    dual = _Dual(vehicle, dem)
    dt, n = dem.sim_dt_s, dem.n
    m = max(int(round(interval_s / dt)), 1)
    steps = np.minimum(m, n - np.arange(0, n, m))          # steps per interval (the last may be shorter)
    k_n = len(steps)
    mus = np.asarray(sorted(set(prices_kg_per_kWh)), dtype=float)
    if np.any(mus < 0.0):
        raise ValueError("soc bound: the prices must be >= 0")
    g = interval_duals(dual, m, mus / J_PER_KWH)           # [kg], (K, L)
    cap = bat.capacity_J / J_PER_KWH                        # [kWh]
    cuts8 = None
    if cell_soc is not None:
        edges = soc_cells(dem, cell_soc)
        cmus = np.asarray(sorted(set(cell_prices_kg_per_kWh)), dtype=float)
        gc = cell_duals(dual, vehicle, dem, m, cmus / J_PER_KWH, edges)   # (I, K, L)
        cuts8 = _cell_cuts(gc, edges * cap, cmus)
    duals_s = time.perf_counter() - t0
    lam = flat.price_kg_per_kWh / J_PER_KWH                 # [kg/J]
    comp_kwh = dual.compressor_J * dual.compressor_slope / J_PER_KWH
    total_star = flat.lower_bound_kg - lam * (dual.compressor_term_J(lam) - dual.target_J)   # G(lambda*)

    # variables: t (K), Y (K), z (K), E_1..E_K (K) [kg, kWh]
    it, iy, iz, ie = 0, k_n, 2 * k_n, 3 * k_n
    nv = 4 * k_n
    rows, cols, vals, rhs = [], [], [], []
    r = 0
    big = np.isfinite(g)
    for l, mu in enumerate(mus):                           # (1) t_k >= g_kl - mu Y_k
        ks = np.flatnonzero(big[:, l])
        rr = r + np.arange(len(ks))
        rows += [rr, rr]
        cols += [it + ks, iy + ks]
        vals += [np.full(len(ks), -1.0), np.full(len(ks), -mu)]
        rhs.append(-g[ks, l])
        r += len(ks)
    if cuts8 is not None:                                  # (8) t_k >= c - mu X_k - kappa E_k
        kk, cc, mm, kap = cuts8
        rr = r + np.arange(len(kk))
        rows += [rr, rr, rr]
        cols += [it + kk, iy + kk, iz + kk]
        vals += [np.full(len(kk), -1.0), -mm, -mm]
        b = -cc
        later = kk > 0
        rows.append(rr[later])
        cols.append(ie + kk[later] - 1)
        vals.append(-kap[later])
        b = b + np.where(later, 0.0, kap * dem.soc0 * cap)
        rhs.append(b)
        r += len(kk)
    ks = np.arange(k_n)
    # (7) sum t >= G(lambda*) - lambda* sum Y (dropped with flat_cut=False: a diagnosis of 1-6 and 8 alone)
    rows += [np.full(k_n, r), np.full(k_n, r)]
    cols += [it + ks, iy + ks]
    vals += [np.full(k_n, -1.0), np.full(k_n, -lam * J_PER_KWH)]
    rhs.append(np.array([-total_star if flat_cut else 0.0]))
    r += 1
    # (2) sum z >= compressor
    rows.append(np.full(k_n, r))
    cols.append(iz + ks)
    vals.append(np.full(k_n, -1.0))
    rhs.append(np.array([-comp_kwh]))
    r += 1
    e0 = dem.soc0 * cap
    in_window = bat.soc_min <= dem.soc0 <= bat.soc_max
    for kind, width, a_W in (("ch", bat.soc_max - bat.soc_derate_charge, -dual.bt.b_lo),
                             ("dis", bat.soc_derate_discharge - bat.soc_min,
                              dual.bt.u * bat.max_discharge_current_A)):
        if not in_window or width <= 0.0:
            continue
        beta = np.array([_derate_factor(a_W / (width * bat.capacity_J), dt, s) for s in steps])
        sign = 1.0 if kind == "ch" else -1.0
        ref = bat.soc_max * cap if kind == "ch" else bat.soc_min * cap
        # ch: E_{k+1} - beta E_k <= (1 - beta) E_max;  dis: -E_{k+1} + beta E_k <= -(1 - beta) E_min
        rr = r + ks
        rows += [rr]
        cols += [ie + ks]
        vals += [np.full(k_n, sign)]
        prev = ks[1:]
        rows += [r + prev]
        cols += [ie + prev - 1]
        vals += [-sign * beta[1:]]
        b = sign * (1.0 - beta) * ref
        b[0] += sign * beta[0] * e0            # E_0 is known
        rhs.append(b)
        r += k_n
    a_ub = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(r, nv))
    b_ub = np.concatenate(rhs)
    # E_{k+1} - E_k + Y_k + z_k = 0 (E_0 on the right)
    eq = coo_matrix((np.concatenate([np.ones(k_n), -np.ones(k_n - 1), np.ones(k_n), np.ones(k_n)]),
                     (np.concatenate([ks, ks[1:], ks, ks]),
                      np.concatenate([ie + ks, ie + ks[1:] - 1, iy + ks, iz + ks]))), shape=(k_n, nv))
    b_eq = np.zeros(k_n)
    b_eq[0] = e0
    lo_e, hi_e = dem.soc_lo * cap, dem.soc_hi * cap
    bounds = ([(0.0, None)] * k_n + [(None, None)] * k_n + [(0.0, None)] * k_n
              + [(lo_e, hi_e)] * (k_n - 1) + [(max(lo_e, dem.soc_end * cap), hi_e)])
    res = linprog(np.concatenate([np.ones(k_n), np.zeros(3 * k_n)]), A_ub=a_ub.tocsr(), b_ub=b_ub,
                  A_eq=eq.tocsr(), b_eq=b_eq, bounds=bounds, method="highs")
    if res.status != 0:
        raise BoundError("infeasible" if res.status == 2 else "solver", f"soc bound LP: {res.message}")
    soc = np.concatenate([[dem.soc0], res.x[ie:ie + k_n] / cap])
    value = float(res.fun)
    return SocBound(lower_bound_kg=value, status="optimal", solve_s=time.perf_counter() - t0,
                    trajectory=dem.trajectory, soc_end=dem.soc_end, interval_s=float(steps[0] * dt),
                    intervals=k_n, prices=len(mus), flat_bound_kg=flat.lower_bound_kg, duals_s=duals_s, soc=soc)


def reference_soc_bound(result, **kw) -> SocBound:
    """The bound of the optimisers' reference run over the duty, ending at the start SOC (as
    ``ems.optimal.bound.reference_bound``)."""
    from ems.optimal.bound_demand import bound_demand
    summ = result.summary()
    dem = bound_demand(result, until_s=summ["duration_s"], soc_end=result.vehicle.battery.soc_initial,
                       trajectory=f"{summ['strategy']} on {result.duty.name} (reference, to the duty's end, at "
                                  "the start SOC)")
    return soc_lower_bound(result.vehicle, dem, **kw)
