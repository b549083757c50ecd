"""Reading engine case files (TOML) and their BSFC maps (CSV) into ``sim.cases.params.EngineParams``, with
the derived quantities: the fuel map scaled to the engine's rating with its idle row and zero-torque column,
the friction model, and the engine's optimal operating line (Fig. 12; ``sim.cases.vehicles`` computes it once
it knows the generator). The engine file's fields are declared once, below (``ENGINE``; ``sim.cases.schema``
reads it), like the vehicle file's in ``sim.cases.vehicles``; the checks between fields follow in ``load_engine``.
Every error names the file, the dotted field and the value; an engine's map file is named relative to the
engine file, and a missing one is an error of that field.

The BSFC map (``read_bsfc_map``): comment lines ``#``, a header ``rpm,maxtrq_Nm,<torques N m>``, one
row per speed with the full-load torque and the BSFC [g/kWh] at each torque, ``nan`` above the
full-load torque. Both axes increase strictly, the torques are positive (the zero-torque column is
made from the idle fuel) and the last one reaches every row's full-load torque. The model reads
every cell up to the full-load torque and the bilinear interpolation also the first cell above it, so
every cell at or below the row's full-load torque must be a number, and a row's numbers must run
without a hole (``nan``) from the first column to the row's last number; only the cells after that
may be ``nan`` (they are filled with the last number, which is what the model reads above the limit). A BSFC below ``3600 / LHV [MJ/kg]`` g/kWh would mean a brake efficiency above 1
and is rejected once the engine file gives the fuel's heating value. The map is scaled so that its
last row is the engine's rated speed, so ``max_speed_rpm`` may not exceed ``rated_speed_rpm``: the
model would read the map above its last row (no overspeed band is modelled).
"""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import NamedTuple

import numpy as np

from sim import xp_numpy
from sim.backend import on
from sim.cases.errors import CaseError
from sim.cases.params import EngineParams, GeneratorParams
from sim.cases.schema import (
    ABSENT,
    DEFAULTS,
    NAME,
    PATH,
    REQUIRED,
    Choice,
    Int,
    Num,
    Table,
    Text,
    at_least,
    at_most,
    below,
    csv_rows,
    parse_number,
    read_text,
    read_toml,
    referenced_file,
    show,
)
from sim.units import J_PER_KWH, RADPS_PER_RPM, S_PER_H

RPM = RADPS_PER_RPM


class _FrictionOnly(NamedTuple):
    """The friction fields of EngineParams, to evaluate eq. 3 before the engine object exists."""
    displacement_m3: float
    stroke_m: float
    fmep_const_Pa: float
    fmep_pmax_coeff: float
    fmep_cm_Pa_per_mps: float
    fmep_cm2_Pa_per_mps2: float
    peak_pressure_Pa: float


