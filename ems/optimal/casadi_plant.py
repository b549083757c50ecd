"""The plant's source side as CasADi functions, for the optimisers (NLP, MPC).

Every function here is the simulator's own equations traced with ``sim.backend.on(fn, sim.xp_casadi)``;
nothing is re-written by hand. What the optimisers need over an interval of length ``dt``:

``genset(p_dc)``
    The generator set in steady state at a DC power request, as the simulator's engine controller runs it
    (``sim.plant`` step 5), i.e. ``sim.components.genset.steady_genset``: rectifier
    (``rectifier_ac_power_W``), operating-line speed (``optimal_speed_radps``, Fig. 12) clipped to the speed
    range, generator torque for that output (eqs. 29-31 inverted, ``torque_for_power_Nm``), engine fuel rate
    at that speed and torque (``fuel_rate_kgps``, the map of Fig. 10 with the Willans no-load line), engine
    mechanical power. Outputs ``(fuel [kg/s], omega [rad/s], torque [N m], p_mech [W], torque margin to
    eq. 2 [N m])``.

``battery(soc, p_batt)``
    One interval of the pack at a constant terminal power: current (eqs. 11-12 closed form), SOC after
    ``dt`` (``soc_after``), internal loss, and the SOC-dependent power limits (``power_limits_W``).
    Outputs ``(soc_next, current [A], loss [W], p_dis_max [W], p_ch_max [W])``.

``engine_aux(on, p_mech)``
    The part of the aux demand that depends on the engine (its cooling, ``aux_power_W`` with and without
    the engine: ``sim.components.aux.engine_aux_W``), which is the only aux term the split changes.

``fuel_convex(p_dc)``
    For gradient-based solvers: the lower convex envelope of the generator set's steady fuel curve
    (``genset`` evaluated with the numpy backend of the same equations on a fine grid of powers), as a
    smooth function (a sum of softplus ramps of width ``SMOOTH_W``, convex by construction). Along the
    operating line the fuel rate is the least over engine speeds of nearly affine curves, hence concave
    wherever the speed moves (below about 210 kW for the C15); a Newton method sees that negative curvature
    and stalls. Above the envelope's first contact point ``p_convex_W`` the envelope is the curve itself
    (to 0.05 % up to 97 % of the maximum power, the plans' ceiling; within 2 % in the steep last kW,
    ``tests/test_nlp.py``); below it the envelope is the chord from idle, i.e. time sharing between idle
    and ``p_convex_W`` within the interval. ``ems.optimal.nlp`` uses the envelope only where it is
    exact or as a relaxation, and reports fuel from ``genset`` itself.

``p_mech_line``
    The engine's mechanical power against the DC power as a straight line (least squares over the curve,
    within 1.5 kW of it): the engine-cooling aux term needs it, and its kinks would add curvature too.

All are scalar ``casadi.Function`` objects over SX; ``.map(N)`` evaluates them along a horizon.

``battery_rollout(vehicle, n)`` is the one function of a horizon rather than an interval: the battery's
SOC carried through ``n`` intervals of given lengths at given terminal powers (``mapaccum`` of the same
``current_A``/``soc_after``/``power_limits_W``), with, at every interval's start, the derivatives a QP
linearisation needs: ``d soc_next / d soc``, ``d soc_next / d P`` and ``d^2 soc_next / d P^2`` (CasADi's
algorithmic differentiation), and the power limits.
"""
from __future__ import annotations

from typing import NamedTuple

import casadi as ca
import numpy as np

from sim import xp_casadi
from sim.backend import on
from sim.components import aux as aux_eq
from sim.components import battery as bat_eq
from sim.components import genset as genset_eq

CHORD_TOL = 2e-4       # a chord of kept vertices stays within this share of the curve it replaces
SMOOTH_W = 1e3         # width of the softplus corners of the convex envelope [W]
ENVELOPE_STEP_W = 20e3  # spacing of the envelope's vertices [W]


class PlantFunctions(NamedTuple):
    genset: ca.Function
    battery: ca.Function
    engine_aux: ca.Function
    fuel_convex: ca.Function    # convex envelope of the steady fuel rate [kg/s] against DC power [W]
    p_convex_W: float           # from here up the envelope is the fuel curve itself
    p_mech_line: tuple          # (a [W], b [-]): p_mech ~ a + b p_dc
    p_max_W: float              # largest DC power of the generator set


