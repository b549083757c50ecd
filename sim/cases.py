"""Reading vehicle and engine case files (TOML) into ``sim.params`` objects, with the derived
quantities: nominal losses of the electric machines (eqs. 20-22, 26-28), the scaled fuel map with its
idle column, the friction model, and the engine's optimal operating line (Fig. 12).

Every value in a case file carries its source in a comment beside it; this module only converts units
(keys end in their unit: ``_kW``, ``_rpm``, ``_t``, ``_kmh`` ...) and checks ranges. Unknown keys are
errors, so a typo cannot pass silently.
"""
from __future__ import annotations

import csv
import math
import tomllib
from pathlib import Path
from typing import NamedTuple

import numpy as np

from sim import xp_numpy
from sim.backend import on
from sim.duty import WAGON_TYPES
from sim.errors import CaseError
from sim.params import (AuxParams, BatteryParams, BrakeParams, EngineParams, GeneratorParams,
                        LocoParams, MotorParams, Vehicle, WagonTypes)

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
KMH = 1.0 / 3.6

# wagon resistance (N/kN, V in km/h; parameters.md: Czech formulas) and rotating-mass coefficients
# (Table III: passenger coach 1.05-1.06, freight car 1.04-1.12; the middle of each range)
WAGON_RESISTANCE = {"P4": (1.35, 0.0008, 0.00033), "T4": (1.3, 0.0, 0.00033), "T2": (1.7, 0.0033, 0.00018),
                    "U4": (2.0, 0.0, 0.0008), "U2": (2.0, 0.0, 0.00125)}
WAGON_XI = {"P4": 1.055, "T4": 1.08, "T2": 1.08, "U4": 1.08, "U2": 1.08}


class _Section:
    """Typed, range-checked access to one TOML table; remembers which keys were read."""

    def __init__(self, path, name, table):
        if not isinstance(table, dict):
            raise CaseError(path, name, f"must be a table, got {table!r}")
        self.path, self.name, self.table, self.used = path, name, table, set()

    def num(self, key, *, default=None, minimum=None, maximum=None, strict_min=False, scale=1.0, integer=False):
        field = f"{self.name}.{key}"
        self.used.add(key)
        if key not in self.table:
            if default is None:
                raise CaseError(self.path, field, "is missing")
            return default
        v = self.table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise CaseError(self.path, field, f"must be a finite number, got {v!r}")
        if integer and int(v) != v:
            raise CaseError(self.path, field, f"must be a whole number, got {v!r}")
        if minimum is not None and (v < minimum or (strict_min and v == minimum)):
            raise CaseError(self.path, field, f"must be {'>' if strict_min else '>='} {minimum}, got {v!r}")
        if maximum is not None and v > maximum:
            raise CaseError(self.path, field, f"must be <= {maximum}, got {v!r}")
        return float(v) * scale

    def pos(self, key, **kw):
        return self.num(key, minimum=0.0, strict_min=True, **kw)

    def eff(self, key, **kw):
        return self.num(key, minimum=0.0, strict_min=True, maximum=1.0, **kw)

    def text(self, key, default=None):
        self.used.add(key)
        v = self.table.get(key, default)
        if not isinstance(v, str):
            raise CaseError(self.path, f"{self.name}.{key}", f"must be a string, got {v!r}")
        return v

    def flag(self, key, default):
        self.used.add(key)
        v = self.table.get(key, default)
        if not isinstance(v, bool):
            raise CaseError(self.path, f"{self.name}.{key}", f"must be true or false, got {v!r}")
        return v

    def array(self, key, *, increasing=False, minimum=None):
        field = f"{self.name}.{key}"
        self.used.add(key)
        if key not in self.table:
            raise CaseError(self.path, field, "is missing")
        v = self.table[key]
        if not isinstance(v, list) or len(v) < 2 or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v):
            raise CaseError(self.path, field, f"must be a list of at least 2 numbers, got {v!r}")
        a = np.asarray(v, dtype=float)
        if not np.all(np.isfinite(a)):
            raise CaseError(self.path, field, f"must be finite numbers, got {v!r}")
        if increasing and np.any(np.diff(a) <= 0):
            raise CaseError(self.path, field, f"must increase strictly, got {v!r}")
        if minimum is not None and np.any(a < minimum):
            raise CaseError(self.path, field, f"must be >= {minimum}, got {v!r}")
        return a

    def done(self):
        unknown = sorted(set(self.table) - self.used)
        if unknown:
            raise CaseError(self.path, f"{self.name}.{unknown[0]}", "unknown key")