# Ranges (see sim.cases.vehicles): reciprocating diesel and gas engines of rail vehicles, from a 50 kW
# auxiliary set to a 6 MW medium-speed engine. A speed below 100 rpm or above 10 000 rpm, a bore or stroke
# in m instead of mm, a fuel rate in l/s or a friction in Pa instead of bar are refused here.
ENGINE_RPM = "[100, 10000]"    # rpm: medium-speed engines idle at 300-400 rpm, high-speed ones rate at 1500-2300
ENGINE_MM = "[30, 1000]"       # mm: bore and stroke of engines from a small diesel to a two-stroke marine one
ENGINE = Table("", [
    Text("name", nonempty=True, kind=NAME),
    Text("source", default=""),
    Num("rated_power_kW", "kW", "[10, 10000]"),
    # "capped_at_rated_power": eq. 2's torque at most rated power / speed; "map": the scaled map's curve alone
    # (the earlier model, where a scaled curve with a power bulge exceeds the rating)
    Choice("full_load", ("capped_at_rated_power", "map"), default="capped_at_rated_power"),
    Num("rated_speed_rpm", "rpm", ENGINE_RPM),
    Num("idle_speed_rpm", "rpm", ENGINE_RPM),
    Num("max_speed_rpm", "rpm", ENGINE_RPM),
    Num("bore_mm", "mm", ENGINE_MM),
    Num("stroke_mm", "mm", ENGINE_MM),
    Int("cylinders", "[1, 24]"),  # the largest rail and marine engines have 20
    Num("boost_factor", "", "[1, 6]", why="peak pressure over the naturally aspirated one: 1 without a turbocharger"),
    Num("inertia_kgm2", "kg m2", "(0, 1000]"),
    Num("idle_fuel_lph", "l/h", "(0, 200]", why="engines idle on 1-40 l/h; the fuel map bounds it too"),
    Num("mass_kg", "kg", "(0, 100000]", default=ABSENT),  # optional: dry + fill; ems.studies.sweep derives the loco's mass
    Num("fuel_density_kg_per_l", "kg/l", "[0.6, 1.1]", default=0.835,
        why="liquid fuels lie in it (diesel 0.82-0.845); 835 would be kg/m3"),
    Num("fuel_lhv_MJ_per_kg", "MJ/kg", "[15, 50]", default=42.7,
        why="liquid fuels lie in it (methanol 20, diesel 42.7); 42700 would be kJ/kg"),
    Table("friction", [  # Chen-Flynn: fmep 0.5-3 bar in all; each term within a few times the usual
        Num("fmep_const_bar", "bar", "[0, 10]", default=0.25),
        Num("fmep_per_peak_pressure", "", "[0, 0.1]", default=0.005),
        Num("fmep_per_piston_speed_bar_s_per_m", "bar s/m", "[0, 2]", default=0.09),
        Num("fmep_per_piston_speed2_bar_s2_per_m2", "bar s2/m2", "[0, 0.1]", default=0.0009),
        Num("peak_pressure_naturally_aspirated_bar", "bar", "[10, 300]", default=70.0),
    ], default=DEFAULTS),
    Table("fuel_map", [
        Text("file", nonempty=True, kind=PATH),
        Text("source", default=""),
        # the fuel between zero torque and the map's first column (``build_fuel_map``): "willans" the Willans
        # line fitted at each speed to the map's low-load columns; "friction_scaled" the idle fuel scaled by
        # the friction power (the earlier model)
        Choice("low_load", ("willans", "friction_scaled"), default="willans"),
        Num("willans_max_load", "", "(0, 1]", default=0.5,
            why="the share of each speed's full-load torque up to which the map's columns are fitted"),
    ], default=REQUIRED),
])


# ---- the BSFC map ---------------------------------------------------------------------------------

def read_bsfc_map(path, *, lhv_MJ_per_kg=None):
    """The BSFC map CSV (format and checks: the module docstring). Returns (rpm [n], maxtrq [n],
    torque [m], bsfc [n, m]). With ``lhv_MJ_per_kg`` a BSFC implying a brake efficiency above 1 is an
    error too."""
    path = Path(path)
    rows = _map_records(path)
    n0, header = rows[0]
    torque = _torque_axis(path, n0, header)
    if len(rows) < 3:
        raise CaseError(path, "rows", f"need at least 2 speed rows for the interpolation, got {len(rows) - 1}")
    rpm, maxtrq, bsfc = [], [], []
    min_bsfc = None if lhv_MJ_per_kg is None else J_PER_KWH / 1e3 / lhv_MJ_per_kg
    for n, row in rows[1:]:
        r, mt, b = _map_row(path, n, row, header, torque, rpm[-1] if rpm else None)
        _check_row_bsfc(path, n, row, header, torque, mt, b, min_bsfc, lhv_MJ_per_kg)
        rpm.append(r)
        maxtrq.append(mt)
        bsfc.append(b)
    return np.array(rpm), np.array(maxtrq), torque, np.array(bsfc)


