"""A lower bound on the fuel of a duty: a linear relaxation solved by HiGHS (``scipy.optimize.linprog``).

Why not qpsolvers: with quadratic losses replaced by tangent cuts the relaxation is a linear programme, and
qpsolvers hands HiGHS a (zero) Hessian, which sends it to its QP solver, more than an order of magnitude
slower than the LP path that ``linprog(method="highs")`` takes (same HiGHS library).

Same demand as ``ems.optimal.nlp`` and ``ems.optimal.dp`` (``ems.optimal.demand``: the reference trajectory, interval by interval).
Variables per interval: generator set DC power ``P``, fuel rate ``f``, battery terminal power ``b``, battery
internal power ``i`` (what leaves the stored energy), dissipated power ``r`` (resistor or mechanical
brakes); stored energy ``E`` at the interval boundaries. Minimise ``sum f dt`` subject to

1. ``f >= a_j + c_j P`` for 24 of the segments of the lower convex envelope of the generator set's steady
   fuel curve *including the engine-off point* (0 kW, 0 kg/s) (a subset of its lines lies below it);
2. ``b = P_trac + P_aux,base - P + r`` (the bus), ``0 <= r <= resistor + electric braking on offer``;
3. ``i >= b + (R / U_max^2)(2 b_j b - b_j^2)`` for tangent points ``b_j`` (tangents of ``b + R b^2 / U_max^2``);
4. ``E_{k+1} = E_k - i_k dt``, ``E`` within the SOC window, ``E_N = E_0`` (or a window around it);
5. ``-max_soc P_ch,max <= b <= max_soc P_dis,max`` and ``0 <= P <= P_max``.

Why every run the simulator can make on this trajectory is feasible here, so that the optimum is a bound:

* fuel: whatever the engine does within an interval (off, idling, any power, switching), its mean fuel
  rate is at least the convex envelope at its mean power: the envelope lies below the fuel curve and the
  off point, and a convex function of the mean is at most the mean of the function (Jensen);
* battery: with current ``I`` the stored energy falls by ``U_oc I dt`` = ``(b + R I^2) dt`` (eqs. 11-12);
  since the terminal voltage never exceeds ``U_max = n_s * cell_max_V`` (the window ``power_limits_W``
  keeps), ``I^2 >= b^2 / U_max^2``; tangents of a convex function lie below it; so the true internal power
  satisfies 3;
* the bus balance is the simulator's, with the engine-cooling aux dropped (it is >= 0, so dropping it only
  lowers the bound), and the starter energy, ramps, minimum on-times and start costs dropped (each only
  adds fuel or constraints);
* the battery power limits of every SOC lie inside the limits of 5.

Merging ``block`` intervals into one (their means) keeps it a bound: the fuel envelope and the loss are
convex, so the mean of each over a block is at least its value at the block's mean power (Jensen); the
energy balance is linear; the limits of the mean lie within the means of the limits; the SOC window is
then imposed at the blocks' boundaries only. It is weaker, and much faster.

Approximations that make it only approximately a bound: the demand is that of one trajectory (the
reference run's; another trajectory has another bound), taken as interval means (within an interval a
varying battery power has more loss than its mean, so the means only lower the bound: still valid).
The fuel envelope is computed on a fine grid of the curve (2001 powers); between grid points the curve is
piecewise smooth, and the envelope's chords lie below its convex hull to within that resolution.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog

from ems.optimal.casadi_plant import lower_convex_hull
from ems.optimal.demand import Demand
from sim import xp_numpy
from sim.backend import on
from sim.components import battery as bat_eq

HIGHS_STATUS = {1: "iteration_limit", 2: "infeasible", 3: "unbounded", 4: "numerical_difficulties"}


class BoundError(RuntimeError):
    def __init__(self, status, message):
        self.status = status
        super().__init__(f"bound: {status}: {message}")


@dataclass
class Bound:
    lower_bound_kg: float
    status: str
    solve_s: float
    p_gen_W: np.ndarray
    soc: np.ndarray


def fuel_envelope_segments(vehicle, n=2001, segments=24):
    """(intercepts [kg/s], slopes [kg/J]) of the lower convex envelope of the steady fuel curve and the
    engine-off point (0, 0)."""
    from sim.components.genset import charging_points
    pts = charging_points(vehicle.engine, vehicle.generator, n=n)
    x = np.concatenate([[0.0], pts.p_dc_W])
    y = np.concatenate([[0.0], pts.fuel_kgps])
    keep = lower_convex_hull(x, y)
    xv, yv = x[keep], y[keep]
    slopes = np.diff(yv) / np.diff(xv)
    intercepts = yv[:-1] - slopes * xv[:-1]
    # a subset of the envelope's lines is a function below it (still a bound); keep about `segments`
    pick = np.unique(np.round(np.linspace(0, len(slopes) - 1, min(segments, len(slopes)))).astype(int))
    return intercepts[pick], slopes[pick], float(pts.p_dc_W[-1])


def aggregate(demand: Demand, block: int) -> Demand:
    """The demand in blocks of ``block`` intervals (means; the last block padded with standstill)."""
    if block <= 1:
        return demand
    n = int(np.ceil(demand.n / block))
    pad = n * block - demand.n

    def mean(x, fill=0.0):
        return np.concatenate([x, np.full(pad, fill)]).reshape(n, block).mean(axis=1)
    aux_fill = float(demand.p_aux_base_W[-1])
    return Demand(dt_s=demand.dt_s * block, t_s=np.arange(n) * demand.dt_s * block, p_trac_W=mean(demand.p_trac_W),
                  p_aux_base_W=mean(demand.p_aux_base_W, aux_fill), p_trac_max_W=mean(demand.p_trac_max_W),
                  v_mps=mean(demand.v_mps), duration_s=demand.duration_s, reference=demand.reference)


def lower_bound(vehicle, demand: Demand, *, soc_end_window: float = 0.0, tangents: int = 15,
                block: int = 5) -> Bound:
    """Solve the relaxation; ``soc_end_window``: the final SOC may differ from the start by this much;
    ``block``: intervals merged into one (means; still a bound, see ``aggregate``)."""
    bat = vehicle.battery
    if not bat.present:
        raise BoundError("input", f"vehicle {vehicle.name!r} has no battery")
    t0 = time.perf_counter()
    demand = aggregate(demand, block)
    n, dt = demand.n, demand.dt_s
    a, c, p_max = fuel_envelope_segments(vehicle)
    soc_grid = np.linspace(bat.soc_min, bat.soc_max, 181)
    p_dis, p_ch = on(bat_eq.power_limits_W, xp_numpy)(soc_grid, dt, bat)
    b_lo, b_hi = -float(np.max(p_ch)), float(np.max(p_dis))
    r_ohm = bat.n_series * bat.cell_resistance_ohm / bat.n_parallel
    k_loss = r_ohm / (bat.n_series * bat.cell_max_V) ** 2
    cap_j = bat.capacity_J
    s = 1e5  # powers in 100 kW, energies in 100 kJ, fuel in kg per 100 kJ... scaled for the solver
    # variable blocks: P, f, b, i, r (n each), E (n + 1)
    nv = 5 * n + n + 1
    iP, iF, iB, iI, iR = (np.arange(n) + j * n for j in range(5))
    iE = 5 * n + np.arange(n + 1)

    # inequalities G x <= h
    g_rows, g_cols, g_vals, h = [], [], [], []
    row = 0
    k = np.arange(n)
    for aj, cj in zip(a, c, strict=True):          # a_j + c_j P - f <= 0   (P in 100 kW, f in kg/s * 1e3)
        g_rows += [row + k, row + k]
        g_cols += [iP, iF]
        g_vals += [np.full(n, cj * s * 1e3), np.full(n, -1.0)]
        h.append(np.full(n, -aj * 1e3))
        row += n
    for bj in np.linspace(b_lo, b_hi, tangents):   # b + k(2 bj b - bj^2) - i <= 0   (powers in 100 kW)
        g_rows += [row + k, row + k]
        g_cols += [iB, iI]
        g_vals += [np.full(n, 1.0 + 2.0 * k_loss * bj), np.full(n, -1.0)]
        h.append(np.full(n, k_loss * bj * bj / s))
        row += n
    G = sp.csc_matrix((np.concatenate(g_vals), (np.concatenate(g_rows), np.concatenate(g_cols))), shape=(row, nv))
    h = np.concatenate(h)
    # equalities A x = b: bus  b + P - r = D + A ; energy  E_{k+1} - E_k + i dt = 0   (E in 100 kJ)
    a_rows = [k, k, k, n + k, n + k, n + k]
    a_cols = [iB, iP, iR, iE[1:], iE[:-1], iI]
    a_vals = [np.ones(n), np.ones(n), -np.ones(n), np.ones(n), -np.ones(n), np.full(n, dt)]
    A = sp.csc_matrix((np.concatenate(a_vals), (np.concatenate(a_rows), np.concatenate(a_cols))), shape=(2 * n, nv))
    beq = np.concatenate([(demand.p_trac_W + demand.p_aux_base_W) / s, np.zeros(n)])
    e0 = bat.soc_initial * cap_j / s
    lb = np.concatenate([np.zeros(n), np.zeros(n), np.full(n, b_lo / s), np.full(n, -np.inf), np.zeros(n),
                         np.full(n + 1, bat.soc_min * cap_j / s)])
    ub = np.concatenate([np.full(n, p_max / s), np.full(n, np.inf), np.full(n, b_hi / s), np.full(n, np.inf),
                         (vehicle.brakes.resistor_max_W + np.maximum(-demand.p_trac_W, 0.0)) / s,
                         np.full(n + 1, bat.soc_max * cap_j / s)])
    lb[iE[0]] = ub[iE[0]] = e0
    lb[iE[-1]] = e0 - soc_end_window * cap_j / s
    ub[iE[-1]] = e0 + soc_end_window * cap_j / s
    q = np.zeros(nv)
    q[iF] = dt / 1e3                                  # fuel in kg
    res = linprog(q, A_ub=G, b_ub=h, A_eq=A, b_eq=beq, bounds=np.column_stack([lb, ub]), method="highs")
    if res.status != 0:
        raise BoundError(HIGHS_STATUS.get(res.status, str(res.status)),
                         "the relaxation has no solution: no split can meet this duty's demand and terminal SOC "
                         f"even with every limit relaxed ({res.message})")
    x = res.x
    return Bound(lower_bound_kg=float(q @ x), status="optimal", solve_s=time.perf_counter() - t0,
                 p_gen_W=x[iP] * s, soc=x[iE] * s / cap_j)