def _read_toml(path):
    path = Path(path)
    if not path.is_file():
        raise CaseError(path, "file", "does not exist")
    try:
        return tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise CaseError(path, "file", f"is not valid TOML ({exc})") from None


# ---- engine ---------------------------------------------------------------------------------------

def read_bsfc_map(path):
    """The BSFC map CSV: comment lines '#', header rpm,maxtrq_Nm,<torques...>, rows of BSFC g/kWh (nan above
    the full-load torque). Returns (rpm [n], maxtrq [n], torque [m], bsfc [n, m])."""
    path = Path(path)
    if not path.is_file():
        raise CaseError(path, "file", "does not exist")
    rows = [r for r in csv.reader(line for line in path.read_text().splitlines() if line and not line.startswith("#"))]
    try:
        header = rows[0]
        torque = np.array([float(x) for x in header[2:]])
        body = np.array([[float(x) for x in r] for r in rows[1:]])
    except (IndexError, ValueError) as exc:
        raise CaseError(path, "map", f"cannot be read as numbers ({exc})") from None
    rpm, maxtrq, bsfc = body[:, 0], body[:, 1], body[:, 2:]
    if np.any(np.diff(rpm) <= 0) or np.any(np.diff(torque) <= 0):
        raise CaseError(path, "map", "speed and torque axes must increase strictly")
    for i in range(len(rpm)):
        valid = torque <= maxtrq[i] + 1e-9
        if np.any(~np.isfinite(bsfc[i, valid])) or np.any(bsfc[i, valid] <= 0):
            raise CaseError(path, f"map row {rpm[i]:g} rpm", "has holes or non-positive BSFC below the full-load torque")
    return rpm, maxtrq, torque, bsfc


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
    rate = b * 1e-3 / 3.6e6 * trq[None, :] * omega[:, None]  # g/kWh * W -> kg/s
    pf = friction_power_W(omega)
    zero = idle_fuel_kgps * pf / np.interp(idle_rpm * RPM, omega, pf)
    zero = np.minimum(zero, 0.9 * rate[:, 0])
    table = np.hstack([zero[:, None], rate])
    return omega, np.concatenate([[0.0], trq]), table, omega.copy(), mt


def operating_line(eng: EngineParams, gen: GeneratorParams, n_power=200, n_speed=300):
    """Fig. 12: for each generator electric output, the engine speed of least fuel flow [rad/s], found on
    the fuel map through the generator's inverted map; made non-decreasing in power so that a ramped
    power demand gives a monotone speed demand. Evaluated with the numpy backend of the same equations."""
    from sim import engine as eng_eq
    from sim import generator as gen_eq
    fuel = on(eng_eq.fuel_rate_kgps, xp_numpy)
    maxtrq = on(eng_eq.max_torque_Nm, xp_numpy)
    torque_for = on(gen_eq.torque_for_power_Nm, xp_numpy)
    gen_power = on(gen_eq.electric_power_W, xp_numpy)
    w = np.linspace(eng.idle_speed_radps, eng.max_speed_radps, n_speed)
    p_max = float(np.max(gen_power(w, maxtrq(w, eng), gen)))
    powers = np.linspace(0.0, p_max, n_power)
    speeds = np.empty(n_power)
    for k, p_el in enumerate(powers):
        m = torque_for(w, np.full_like(w, p_el), gen)
        feasible = (m <= maxtrq(w, eng) + 1e-9) & np.isclose(gen_power(w, m, gen), p_el, rtol=1e-9, atol=1e-3)
        if not np.any(feasible):
            speeds[k] = eng.max_speed_radps
            continue
        rate = np.where(feasible, fuel(w, m, 1.0, eng), np.inf)
        speeds[k] = w[int(np.argmin(rate))]
    return powers, np.maximum.accumulate(speeds)


