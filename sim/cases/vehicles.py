"""Reading vehicle and engine case files (TOML) and the BSFC map (CSV) into ``sim.cases.params`` objects, with
the derived quantities: nominal losses of the electric machines (eqs. 20-22, 26-28), the scaled fuel map
with its idle column, the friction model, and the engine's optimal operating line (Fig. 12).

Every value in a case file carries its source in a comment beside it; this module only converts units
(keys end in their unit: ``_kW``, ``_rpm``, ``_t``, ``_kmh`` ...) and checks them. The files' fields are
declared once, below (``VEHICLE``, ``ENGINE``: key, unit, range, default; ``sim.cases.schema`` reads them):
unknown keys are errors, so a typo cannot pass silently, and so are wrong types (a number as a string,
a float where a count is asked). The checks between fields follow the declarations in the loaders.
Every error names the file, the dotted field and the value; a vehicle's engine file and an engine's
map file are named relative to the file that names them, and a missing one is an error of that field.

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
from pathlib import Path
from typing import NamedTuple

import numpy as np

from sim import xp_numpy
from sim.backend import on
from sim.cases.duties import WAGON_TYPES
from sim.cases.errors import CaseError
from sim.cases.params import (
    AuxParams,
    BatteryParams,
    BrakeParams,
    EngineParams,
    GeneratorParams,
    LocoParams,
    MotorParams,
    Vehicle,
    WagonTypes,
)
from sim.cases.schema import (
    ABSENT,
    DEFAULTS,
    EFFICIENCY,
    FRACTION,
    NONNEGATIVE,
    POSITIVE,
    Int,
    Num,
    Numbers,
    Table,
    Text,
    csv_rows,
    parse_number,
    read_text,
    read_toml,
    referenced_file,
    show,
)
from sim.units import J_PER_KWH, J_PER_WH, KMH_PER_MPS, S_PER_H

RPM = math.pi / 30.0


class _FrictionOnly(NamedTuple):
    """The friction fields of EngineParams, to evaluate eq. 3 before the engine object exists."""
    displacement_m3: float
    stroke_m: float
    fmep_const_Pa: float
    fmep_pmax_coeff: float
    fmep_cm_Pa_per_mps: float
    fmep_cm2_Pa_per_mps2: float
    peak_pressure_Pa: float
KMH = 1.0 / KMH_PER_MPS

# wagon resistance (N/kN, V in km/h; cases/SOURCES.md#wagons: Czech formulas) and rotating-mass coefficients
# (Table III: passenger coach 1.05-1.06, freight car 1.04-1.12; the middle of each range)
WAGON_RESISTANCE = {"P4": (1.35, 0.0008, 0.00033), "T4": (1.3, 0.0, 0.00033), "T2": (1.7, 0.0033, 0.00018),
                    "U4": (2.0, 0.0, 0.0008), "U2": (2.0, 0.0, 0.00125)}
WAGON_XI = {"P4": 1.055, "T4": 1.08, "T2": 1.08, "U4": 1.08, "U2": 1.08}


# ---- the schema: every field of the engine and vehicle files ------------------------------------------

ENGINE = Table("", [
    Text("name", nonempty=True),
    Text("source", default=""),
    Num("rated_power_kW", "kW", POSITIVE),
    Num("rated_speed_rpm", "rpm", POSITIVE),
    Num("idle_speed_rpm", "rpm", POSITIVE),
    Num("max_speed_rpm", "rpm", POSITIVE),
    Num("bore_mm", "mm", POSITIVE),
    Num("stroke_mm", "mm", POSITIVE),
    Int("cylinders"),
    Num("boost_factor", "", "[1, inf)", why="peak pressure over the naturally aspirated one: 1 without a turbocharger"),
    Num("inertia_kgm2", "kg m2", POSITIVE),
    Num("idle_fuel_lph", "l/h", POSITIVE),
    Num("mass_kg", "kg", POSITIVE, default=ABSENT),  # optional: dry + fill; ems.studies.sweep derives the loco's mass
    Num("fuel_density_kg_per_l", "kg/l", "[0.6, 1.1]", default=0.835,
        why="liquid fuels lie in it (diesel 0.82-0.845); 835 would be kg/m3"),
    Num("fuel_lhv_MJ_per_kg", "MJ/kg", "[15, 50]", default=42.7,
        why="liquid fuels lie in it (methanol 20, diesel 42.7); 42700 would be kJ/kg"),
    Table("friction", [
        Num("fmep_const_bar", "bar", NONNEGATIVE, default=0.25),
        Num("fmep_per_peak_pressure", "", NONNEGATIVE, default=0.005),
        Num("fmep_per_piston_speed_bar_s_per_m", "bar s/m", NONNEGATIVE, default=0.09),
        Num("fmep_per_piston_speed2_bar_s2_per_m2", "bar s2/m2", NONNEGATIVE, default=0.0009),
        Num("peak_pressure_naturally_aspirated_bar", "bar", POSITIVE, default=70.0),
    ], default=DEFAULTS),
    Table("fuel_map", [Text("file", nonempty=True), Text("source", default="")]),
])

VEHICLE = Table("", [
    Text("name", nonempty=True),
    Text("description", default=""),
    Text("source", default=""),
    Table("dc_bus", [Num("nominal_V", "V", POSITIVE)]),
    Table("locomotive", [
        Num("mass_t", "t", POSITIVE),
        Num("adhesion_mass_t", "t", POSITIVE),
        Num("rotating_mass_coeff", "", "[1, inf)", why="the rotating parts add to the mass"),
        Numbers("resistance_N_per_kN", "N/kN", NONNEGATIVE, length=3),
        Num("max_speed_kmh", "km/h", POSITIVE),
        Num("max_acceleration_mps2", "m/s2", POSITIVE),
        Num("service_deceleration_mps2", "m/s2", POSITIVE),
        Num("coast_band_kmh", "km/h", NONNEGATIVE),
    ]),
    Table("engine", [
        Text("file", nonempty=True),
        Num("ramp_up_kW_per_s", "kW/s", POSITIVE),
        Num("ramp_down_kW_per_s", "kW/s", POSITIVE),
    ]),
    Table("generator", [
        Num("rated_voltage_V", "V", POSITIVE),
        Num("rated_current_A", "A", POSITIVE),
        Num("power_factor", "", EFFICIENCY),
        Num("rated_efficiency", "", EFFICIENCY),
        Num("rated_speed_rpm", "rpm", POSITIVE),
        Num("joule_share", "", EFFICIENCY, default=0.5),
        Num("inertia_kgm2", "kg m2", NONNEGATIVE),
        Num("rectifier_efficiency", "", EFFICIENCY),
    ]),
    Table("traction_motor", [
        Int("count"),
        Num("rated_power_kW", "kW", POSITIVE),
        Num("rated_speed_rpm", "rpm", POSITIVE),
        Num("rated_voltage_V", "V", POSITIVE),
        Num("rated_current_A", "A", POSITIVE),
        Num("power_factor", "", EFFICIENCY),
        Num("joule_share", "", EFFICIENCY, default=0.6),
        Num("voltage_per_dc_V", "V/V", POSITIVE),
        Num("max_torque_Nm", "N m", POSITIVE),
        Num("max_power_kW", "kW", POSITIVE),
        Num("converter_efficiency", "", EFFICIENCY),
        Num("gear_ratio", "", POSITIVE),
        Num("gear_efficiency", "", EFFICIENCY),
        Num("wheel_diameter_m", "m", POSITIVE),
    ]),
    Table("battery", [
        Int("cells_in_series"),
        Int("strings_in_parallel"),
        Num("cell_capacity_Ah", "Ah", POSITIVE),
        Num("cell_nominal_V", "V", POSITIVE),
        Num("cell_mass_kg", "kg", POSITIVE, default=ABSENT),        # optional, both: ems.studies.sweep derives the
        Num("pack_mass_factor", "", "[1, inf)", default=ABSENT,     # pack's mass from the cells' (times this)
            why="a pack weighs at least its cells"),
        Num("cell_resistance_mohm", "mOhm", POSITIVE),
        Num("max_discharge_C", "1/h", POSITIVE),
        Num("max_charge_C", "1/h", POSITIVE),
        Num("cell_min_V", "V", POSITIVE),
        Num("cell_max_V", "V", POSITIVE),
        Num("soc_min", "", FRACTION),
        Num("soc_max", "", FRACTION),
        Num("soc_derate_discharge", "", FRACTION),
        Num("soc_derate_charge", "", FRACTION),
        Num("soc_initial", "", FRACTION),
        Numbers("ocv_soc", "", FRACTION, increasing=True),
        Numbers("ocv_cell_V", "V", POSITIVE, nondecreasing=True),
    ], default=ABSENT),
    Table("auxiliaries", [
        Num("grid24_kW", "kW", NONNEGATIVE),
        Num("traction_blowers_min_kW", "kW", NONNEGATIVE),
        Num("traction_blowers_max_kW", "kW", NONNEGATIVE),
        Num("engine_cooling_min_kW", "kW", NONNEGATIVE),
        Num("engine_cooling_max_kW", "kW", NONNEGATIVE),
        Num("compressor_kW", "kW", NONNEGATIVE),
        Num("compressor_free_air_m3_per_min", "m3/min", NONNEGATIVE),
        Num("main_reservoir_m3", "m3", POSITIVE),
        Num("compressor_on_bar", "bar", POSITIVE),
        Num("compressor_off_bar", "bar", POSITIVE),
        Num("leakage_m3_per_min_per_vehicle", "m3/min", NONNEGATIVE),
        Num("brake_air_m3_per_MJ", "m3/MJ", NONNEGATIVE),
    ]),
    Table("brakes", [
        Num("resistor_max_kW", "kW", NONNEGATIVE),
        Num("regen_min_speed_kmh", "km/h", NONNEGATIVE),
    ]),
])


def _below(path, field, value, other_field, other_value, why=""):
    """Cross-field check ``value < other_value``."""
    if not value < other_value:
        raise CaseError(path, field, f"must be below {other_field} ({other_value:g}){why}, got {show(value)}")


def _at_most(path, field, value, other_field, other_value, why=""):
    if not value <= other_value:
        raise CaseError(path, field, f"must not exceed {other_field} ({other_value:g}){why}, got {show(value)}")


def _at_least(path, field, value, other_field, other_value, why=""):
    if not value >= other_value:
        raise CaseError(path, field, f"must not be below {other_field} ({other_value:g}){why}, got {show(value)}")


# ---- engine ---------------------------------------------------------------------------------------

def read_bsfc_map(path, *, lhv_MJ_per_kg=None):
    """The BSFC map CSV (format and checks: the module docstring). Returns (rpm [n], maxtrq [n],
    torque [m], bsfc [n, m]). With ``lhv_MJ_per_kg`` a BSFC implying a brake efficiency above 1 is an
    error too."""
    path = Path(path)
    text = read_text(path)
    lines = [(n, line) for n, line in enumerate(text.splitlines(), start=1)
             if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise CaseError(path, "file", "has only comments: no header rpm,maxtrq_Nm,<torques>")
    rows = []
    for n, line in lines:
        for _, cells in csv_rows(path, line, first_line=n):
            rows.append((n, [c.strip() for c in cells]))
    n0, header = rows[0]
    if header[:2] != ["rpm", "maxtrq_Nm"] or len(header) < 4:
        raise CaseError(path, f"line {n0}", "the header must be rpm,maxtrq_Nm,<at least 2 torques [N m]>, "
                                            f"got {show(','.join(header))}")
    torque = []
    for h in header[2:]:
        where = f"line {n0}.torque {h!r}"
        try:
            t = parse_number(h)
        except ValueError:
            raise CaseError(path, where, f"must be a torque [N m], got {h!r}") from None
        if not (math.isfinite(t) and t > 0):
            raise CaseError(path, where, "must be a finite torque > 0 N m (the zero-torque column is made "
                                         f"from the idle fuel), got {h!r}")
        if torque and not t > torque[-1]:
            raise CaseError(path, where, f"the torque axis must increase strictly, got {h!r} after {torque[-1]:g}")
        torque.append(t)
    torque = np.array(torque)
    if len(rows) < 3:
        raise CaseError(path, "rows", f"need at least 2 speed rows for the interpolation, got {len(rows) - 1}")
    rpm, maxtrq, bsfc = [], [], []
    min_bsfc = None if lhv_MJ_per_kg is None else J_PER_KWH / 1e3 / lhv_MJ_per_kg
    for n, row in rows[1:]:
        if len(row) != len(header):
            raise CaseError(path, f"line {n}", f"has {len(row)} values, the header has {len(header)}")
        names = ["rpm", "maxtrq_Nm"] + [f"bsfc[{h} Nm]" for h in header[2:]]
        vals = []
        for name, cell in zip(names, row):
            try:
                vals.append(parse_number(cell))
            except ValueError:
                raise CaseError(path, f"line {n}.{name}", f"is not a number: {cell!r}") from None
        r, mt, b = vals[0], vals[1], np.array(vals[2:])
        if not (math.isfinite(r) and r > 0):
            raise CaseError(path, f"line {n}.rpm", f"must be a finite speed > 0 rpm, got {row[0]!r}")
        if rpm and not r > rpm[-1]:
            raise CaseError(path, f"line {n}.rpm", f"the speed axis must increase strictly, got {row[0]!r} "
                                                   f"after {rpm[-1]:g}")
        if not (math.isfinite(mt) and mt > 0):
            raise CaseError(path, f"line {n}.maxtrq_Nm", f"must be a finite torque > 0 N m, got {row[1]!r}")
        if mt > torque[-1] + 1e-9:  # 1e-9: the same rounding allowance as the full-load test below
            raise CaseError(path, f"line {n}.maxtrq_Nm", f"must not exceed the map's last torque column "
                                                         f"({torque[-1]:g} N m): the model reads the map up to "
                                                         f"the full-load torque, got {row[1]!r}")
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
        rpm.append(r)
        maxtrq.append(mt)
        bsfc.append(b)
    return np.array(rpm), np.array(maxtrq), torque, np.array(bsfc)


def build_fuel_map(rpm, maxtrq, torque, bsfc, *, speed_scale, torque_scale, idle_rpm, idle_fuel_kgps,
                   friction_power_W):
    """Fuel-rate table [kg/s] on (speed [rad/s], torque [N m]) from a BSFC map scaled in speed and torque.

    * BSFC shape kept; torques and speeds multiplied by the scales (a rating of another power/speed);
    * cells above the full-load torque are filled with the BSFC of the last valid cell of the row
      (the engine never runs there: the torque limit comes first; the fill only keeps the bilinear
      interpolation at the limit free of holes);
    * a row at idle speed if the map starts above it: the lowest row's BSFC held (fuel rate in
      proportion to speed);
    * a zero-torque column (no-load fuel): Willans' model, the fuel that overcomes friction,
      proportional to the friction power ``friction_power_W(omega)`` and equal to ``idle_fuel_kgps``
      at idle speed. (Extrapolating the part-load map to zero torque instead gives a no-load fuel
      almost flat in speed, which makes high speeds look cheapest at low power; the map's part load
      is itself an estimate.) It is kept below the map's first column so that fuel rises with torque.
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
    pf = friction_power_W(omega)
    zero = idle_fuel_kgps * pf / np.interp(idle_rpm * RPM, omega, pf)
    zero = np.minimum(zero, 0.9 * rate[:, 0])
    table = np.hstack([zero[:, None], rate])
    return omega, np.concatenate([[0.0], trq]), table, omega.copy(), mt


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
    _below(path, "idle_speed_rpm", e["idle_speed_rpm"], "rated_speed_rpm", e["rated_speed_rpm"])
    _at_least(path, "max_speed_rpm", e["max_speed_rpm"], "rated_speed_rpm", e["rated_speed_rpm"])
    _at_most(path, "max_speed_rpm", e["max_speed_rpm"], "rated_speed_rpm", e["rated_speed_rpm"],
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

    omega, trq, table, mt_w, mt = build_fuel_map(
        rpm, maxtrq, torque, bsfc, speed_scale=speed_scale, torque_scale=torque_scale, idle_rpm=idle_w / RPM,
        idle_fuel_kgps=idle_fuel * density / 1000.0 / S_PER_H, friction_power_W=friction_power_W)
    return name, EngineParams(
        rated_power_W=rated_W, rated_speed_radps=rated_w, idle_speed_radps=idle_w, max_speed_radps=max_w,
        inertia_kgm2=inertia + inertia_extra_kgm2, maxtrq_speed_radps=mt_w, maxtrq_Nm=mt,
        displacement_m3=displacement, stroke_m=stroke, fmep_const_Pa=c0, fmep_pmax_coeff=c1,
        fmep_cm_Pa_per_mps=c2, fmep_cm2_Pa_per_mps2=c3, peak_pressure_Pa=boost * pmax_na,
        fuel_speed_radps=omega, fuel_torque_Nm=trq, fuel_rate_kgps=table,
        oline_power_W=np.array([0.0, 1.0]), oline_speed_radps=np.array([idle_w, idle_w]),
        ramp_up_Wps=ramp_up_Wps, ramp_down_Wps=ramp_down_Wps, fuel_lhv_Jpkg=lhv, fuel_density_kgpm3=density)


# ---- vehicle --------------------------------------------------------------------------------------

def machine_losses(p_el_nominal_W, p_mech_nominal_W, joule_share):
    """Eqs. 20-22 / 26-28: nominal total loss split into Joule and no-load parts [W]."""
    total = abs(p_el_nominal_W - p_mech_nominal_W)
    return joule_share * total, (1.0 - joule_share) * total


def three_phase_power_W(voltage_V, current_A, power_factor) -> float:
    """Rated electric power of a three-phase machine [W] from its plate (numpy backend of
    ``sim.components.motor.three_phase_power_W``: eq. 20 for the motor, eq. 28 for the generator)."""
    from sim.components import motor as mot_eq
    return float(on(mot_eq.three_phase_power_W, xp_numpy)(voltage_V, current_A, power_factor))


def _check_vehicle(path, v):
    """The checks between the fields of a vehicle file (each field's own range is in ``VEHICLE``)."""
    lo = v["locomotive"]
    _at_most(path, "locomotive.adhesion_mass_t", lo["adhesion_mass_t"], "locomotive.mass_t", lo["mass_t"])
    t = v["traction_motor"]
    m_pel = three_phase_power_W(t["rated_voltage_V"], t["rated_current_A"], t["power_factor"])  # eq. 20
    if m_pel <= t["rated_power_kW"] * 1e3:
        raise CaseError(path, "traction_motor.rated_current_A",
                        f"gives an electric input {m_pel / 1e3:.1f} kW not above the rated output "
                        f"{t['rated_power_kW']:.1f} kW, got {show(t['rated_current_A'])}")
    b = v["battery"]
    if b is not None:
        soc, ocv = b["ocv_soc"], b["ocv_cell_V"]
        if len(soc) != len(ocv):
            raise CaseError(path, "battery.ocv_cell_V", f"must have as many values as battery.ocv_soc ({len(soc)}), "
                                                        f"got {len(ocv)}: {show(ocv.tolist())}")
        if soc[0] != 0.0:
            raise CaseError(path, "battery.ocv_soc[0]", f"must be 0: the table covers SOC 0..1, got {show(soc[0])}")
        if soc[-1] != 1.0:
            raise CaseError(path, f"battery.ocv_soc[{len(soc) - 1}]",
                            f"must be 1: the table covers SOC 0..1, got {show(soc[-1])}")
        _below(path, "battery.cell_min_V", b["cell_min_V"], "battery.cell_max_V", b["cell_max_V"])
        _at_least(path, "battery.cell_nominal_V", b["cell_nominal_V"], "battery.cell_min_V", b["cell_min_V"])
        _at_most(path, "battery.cell_nominal_V", b["cell_nominal_V"], "battery.cell_max_V", b["cell_max_V"])
        _below(path, "battery.soc_min", b["soc_min"], "battery.soc_max", b["soc_max"])
        for key in ("soc_initial", "soc_derate_discharge", "soc_derate_charge"):
            _at_least(path, f"battery.{key}", b[key], "battery.soc_min", b["soc_min"])
            _at_most(path, f"battery.{key}", b[key], "battery.soc_max", b["soc_max"])
    a = v["auxiliaries"]
    for lo_key, hi_key in (("traction_blowers_min_kW", "traction_blowers_max_kW"),
                           ("engine_cooling_min_kW", "engine_cooling_max_kW")):
        _at_most(path, f"auxiliaries.{lo_key}", a[lo_key], f"auxiliaries.{hi_key}", a[hi_key])
    _below(path, "auxiliaries.compressor_on_bar", a["compressor_on_bar"], "auxiliaries.compressor_off_bar",
           a["compressor_off_bar"])


def load_vehicle(path) -> Vehicle:
    """A vehicle file (schema ``VEHICLE``) with its engine file and map."""
    path = Path(path)
    v = VEHICLE.read(path, "", read_toml(path))
    _check_vehicle(path, v)
    eng_file = referenced_file(path, "engine.file", v["engine"]["file"])
    name = v["name"]
    dc_V = v["dc_bus"]["nominal_V"]

    lo = v["locomotive"]
    loco = LocoParams(
        mass_kg=lo["mass_t"] * 1e3, adhesion_mass_kg=lo["adhesion_mass_t"] * 1e3,
        rotating_mass_coeff=lo["rotating_mass_coeff"], resistance_N_per_kN=lo["resistance_N_per_kN"],
        max_speed_mps=lo["max_speed_kmh"] * KMH, max_accel_mps2=lo["max_acceleration_mps2"],
        service_decel_mps2=lo["service_deceleration_mps2"], coast_band_mps=lo["coast_band_kmh"] * KMH)

    g = v["generator"]
    g_w = g["rated_speed_rpm"] * RPM
    p_el_n = three_phase_power_W(g["rated_voltage_V"], g["rated_current_A"], g["power_factor"])  # eq. 28
    p_mech_n = p_el_n / g["rated_efficiency"]
    g_j, g_0 = machine_losses(p_el_n, p_mech_n, g["joule_share"])                               # eqs. 26-27
    gen = GeneratorParams(noload_loss_W=g_0, joule_loss_W=g_j, rated_torque_Nm=p_mech_n / g_w, rated_speed_radps=g_w,
                          rectifier_efficiency=g["rectifier_efficiency"])

    e = v["engine"]
    eng_name, eng = load_engine(eng_file, inertia_extra_kgm2=g["inertia_kgm2"],
                                ramp_up_Wps=e["ramp_up_kW_per_s"] * 1e3, ramp_down_Wps=e["ramp_down_kW_per_s"] * 1e3)
    powers, speeds = operating_line(eng, gen)
    eng = eng._replace(oline_power_W=powers, oline_speed_radps=speeds)

    t = v["traction_motor"]
    m_P = t["rated_power_kW"] * 1e3
    m_U = t["rated_voltage_V"]
    m_pel = three_phase_power_W(m_U, t["rated_current_A"], t["power_factor"])  # eq. 20 (second)
    m_j, m_0 = machine_losses(m_pel, m_P, t["joule_share"])                   # eqs. 21-22
    mot = MotorParams(
        count=t["count"], rated_power_W=m_P, rated_speed_radps=t["rated_speed_rpm"] * RPM, rated_voltage_V=m_U,
        noload_loss_W=m_0, joule_loss_W=m_j, voltage_per_dc=t["voltage_per_dc_V"],
        max_torque_Nm=t["max_torque_Nm"], max_power_W=t["max_power_kW"] * 1e3,
        converter_efficiency=t["converter_efficiency"], gear_ratio=t["gear_ratio"],
        gear_efficiency=t["gear_efficiency"], wheel_radius_m=t["wheel_diameter_m"] / 2.0)

    b = v["battery"]
    if b is not None:
        n_s, n_p, q_Ah = b["cells_in_series"], b["strings_in_parallel"], b["cell_capacity_Ah"]
        bat = BatteryParams(
            present=True, n_series=n_s, n_parallel=n_p, capacity_J=n_s * n_p * q_Ah * b["cell_nominal_V"] * J_PER_WH,
            ocv_soc=b["ocv_soc"], ocv_cell_V=b["ocv_cell_V"], cell_resistance_ohm=b["cell_resistance_mohm"] * 1e-3,
            max_discharge_current_A=b["max_discharge_C"] * q_Ah * n_p,
            max_charge_current_A=b["max_charge_C"] * q_Ah * n_p,
            cell_min_V=b["cell_min_V"], cell_max_V=b["cell_max_V"], soc_min=b["soc_min"], soc_max=b["soc_max"],
            soc_derate_discharge=b["soc_derate_discharge"], soc_derate_charge=b["soc_derate_charge"],
            soc_initial=b["soc_initial"])
    else:
        bat = BatteryParams(present=False, n_series=1, n_parallel=1, capacity_J=1.0,
                            ocv_soc=np.array([0.0, 1.0]), ocv_cell_V=np.array([1.0, 1.0]), cell_resistance_ohm=1.0,
                            max_discharge_current_A=0.0, max_charge_current_A=0.0, cell_min_V=0.0, cell_max_V=1.0,
                            soc_min=0.0, soc_max=1.0, soc_derate_discharge=0.0, soc_derate_charge=1.0,
                            soc_initial=0.0)

    a = v["auxiliaries"]
    aux = AuxParams(
        grid24_W=a["grid24_kW"] * 1e3, tm_fan_min_W=a["traction_blowers_min_kW"] * 1e3,
        tm_fan_max_W=a["traction_blowers_max_kW"] * 1e3, eng_fan_min_W=a["engine_cooling_min_kW"] * 1e3,
        eng_fan_max_W=a["engine_cooling_max_kW"] * 1e3, compressor_W=a["compressor_kW"] * 1e3,
        compressor_flow_m3ps=a["compressor_free_air_m3_per_min"] / 60.0,
        reservoir_m3=a["main_reservoir_m3"], p_on_bar=a["compressor_on_bar"], p_off_bar=a["compressor_off_bar"],
        leak_m3ps_per_vehicle=a["leakage_m3_per_min_per_vehicle"] / 60.0,
        air_per_brake_m3_per_MJ=a["brake_air_m3_per_MJ"], shutdown_when_engine_off=not bat.present)

    br = v["brakes"]
    brakes = BrakeParams(resistor_max_W=br["resistor_max_kW"] * 1e3,
                         regen_min_speed_mps=br["regen_min_speed_kmh"] * KMH)

    wagons = WagonTypes(names=WAGON_TYPES, resistance_N_per_kN=np.array([WAGON_RESISTANCE[n] for n in WAGON_TYPES]),
                        rotating_mass_coeff=np.array([WAGON_XI[n] for n in WAGON_TYPES]))
    return Vehicle(name=name, loco=loco, engine=eng, generator=gen, motor=mot, battery=bat, aux=aux, brakes=brakes,
                   wagons=wagons, dc_nominal_V=dc_V)