def lower_convex_hull(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the vertices of the lower convex hull of the points (x, y), x increasing."""
    hull: list[int] = []
    for i in range(len(x)):
        while len(hull) >= 2:
            a, b = hull[-2], hull[-1]
            if (y[b] - y[a]) * (x[i] - x[a]) >= (y[i] - y[a]) * (x[b] - x[a]):
                hull.pop()
            else:
                break
        hull.append(i)
    return np.asarray(hull)


def _envelope(p_W, fuel):
    """Smooth convex envelope of ``fuel(p_W)``: affine start plus softplus ramps at the hull's vertices."""
    hull = lower_convex_hull(p_W, fuel)
    # keep a vertex every ENVELOPE_STEP_W (chords of a convex function stay convex, and above it by little),
    # and sooner where the chord from the last one kept would leave the curve by more than CHORD_TOL
    keep = [hull[0]]
    for n, i in enumerate(hull[1:-1], start=1):
        step = ENVELOPE_STEP_W if p_W[i] < p_W[-1] - 20e3 else ENVELOPE_STEP_W / 10  # steep near the top
        nxt = hull[n + 1]
        seg = slice(keep[-1], nxt + 1)
        chord = fuel[keep[-1]] + (fuel[nxt] - fuel[keep[-1]]) * (p_W[seg] - p_W[keep[-1]]) / (p_W[nxt] - p_W[keep[-1]])
        too_far = np.any(chord > fuel[seg] * (1.0 + CHORD_TOL))   # skipping i would leave the curve
        if p_W[i] - p_W[keep[-1]] >= step or keep[-1] == hull[0] or too_far:
            keep.append(i)
    keep.append(hull[-1])
    xv, yv = p_W[keep], fuel[keep]
    slopes = np.diff(yv) / np.diff(xv)
    x = ca.SX.sym("p_dc_W")
    expr = yv[0] + slopes[0] * x
    for j in range(1, len(slopes)):
        kink = slopes[j] - slopes[j - 1]
        if kink > 0.0:
            expr += kink * SMOOTH_W * ca.log1p(ca.exp((x - xv[j]) / SMOOTH_W))
    expr -= sum(max(slopes[j] - slopes[j - 1], 0.0) * SMOOTH_W * np.log1p(np.exp(-xv[j] / SMOOTH_W))
                for j in range(1, len(slopes)))  # the ramps' value at p = 0, so that envelope(0) = idle fuel
    contact = xv[1] if len(xv) > 1 else p_W[-1]
    return ca.Function("fuel_convex", [x], [expr], ["p_dc_W"], ["fuel_kgps"]), float(contact)


def battery_rollout(vehicle, n: int) -> ca.Function:
    """``(soc0, p_batt_W[n], dt_s[n]) -> (soc[n] after each interval, dF/dsoc[n], dF/dP[n] [1/W],
    d2F/dP2[n] [1/W^2], p_dis_max_W[n], p_ch_max_W[n])``, the derivatives and limits taken at each
    interval's start ``(soc_k, P_k)`` of the rollout; ``F`` is one interval of eqs. 11-12 (``soc_after``
    at the closed-form current)."""
    bat = vehicle.battery
    current = on(bat_eq.current_A, xp_casadi)
    soc_after = on(bat_eq.soc_after, xp_casadi)
    limits = on(bat_eq.power_limits_W, xp_casadi)
    soc, pb, dt = ca.SX.sym("soc"), ca.SX.sym("p_batt_W"), ca.SX.sym("dt_s")
    nxt = soc_after(soc, current(pb, soc, bat), dt, bat)
    d_soc, d_p = ca.gradient(nxt, soc), ca.gradient(nxt, pb)
    p_dis, p_ch = limits(soc, dt, bat)
    step = ca.Function("battery_step", [soc, pb, dt], [nxt, d_soc, d_p, ca.gradient(d_p, pb), p_dis, p_ch])
    return step.mapaccum("battery_rollout", n)


def plant_functions(vehicle, dt_s: float) -> PlantFunctions:
    """The CasADi functions of ``vehicle``'s source side for intervals of ``dt_s``."""
    eng, gen, bat, aux, mot = vehicle.engine, vehicle.generator, vehicle.battery, vehicle.aux, vehicle.motor
    p = ca.SX.sym("p_dc_W")
    genset = ca.Function("genset", [p], list(on(genset_eq.steady_genset, xp_casadi)(p, eng, gen)),
                         ["p_dc_W"], ["fuel_kgps", "omega_radps", "torque_Nm", "p_mech_W", "torque_margin_Nm"])

    current = on(bat_eq.current_A, xp_casadi)
    soc_after = on(bat_eq.soc_after, xp_casadi)
    limits = on(bat_eq.power_limits_W, xp_casadi)
    resistance = on(bat_eq.resistance_ohm, xp_casadi)
    soc = ca.SX.sym("soc")
    pb = ca.SX.sym("p_batt_W")
    i = current(pb, soc, bat)
    p_dis, p_ch = limits(soc, dt_s, bat)
    battery = ca.Function("battery", [soc, pb], [soc_after(soc, i, dt_s, bat), i, resistance(bat) * i * i, p_dis, p_ch],
                          ["soc", "p_batt_W"], ["soc_next", "current_A", "loss_W", "p_dis_max_W", "p_ch_max_W"])

    u = ca.SX.sym("on")
    pm = ca.SX.sym("p_mech_W")
    engine_aux = ca.Function("engine_aux", [u, pm], [on(aux_eq.engine_aux_W, xp_casadi)(u, pm, eng, mot, aux)],
                             ["on", "p_mech_W"], ["p_aux_engine_W"])
    p_max = genset_eq.max_dc_power_W(eng, gen)
    grid = np.linspace(0.0, p_max, 2001)
    fuel_g, _, _, pm_g, _ = (np.asarray(v).ravel() for v in genset.map(len(grid))(grid))
    fuel_convex, p_convex = _envelope(grid, fuel_g)
    line = tuple(np.polynomial.polynomial.polyfit(grid, pm_g, 1))
    return PlantFunctions(genset, battery, engine_aux, fuel_convex, p_convex, (float(line[0]), float(line[1])), p_max)