def load_engine(path, *, inertia_extra_kgm2=0.0, ramp_up_Wps, ramp_down_Wps):
    path = Path(path)
    data = _read_toml(path)
    top = _Section(path, "engine", {k: v for k, v in data.items() if k not in ("friction", "fuel_map")})
    name = top.text("name")
    top.text("source", "")
    rated_W = top.pos("rated_power_kW", scale=1e3)
    rated_w = top.pos("rated_speed_rpm", scale=RPM)
    idle_w = top.pos("idle_speed_rpm", scale=RPM)
    max_w = top.pos("max_speed_rpm", scale=RPM)
    if not idle_w < rated_w <= max_w:
        raise CaseError(path, "engine.idle_speed_rpm", f"must satisfy idle < rated <= max speed, got {idle_w / RPM:g}")
    bore = top.pos("bore_mm", scale=1e-3)
    stroke = top.pos("stroke_mm", scale=1e-3)
    cyl = top.pos("cylinders", integer=True)
    boost = top.pos("boost_factor")
    inertia = top.pos("inertia_kgm2")
    idle_fuel = top.pos("idle_fuel_lph")
    density = top.pos("fuel_density_kg_per_l", default=0.835) * 1000.0
    lhv = top.pos("fuel_lhv_MJ_per_kg", default=42.7) * 1e6
    fr = _Section(path, "engine.friction", data.get("friction", {}))
    c0 = fr.num("fmep_const_bar", default=0.25, minimum=0.0) * 1e5
    c1 = fr.num("fmep_per_peak_pressure", default=0.005, minimum=0.0)
    c2 = fr.num("fmep_per_piston_speed_bar_s_per_m", default=0.09, minimum=0.0) * 1e5
    c3 = fr.num("fmep_per_piston_speed2_bar_s2_per_m2", default=0.0009, minimum=0.0) * 1e5
    pmax_na = fr.pos("peak_pressure_naturally_aspirated_bar", default=70.0) * 1e5
    fr.done()
    fm = _Section(path, "engine.fuel_map", data.get("fuel_map", {}))
    map_file = (path.parent / fm.text("file")).resolve()
    fm.text("source", "")
    fm.done()
    top.done()
    rpm, maxtrq, torque, bsfc = read_bsfc_map(map_file)
    speed_scale = (rated_w / RPM) / rpm[-1]
    torque_scale = rated_W / (maxtrq[-1] * rated_w)
    displacement = cyl * math.pi / 4.0 * bore * bore * stroke
    friction = dict(displacement_m3=displacement, stroke_m=stroke, fmep_const_Pa=c0, fmep_pmax_coeff=c1,
                    fmep_cm_Pa_per_mps=c2, fmep_cm2_Pa_per_mps2=c3, peak_pressure_Pa=boost * pmax_na)

    def friction_power_W(w):
        from sim import engine as eng_eq
        return on(eng_eq.friction_torque_Nm, xp_numpy)(w, _FrictionOnly(**friction)) * w

    omega, trq, table, mt_w, mt = build_fuel_map(
        rpm, maxtrq, torque, bsfc, speed_scale=speed_scale, torque_scale=torque_scale, idle_rpm=idle_w / RPM,
        idle_fuel_kgps=idle_fuel * density / 1000.0 / 3600.0, friction_power_W=friction_power_W)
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