def _map_records(path):
    """(line number, stripped cells) of every record of the map that is not a comment, the header first."""
    text = read_text(path)
    lines = [(n, line) for n, line in enumerate(text.splitlines(), start=1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise CaseError(path, "file", "has only comments: no header rpm,maxtrq_Nm,<torques>")
    rows = []
    for n, line in lines:
        for _, cells in csv_rows(path, line, first_line=n):
            rows.append((n, [c.strip() for c in cells]))
    return rows


def _torque_axis(path, n0, header):
    """The header's torques [N m]: finite, positive, strictly increasing."""
    if header[:2] != ["rpm", "maxtrq_Nm"] or len(header) < 4:
        # a map path may name any file, and an error must not print its contents: the first two fields are
        # echoed only where they look like column names (a misspelt header), never another kind of line
        names = header[:2]
        if all(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]{0,31}", h) for h in names):
            got = f"got {','.join(names)}{',...' if len(header) > 2 else ''}"
        else:
            got = f"got a line of {len(header)} comma-separated fields that is not one"
        raise CaseError(path, f"line {n0}", f"the header must be rpm,maxtrq_Nm,<at least 2 torques [N m]>, {got}")
    torque = []
    for i, h in enumerate(header[2:], start=3):
        try:
            t = parse_number(h)
        except ValueError:
            raise CaseError(path, f"line {n0}.field {i}", "must be a torque [N m], got a non-number") from None
        where = f"line {n0}.torque {h!r}"
        if not (math.isfinite(t) and t > 0):
            raise CaseError(path, where, "must be a finite torque > 0 N m (the zero-torque column is made "
                                         f"from the idle fuel), got {h!r}")
        if torque and not t > torque[-1]:
            raise CaseError(path, where, f"the torque axis must increase strictly, got {h!r} after {torque[-1]:g}")
        torque.append(t)
    return np.array(torque)


def _cell_names(header):
    return ["rpm", "maxtrq_Nm"] + [f"bsfc[{h} Nm]" for h in header[2:]]


def _map_row(path, n, row, header, torque, rpm_before):
    """One speed row of the map, line ``n``: (rpm, full-load torque [N m], BSFC [g/kWh] per torque), its
    speed above ``rpm_before`` (the row before's; None for the first) and its full-load torque on the map."""
    if len(row) != len(header):
        raise CaseError(path, f"line {n}", f"has {len(row)} values, the header has {len(header)}")
    vals = []
    for name, cell in zip(_cell_names(header), row):
        try:
            vals.append(parse_number(cell))
        except ValueError:
            raise CaseError(path, f"line {n}.{name}", f"is not a number: {cell!r}") from None
    r, mt, b = vals[0], vals[1], np.array(vals[2:])
    if not (math.isfinite(r) and r > 0):
        raise CaseError(path, f"line {n}.rpm", f"must be a finite speed > 0 rpm, got {row[0]!r}")
    if rpm_before is not None and not r > rpm_before:
        raise CaseError(path, f"line {n}.rpm", f"the speed axis must increase strictly, got {row[0]!r} "
                                               f"after {rpm_before:g}")
    if not (math.isfinite(mt) and mt > 0):
        raise CaseError(path, f"line {n}.maxtrq_Nm", f"must be a finite torque > 0 N m, got {row[1]!r}")
    if mt > torque[-1] + 1e-9:  # 1e-9: the same rounding allowance as the full-load test below
        raise CaseError(path, f"line {n}.maxtrq_Nm", f"must not exceed the map's last torque column "
                                                     f"({torque[-1]:g} N m): the model reads the map up to "
                                                     f"the full-load torque, got {row[1]!r}")
    return r, mt, b


def _check_row_bsfc(path, n, row, header, torque, mt, b, min_bsfc, lhv_MJ_per_kg):
    """A row's BSFC cells: no hole up to its last number, a number at every torque up to the full-load one,
    positive, and (with ``min_bsfc``) no brake efficiency above 1."""
    names = _cell_names(header)
    finite = np.isfinite(b)
    last = int(np.nonzero(finite)[0][-1]) if finite.any() else -1
    holes = np.nonzero(~finite[:max(last, 0) + 1])[0]
    if len(holes):
        j = int(holes[0])
        raise CaseError(path, f"line {n}.{names[2 + j]}",
                        f"is a hole: the model reads every cell up to the full-load torque ({row[1]} N m) and "
                        f"the one above it; only cells after the row's last number may be nan, got {row[2 + j]!r}")
    missing = np.nonzero((torque <= mt + 1e-9) & ~finite)[0]  # 1e-9: a column at the full-load torque
    if len(missing):
        j = int(missing[0])
        raise CaseError(path, f"line {n}.{names[2 + j]}", f"is at or below the full-load torque ({row[1]} N m), "
                                                          f"where the model reads it, got {row[2 + j]!r}")
    for j in np.nonzero(b <= 0)[0]:
        raise CaseError(path, f"line {n}.{names[2 + j]}", f"must be a BSFC > 0 g/kWh, got {row[2 + j]!r}")
    if min_bsfc is not None:
        for j in np.nonzero(b < min_bsfc)[0]:
            raise CaseError(path, f"line {n}.{names[2 + j]}",
                            f"must be >= {min_bsfc:.1f} g/kWh (3600 / {lhv_MJ_per_kg:g} MJ/kg, a brake efficiency "
                            f"of 1 with the engine's fuel_lhv_MJ_per_kg), got {row[2 + j]!r}")


# ---- the fuel map and the operating line ------------------------------------------------------------

class WillansFit(NamedTuple):
    """The Willans lines of a fuel map, one per speed row: ``fuel = a + b P`` (``P`` brake power) fitted by
    least squares to the row's columns up to a share of its full-load torque."""
    intercept_kgps: np.ndarray    # a per row, the no-load fuel of the fit (before the idle anchoring)
    slope_kg_per_J: np.ndarray    # b per row (1 / (b LHV) is the marginal efficiency)
    columns: np.ndarray           # how many of the map's columns each row's fit used
    residual_rel: float           # the largest |fit - map| / map over the fitted cells
    idle_fit_kgps: float          # the fit's no-load fuel at idle speed (interpolated between rows)
    anchor: float                 # the case file's idle fuel over ``idle_fit_kgps``


def willans_fit(omega, trq, mt, rate, *, max_load, idle_w, idle_fuel_kgps) -> WillansFit:
    """Willans lines of the fuel-rate table ``rate`` [kg/s] (rows: speeds ``omega`` [rad/s] with full-load
    torques ``mt``; columns: torques ``trq`` > 0), each fitted to the row's columns at or below ``max_load``
    times its full-load torque (at least its first two)."""
    a, b, k, worst = np.empty(len(omega)), np.empty(len(omega)), np.empty(len(omega), dtype=int), 0.0
    for i, w in enumerate(omega):
        cols = max(int(np.sum(trq <= max_load * mt[i] + 1e-9)), 2)
        p = trq[:cols] * w
        b[i], a[i] = np.polyfit(p, rate[i, :cols], 1)
        k[i] = cols
        worst = max(worst, float(np.max(np.abs(a[i] + b[i] * p - rate[i, :cols]) / rate[i, :cols])))
    idle_fit = float(np.interp(idle_w, omega, a))
    return WillansFit(a, b, k, worst, idle_fit, idle_fuel_kgps / idle_fit if idle_fit > 0.0 else math.inf)


def build_fuel_map(rpm, maxtrq, torque, bsfc, *, speed_scale, torque_scale, idle_rpm, idle_fuel_kgps,
                   friction_power_W, low_load="willans", willans_max_load=0.5):
    """Fuel-rate table [kg/s] on (speed [rad/s], torque [N m]) from a BSFC map scaled in speed and torque.
    Returns ``(omega, torque axis with 0 first, table, full-load speeds, full-load torques, WillansFit or
    None)``.

    * BSFC shape kept; torques and speeds multiplied by the scales (a rating of another power/speed);
    * cells above the full-load torque are filled with the BSFC of the last valid cell of the row
      (the engine never runs there: the torque limit comes first; the fill only keeps the bilinear
      interpolation at the limit free of holes);
    * a row at idle speed if the map starts above it: the lowest row's BSFC held (fuel rate in
      proportion to speed);
    * a zero-torque column, the no-load fuel, which with the first column sets the fuel at low load (the
      table is bilinear: linear in torque, hence in brake power, between them at each speed):

      ``low_load = "willans"``: the Willans line (fuel rate linear in brake power at each speed; Heywood,
      Internal Combustion Engine Fundamentals, McGraw-Hill 1988, sec. 2.4) fitted by least squares at each
      speed row to the map's own columns up to ``willans_max_load`` of the row's full-load torque
      (``willans_fit``; the paper's ten manufacturer points of the 3508 are not in its text). Its intercept
      is the no-load fuel at that speed; one factor for all speeds (``WillansFit.anchor``) makes it the
      engine file's idle fuel at idle speed, so the fit sets the no-load fuel's shape over speed and the
      slope at low load, the file's idle figure its level. The segment from the intercept to the first
      column is the fitted line within the fit's residual (and the anchoring's shift at zero load).

      ``low_load = "friction_scaled"`` (the earlier model): the idle fuel scaled in proportion
      to the friction power ``friction_power_W(omega)`` (Willans' reading of the intercept as the fuel that
      overcomes friction, with the friction model's speed dependence), kept below 90 % of the first column.
    """
    speed = rpm * speed_scale
    trq = torque * torque_scale
    mt = maxtrq * torque_scale
    b = bsfc.copy()
    for i in range(b.shape[0]):
        valid = np.where(np.isfinite(b[i]))[0]
        b[i, valid[-1] + 1:] = b[i, valid[-1]]
    if idle_rpm < speed[0] - 1e-9:
        speed = np.concatenate([[idle_rpm], speed])
        b = np.vstack([b[0], b])
        mt = np.concatenate([[mt[0]], mt])
    omega = speed * RPM
    rate = b * 1e-3 / J_PER_KWH * trq[None, :] * omega[:, None]  # g/kWh * W -> kg/s
    fit = None
    if low_load == "willans":
        fit = willans_fit(omega, trq, mt, rate, max_load=willans_max_load, idle_w=idle_rpm * RPM,
                          idle_fuel_kgps=idle_fuel_kgps)
        zero = fit.anchor * fit.intercept_kgps
    else:
        pf = friction_power_W(omega)
        zero = idle_fuel_kgps * pf / np.interp(idle_rpm * RPM, omega, pf)
        zero = np.minimum(zero, 0.9 * rate[:, 0])
    table = np.hstack([zero[:, None], rate])
    return omega, np.concatenate([[0.0], trq]), table, omega.copy(), mt, fit


def operating_line(eng: EngineParams, gen: GeneratorParams, n_power=200, n_speed=300):
    """Fig. 12: for each generator electric output, the engine speed of least fuel flow [rad/s], found on
    the fuel map through the generator's inverted map (the generator set at each speed of a grid,
    ``sim.components.genset.genset_at_speed``); made non-decreasing in power so that a ramped power demand
    gives a monotone speed demand. Evaluated with the numpy backend of the same equations."""
    from sim.components import engine as eng_eq
    from sim.components import generator as gen_eq
    from sim.components import genset as genset_eq
    at_speed = on(genset_eq.genset_at_speed, xp_numpy)
    maxtrq = on(eng_eq.max_torque_Nm, xp_numpy)
    gen_power = on(gen_eq.electric_power_W, xp_numpy)
    w = np.linspace(eng.idle_speed_radps, eng.max_speed_radps, n_speed)
    p_max = float(np.max(gen_power(w, maxtrq(w, eng), gen)))
    powers = np.linspace(0.0, p_max, n_power)
    speeds = np.empty(n_power)
    for k, p_el in enumerate(powers):
        fuel, m, m_max = at_speed(w, np.full_like(w, p_el), eng, gen)
        feasible = (m <= m_max + 1e-9) & np.isclose(gen_power(w, m, gen), p_el, rtol=1e-9, atol=1e-3)
        if not np.any(feasible):
            speeds[k] = eng.max_speed_radps
            continue
        rate = np.where(feasible, fuel, np.inf)
        speeds[k] = w[int(np.argmin(rate))]
    return powers, np.maximum.accumulate(speeds)


def _check_idle_fuel(path, e, omega, trq, table, idle_w, idle_fuel_kgps, fit):
    """The idle fuel must be what the model uses, and the fuel must rise with torque from the no-load column.
    ``friction_scaled``: ``build_fuel_map`` keeps the no-load fuel below 90 % of the map's fuel at its first
    torque column, and an idle fuel above that would be cut without a word. ``willans``: the fit's intercept
    must be positive at every speed (a line through the low-load points that meets zero power below zero fuel
    is no Willans line) and the anchored no-load fuel below the first column."""
    first_lph = float(np.interp(idle_w, omega, table[:, 1])) / (e["fuel_density_kg_per_l"] / S_PER_H)
    if fit is not None:
        if not np.all(fit.intercept_kgps > 0.0):
            i = int(np.argmin(fit.intercept_kgps))
            raise CaseError(path, "fuel_map.low_load", f"\"willans\": the line fitted to the map's low-load columns "
                                                       f"at {omega[i] / RPM:.0f} rpm meets zero power at "
                                                       f"{fit.intercept_kgps[i] * 3600:.2f} kg/h: no Willans line")
        if not np.all(table[:, 0] < table[:, 1]):
            raise CaseError(path, "idle_fuel_lph", f"with fuel_map.low_load = \"willans\" the no-load fuel (the fit "
                                                   f"scaled to the idle fuel) must stay below the map's first torque "
                                                   f"column at every speed (at idle {trq[1]:.0f} N m: {first_lph:.2f} "
                                                   f"l/h), got {show(e['idle_fuel_lph'])}")
        return
    at_idle = float(np.interp(idle_w, omega, table[:, 0]))
    if at_idle < idle_fuel_kgps * (1.0 - 1e-9):
        raise CaseError(path, "idle_fuel_lph", f"must be below 90 % of the fuel map's fuel at idle speed and its first "
                                               f"torque column ({trq[1]:.0f} N m: {first_lph:.2f} l/h), which the "
                                               f"no-load fuel is kept under, got {show(e['idle_fuel_lph'])}")


# ---- the engine file ----------------------------------------------------------------------------------

def load_engine(path, *, inertia_extra_kgm2=0.0, ramp_up_Wps, ramp_down_Wps):
    """An engine file (schema ``ENGINE``) and its BSFC map. Returns (name, EngineParams); the operating
    line is left to ``load_vehicle`` (it needs the generator)."""
    path = Path(path)
    e = ENGINE.read(path, "", read_toml(path))
    name = e["name"]
    rated_W = e["rated_power_kW"] * 1e3
    rated_w = e["rated_speed_rpm"] * RPM
    idle_w = e["idle_speed_rpm"] * RPM
    max_w = e["max_speed_rpm"] * RPM
    below(path, "idle_speed_rpm", e["idle_speed_rpm"], "rated_speed_rpm", e["rated_speed_rpm"])
    at_least(path, "max_speed_rpm", e["max_speed_rpm"], "rated_speed_rpm", e["rated_speed_rpm"])
    at_most(path, "max_speed_rpm", e["max_speed_rpm"], "rated_speed_rpm", e["rated_speed_rpm"],
             ": the fuel map is scaled to end at the rated speed and the model would read above it")
    bore = e["bore_mm"] * 1e-3
    stroke = e["stroke_mm"] * 1e-3
    cyl = float(e["cylinders"])
    boost = e["boost_factor"]
    inertia = e["inertia_kgm2"]
    idle_fuel = e["idle_fuel_lph"]
    density = e["fuel_density_kg_per_l"] * 1000.0
    lhv = e["fuel_lhv_MJ_per_kg"] * 1e6
    fr = e["friction"]
    c0 = fr["fmep_const_bar"] * 1e5
    c1 = fr["fmep_per_peak_pressure"]
    c2 = fr["fmep_per_piston_speed_bar_s_per_m"] * 1e5
    c3 = fr["fmep_per_piston_speed2_bar_s2_per_m2"] * 1e5
    pmax_na = fr["peak_pressure_naturally_aspirated_bar"] * 1e5
    map_file = referenced_file(path, "fuel_map.file", e["fuel_map"]["file"])
    rpm, maxtrq, torque, bsfc = read_bsfc_map(map_file, lhv_MJ_per_kg=e["fuel_lhv_MJ_per_kg"])
    speed_scale = (rated_w / RPM) / rpm[-1]
    torque_scale = rated_W / (maxtrq[-1] * rated_w)
    displacement = cyl * math.pi / 4.0 * bore * bore * stroke
    friction = dict(displacement_m3=displacement, stroke_m=stroke, fmep_const_Pa=c0, fmep_pmax_coeff=c1,
                    fmep_cm_Pa_per_mps=c2, fmep_cm2_Pa_per_mps2=c3, peak_pressure_Pa=boost * pmax_na)

    def friction_power_W(w):
        from sim.components import engine as eng_eq
        return on(eng_eq.friction_torque_Nm, xp_numpy)(w, _FrictionOnly(**friction)) * w

    idle_friction_W = float(friction_power_W(np.array([idle_w]))[0])
    if not idle_friction_W > 0.0:
        raise CaseError(path, "friction", f"gives no friction at idle speed ({idle_friction_W:g} W): the no-load fuel "
                                          f"is made in proportion to the friction power; got every term 0")
    idle_fuel_kgps = idle_fuel * density / 1000.0 / S_PER_H
    fm = e["fuel_map"]
    omega, trq, table, mt_w, mt, fit = build_fuel_map(
        rpm, maxtrq, torque, bsfc, speed_scale=speed_scale, torque_scale=torque_scale, idle_rpm=idle_w / RPM,
        idle_fuel_kgps=idle_fuel_kgps, friction_power_W=friction_power_W, low_load=fm["low_load"],
        willans_max_load=fm["willans_max_load"])
    _check_idle_fuel(path, e, omega, trq, table, idle_w, idle_fuel_kgps, fit)
    return name, EngineParams(
        rated_power_W=rated_W, rated_speed_radps=rated_w, idle_speed_radps=idle_w, max_speed_radps=max_w,
        inertia_kgm2=inertia + inertia_extra_kgm2, maxtrq_speed_radps=mt_w, maxtrq_Nm=mt,
        full_load_power_cap_W=rated_W if e["full_load"] == "capped_at_rated_power" else math.inf,
        displacement_m3=displacement, stroke_m=stroke, fmep_const_Pa=c0, fmep_pmax_coeff=c1,
        fmep_cm_Pa_per_mps=c2, fmep_cm2_Pa_per_mps2=c3, peak_pressure_Pa=boost * pmax_na,
        fuel_speed_radps=omega, fuel_torque_Nm=trq, fuel_rate_kgps=table,
        oline_power_W=np.array([0.0, 1.0]), oline_speed_radps=np.array([idle_w, idle_w]),
        ramp_up_Wps=ramp_up_Wps, ramp_down_Wps=ramp_down_Wps, fuel_lhv_Jpkg=lhv, fuel_density_kgpm3=density)