def load_vehicle(path) -> Vehicle:
    path = Path(path)
    data = _read_toml(path)
    allowed = {"name", "description", "source", "locomotive", "engine", "generator", "traction_motor", "battery",
               "auxiliaries", "brakes", "dc_bus"}
    for key in data:
        if key not in allowed:
            raise CaseError(path, key, "unknown key")
    for key in ("name", "locomotive", "engine", "generator", "traction_motor", "auxiliaries", "brakes", "dc_bus"):
        if key not in data:
            raise CaseError(path, key, "is missing")
    name = data["name"]
    if not isinstance(name, str) or not name:
        raise CaseError(path, "name", f"must be a non-empty string, got {name!r}")

    bus = _Section(path, "dc_bus", data["dc_bus"])
    dc_V = bus.pos("nominal_V")
    bus.done()

    lo = _Section(path, "locomotive", data["locomotive"])
    mass = lo.pos("mass_t", scale=1e3)
    loco = LocoParams(
        mass_kg=mass, adhesion_mass_kg=lo.pos("adhesion_mass_t", scale=1e3),
        rotating_mass_coeff=lo.num("rotating_mass_coeff", minimum=1.0),
        resistance_N_per_kN=lo.array("resistance_N_per_kN", minimum=0.0),
        max_speed_mps=lo.pos("max_speed_kmh", scale=KMH), max_accel_mps2=lo.pos("max_acceleration_mps2"),
        service_decel_mps2=lo.pos("service_deceleration_mps2"),
        coast_band_mps=lo.num("coast_band_kmh", minimum=0.0, scale=KMH))
    if loco.adhesion_mass_kg > mass:
        raise CaseError(path, "locomotive.adhesion_mass_t", f"must be <= mass_t, got {loco.adhesion_mass_kg / 1e3:g}")
    if len(loco.resistance_N_per_kN) != 3:
        raise CaseError(path, "locomotive.resistance_N_per_kN", "must be [a, b, c] of a + b V + c V^2")
    lo.done()

    g = _Section(path, "generator", data["generator"])
    g_U, g_I, g_pf = g.pos("rated_voltage_V"), g.pos("rated_current_A"), g.eff("power_factor")
    g_eta = g.eff("rated_efficiency")
    g_w = g.pos("rated_speed_rpm", scale=RPM)
    g_share = g.eff("joule_share", default=0.5)
    p_el_n = math.sqrt(3.0) * g_U * g_I * g_pf                     # eq. 28
    p_mech_n = p_el_n / g_eta
    g_j, g_0 = machine_losses(p_el_n, p_mech_n, g_share)              # eqs. 26-27
    gen = GeneratorParams(noload_loss_W=g_0, joule_loss_W=g_j, rated_torque_Nm=p_mech_n / g_w, rated_speed_radps=g_w,
                          rectifier_efficiency=g.eff("rectifier_efficiency"))
    g_inertia = g.num("inertia_kgm2", minimum=0.0)
    g.done()

    e = _Section(path, "engine", data["engine"])
    eng_file = (path.parent / e.text("file")).resolve()
    ramp_up = e.pos("ramp_up_kW_per_s", scale=1e3)
    ramp_down = e.pos("ramp_down_kW_per_s", scale=1e3)
    e.done()
    eng_name, eng = load_engine(eng_file, inertia_extra_kgm2=g_inertia, ramp_up_Wps=ramp_up, ramp_down_Wps=ramp_down)
    powers, speeds = operating_line(eng, gen)
    eng = eng._replace(oline_power_W=powers, oline_speed_radps=speeds)

    t = _Section(path, "traction_motor", data["traction_motor"])
    count = int(t.pos("count", integer=True))
    m_P = t.pos("rated_power_kW", scale=1e3)
    m_U, m_I, m_pf = t.pos("rated_voltage_V"), t.pos("rated_current_A"), t.eff("power_factor")
    m_pel = math.sqrt(3.0) * m_U * m_I * m_pf                          # eq. 20 (second)
    if m_pel <= m_P:
        raise CaseError(path, "traction_motor.rated_current_A",
                        f"gives an electric input {m_pel / 1e3:.1f} kW not above the rated output {m_P / 1e3:.1f} kW")
    m_j, m_0 = machine_losses(m_pel, m_P, t.eff("joule_share", default=0.6))  # eqs. 21-22
    wheel_d = t.pos("wheel_diameter_m")
    mot = MotorParams(
        count=count, rated_power_W=m_P, rated_speed_radps=t.pos("rated_speed_rpm", scale=RPM), rated_voltage_V=m_U,
        noload_loss_W=m_0, joule_loss_W=m_j, voltage_per_dc=t.pos("voltage_per_dc_V"),
        max_torque_Nm=t.pos("max_torque_Nm"), max_power_W=t.pos("max_power_kW", scale=1e3),
        converter_efficiency=t.eff("converter_efficiency"), gear_ratio=t.pos("gear_ratio"),
        gear_efficiency=t.eff("gear_efficiency"), wheel_radius_m=wheel_d / 2.0)
    t.done()

    if "battery" in data:
        b = _Section(path, "battery", data["battery"])
        n_s = int(b.pos("cells_in_series", integer=True))
        n_p = int(b.pos("strings_in_parallel", integer=True))
        q_Ah = b.pos("cell_capacity_Ah")
        u_nom = b.pos("cell_nominal_V")
        soc_tab = b.array("ocv_soc", increasing=True, minimum=0.0)
        ocv_tab = b.array("ocv_cell_V", minimum=0.0)
        if len(soc_tab) != len(ocv_tab) or soc_tab[0] > 0.0 or soc_tab[-1] < 1.0:
            raise CaseError(path, "battery.ocv_soc", "must cover 0..1 and match ocv_cell_V in length")
        c_rate_dis = b.pos("max_discharge_C")
        c_rate_ch = b.pos("max_charge_C")
        soc_min = b.num("soc_min", minimum=0.0, maximum=1.0)
        soc_max = b.num("soc_max", minimum=0.0, maximum=1.0)
        if not soc_min < soc_max:
            raise CaseError(path, "battery.soc_min", f"must be < soc_max, got {soc_min!r}")
        soc0 = b.num("soc_initial", minimum=soc_min, maximum=soc_max)
        bat = BatteryParams(
            present=True, n_series=n_s, n_parallel=n_p, capacity_Wh=n_s * n_p * q_Ah * u_nom,
            ocv_soc=soc_tab, ocv_cell_V=ocv_tab, cell_resistance_ohm=b.pos("cell_resistance_mohm", scale=1e-3),
            max_discharge_current_A=c_rate_dis * q_Ah * n_p, max_charge_current_A=c_rate_ch * q_Ah * n_p,
            cell_min_V=b.pos("cell_min_V"), cell_max_V=b.pos("cell_max_V"), soc_min=soc_min, soc_max=soc_max,
            soc_derate_discharge=b.num("soc_derate_discharge", minimum=soc_min, maximum=soc_max),
            soc_derate_charge=b.num("soc_derate_charge", minimum=soc_min, maximum=soc_max), soc_initial=soc0)
        b.done()
    else:
        bat = BatteryParams(present=False, n_series=1, n_parallel=1, capacity_Wh=1.0,
                            ocv_soc=np.array([0.0, 1.0]), ocv_cell_V=np.array([1.0, 1.0]), cell_resistance_ohm=1.0,
                            max_discharge_current_A=0.0, max_charge_current_A=0.0, cell_min_V=0.0, cell_max_V=1.0,
                            soc_min=0.0, soc_max=1.0, soc_derate_discharge=0.0, soc_derate_charge=1.0,
                            soc_initial=0.0)

    a = _Section(path, "auxiliaries", data["auxiliaries"])
    kw = dict(minimum=0.0, scale=1e3)
    aux = AuxParams(
        grid24_W=a.num("grid24_kW", **kw), tm_fan_min_W=a.num("traction_blowers_min_kW", **kw),
        tm_fan_max_W=a.num("traction_blowers_max_kW", **kw), eng_fan_min_W=a.num("engine_cooling_min_kW", **kw),
        eng_fan_max_W=a.num("engine_cooling_max_kW", **kw), compressor_W=a.num("compressor_kW", **kw),
        compressor_flow_m3ps=a.num("compressor_free_air_m3_per_min", minimum=0.0) / 60.0,
        reservoir_m3=a.pos("main_reservoir_m3"), p_on_bar=a.pos("compressor_on_bar"),
        p_off_bar=a.pos("compressor_off_bar"),
        leak_m3ps_per_vehicle=a.num("leakage_m3_per_min_per_vehicle", minimum=0.0) / 60.0,
        air_per_brake_m3_per_MJ=a.num("brake_air_m3_per_MJ", minimum=0.0),
        shutdown_when_engine_off=not bat.present)
    if aux.p_on_bar >= aux.p_off_bar:
        raise CaseError(path, "auxiliaries.compressor_on_bar", f"must be below compressor_off_bar, got {aux.p_on_bar!r}")
    a.done()

    br = _Section(path, "brakes", data["brakes"])
    brakes = BrakeParams(resistor_max_W=br.num("resistor_max_kW", minimum=0.0, scale=1e3),
                         regen_min_speed_mps=br.num("regen_min_speed_kmh", minimum=0.0, scale=KMH))
    br.done()

    wagons = WagonTypes(names=WAGON_TYPES, resistance_N_per_kN=np.array([WAGON_RESISTANCE[n] for n in WAGON_TYPES]),
                        rotating_mass_coeff=np.array([WAGON_XI[n] for n in WAGON_TYPES]))
    return Vehicle(name=name, loco=loco, engine=eng, generator=gen, motor=mot, battery=bat, aux=aux, brakes=brakes,
                   wagons=wagons, dc_nominal_V=dc_V)
