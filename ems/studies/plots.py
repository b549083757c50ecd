"""Figures of a simulated duty, in the layout of section V.C of the paper.

``plot_duty``
    The duty over distance, like the paper's **Fig. 24** ("Duty number 5, sorting coaches on
    shunting yard"): four stacked panels against the distance travelled ``s`` in km: static speed
    limit and real speed with the stops (stations) marked as blue dots; track grade; the sum of
    running and grade resistance of the train; train weight (locomotive plus wagons), which
    changes as wagons are coupled and uncoupled while standing.

``plot_run``
    The run over time in minutes, like the paper's **Figs. 26 and 27** ("Selected quantities in
    duty number 5", five sections from top to bottom: drive cycle, tractive effort with power at
    the wheels, diesel engine power and speed, battery power and state of charge, DC-bus power
    split between the engine (ENG) and the batteries (ES)) followed by **Fig. 28** (fuel
    consumption) as a sixth panel. Where a required and an actual quantity overlap, no component
    limited the power flow. Without a battery (``soc`` all NaN, the conventional diesel-electric
    variant) the battery panel is left out and the figure has five panels.

    (The paper's figure numbering is not unique: "Fig. 26" is also the caption of the bar chart of
    maximum train weights in section V.A. Here Fig. 26 always means the run quantities of V.C.)

``write_figures``
    Both figures as ``<stem>_duty.png`` and ``<stem>_run.png``.

The functions take ``series``, a dict from the channel names of ``sim.channels`` to 1-D float
arrays of equal length, as ``sim.results.Result.series`` provides. Missing channels are skipped,
only ``t_s`` (for the run) and ``s_m``, ``v_mps`` (for the duty) are required.

The drawing toolkit (Agg figures without ``pyplot``, the min/max-envelope decimation of long runs,
stop detection) is ``ems.studies.plot_tools``; ``decimate``, ``stops``, ``save_figure`` and
``MAX_POINTS`` are re-exported here. The envelope is computed per line, so lines on one axis may keep
different samples; the stops are detected on the full-resolution data.
"""
from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Mapping

import numpy as np

from ems.studies.plot_tools import (
    KMH,
    MAX_POINTS,
    V_STAND_MPS,
    align_zero,
    channel,
    decimate,
    has_data,
    legend,
    line,
    n_samples,
    new_figure,
    save_figure,
    shade_off,
    stops,
    twin,
)

__all__ = ["plot_duty", "plot_run", "write_figures", "decimate", "stops", "save_figure", "MAX_POINTS"]

# colours: actual quantities in colour, required / demanded ones dashed dark grey
C_REQ = "0.25"
C_LIMIT = "tab:red"
C_V = "tab:blue"
C_TRAC = "tab:blue"
C_MECH = "tab:brown"
C_WHEEL = "tab:purple"
C_ENG = "tab:orange"
C_NENG = "tab:green"
C_BATT = "tab:green"
C_SOC = "tab:olive"
C_AUX = "tab:purple"
C_RES = "tab:red"
C_FUEL = "tab:brown"
C_STOP = "blue"


# ------------------------------------------------------------------------------------------ duty
def plot_duty(series: Mapping[str, np.ndarray], path, *, title: str | None = None,
              max_points: int = MAX_POINTS) -> Path:
    """The duty over distance, like Fig. 24 of the paper; writes a PNG to ``path`` and returns it.

    Panels against ``s_m`` in km: (1) static speed limit ``v_limit_mps`` and real speed ``v_mps``
    in km/h, stops as blue dots at v = 0; (2) ``grade_permille``; (3) ``F_run_N + F_grade_N`` (+ ``F_curve_N``
    where logged) in kN; (4) ``mass_kg`` in t. Samples are drawn in time order, so while the train stands (``s``
    constant) a change of mass or of the limit is a vertical step at the stop. The speed limit,
    which the simulator logs as 0 while standing, is masked there so that it does not dip to zero
    at every stop. The piecewise-constant quantities are drawn as steps (``steps-pre``: the value
    logged at the end of a step holds over that step).
    """
    n = n_samples(series, "s_m")
    s_km = channel(series, "s_m", n) / 1000.0
    g = partial(channel, series, n=n)
    v = g("v_mps")
    if v is None:
        raise KeyError("series lacks the channel 'v_mps'")
    v_lim, grade, f_run, f_grade, f_curve, mass = (g(k) for k in ("v_limit_mps", "grade_permille", "F_run_N",
                                                                  "F_grade_N", "F_curve_N", "mass_kg"))
    if f_curve is not None:   # the curve resistance is part of the train's resistance
        f_run = f_curve if f_run is None else f_run + f_curve
    i0, _ = stops(v)

    fig, (ax_v, ax_g, ax_f, ax_m) = new_figure(4, (11.0, 9.0))
    step = dict(drawstyle="steps-pre", max_points=max_points)
    _duty_speed(ax_v, s_km, v, v_lim, i0, step, max_points)
    _duty_grade(ax_g, s_km, grade, step)
    _duty_resistance(ax_f, s_km, f_run, f_grade, n, step)
    _duty_mass(ax_m, s_km, mass, n, step)

    sup = title or "Duty over distance"
    if n:
        sup += f"  —  {s_km[-1]:.2f} km, {i0.size} stops"
    fig.suptitle(sup)
    return save_figure(fig, path)


def _duty_speed(ax, s_km, v, v_lim, i0, step, max_points):
    """(1) static speed limit (masked while standing), real speed, the stops as dots at v = 0."""
    if v_lim is not None:
        v_lim = np.where(np.abs(v) <= V_STAND_MPS, np.nan, v_lim)
        line(ax, s_km, v_lim, KMH, color=C_LIMIT, lw=1.2, ls="--", label="static speed limit", **step)
    line(ax, s_km, v, KMH, max_points=max_points, color=C_V, lw=1.2, label="real speed")
    if i0.size:
        ax.plot(s_km[i0], np.zeros(i0.size), "o", color=C_STOP, ms=5, clip_on=False, zorder=5,
                label=f"stops ({i0.size})")
    ax.set_ylabel("speed [km/h]")
    ax.set_ylim(bottom=0)
    ax.set_title("speed profile")
    legend(ax)


def _duty_grade(ax, s_km, grade, step):
    """(2) the effective track grade."""
    line(ax, s_km, grade, color="tab:green", lw=1.2, label="effective grade", **step)
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_ylabel("grade [‰]")
    ax.set_title("track grade (in the direction of travel, > 0 uphill)")
    if has_data(grade) and np.nanmax(np.abs(grade)) < 0.5:
        ax.set_ylim(-1, 1)                        # flat track: do not magnify round-off


def _duty_resistance(ax, s_km, f_run, f_grade, n, step):
    """(3) running plus grade resistance of the train."""
    if f_run is not None or f_grade is not None:
        f_sum = (np.zeros(n) if f_run is None else f_run) + (np.zeros(n) if f_grade is None else f_grade)
        line(ax, s_km, f_sum, 1e-3, color="tab:orange", lw=1.2, label="running (+ curve) + grade resistance",
             **step)
        ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_ylabel("force [kN]")
    ax.set_title("sum of running and grade resistance of the train")


def _duty_mass(ax, s_km, mass, n, step):
    """(4) train weight; the bottom panel carries the distance axis."""
    line(ax, s_km, mass, 1e-3, color="tab:gray", lw=1.4, label="locomotive + wagons", **step)
    ax.set_ylabel("mass [t]")
    ax.set_ylim(bottom=0)
    ax.set_title("train weight")
    ax.set_xlabel("distance travelled s [km]")
    if n:
        ax.set_xlim(np.nanmin(s_km), max(np.nanmax(s_km), np.nanmin(s_km) + 1e-3))


# ------------------------------------------------------------------------------------------- run
def plot_run(series: Mapping[str, np.ndarray], path, *, fuel_density_kg_per_l: float = 0.835,
             title: str | None = None, max_points: int = MAX_POINTS) -> Path:
    """The run over time, like Figs. 26-28 of the paper; writes a PNG to ``path`` and returns it.

    Panels against ``t_s`` in minutes: (1) demanded and real speed (and the static limit, thin)
    in km/h; (2) tractive effort ``F_trac_N``, mechanical brake ``F_mech_N`` and requested
    ``F_req_N`` in kN with the wheel power ``P_wheel_W`` in kW on a twin axis; (3) required and
    actual engine power in kW with engine speed (and its demand) on a twin axis, engine-off
    periods shaded; (4) battery power in kW with its charge/discharge limits and ``soc`` in % on
    a twin axis, left out when ``soc`` is all NaN (no battery); (5) DC-bus split: traction DC power
    required and available, generator set (ENG), battery (ES), auxiliaries and braking resistor;
    (6) cumulative fuel in kg, with litres (``fuel_density_kg_per_l``) on a secondary axis.
    """
    n = n_samples(series, "t_s")
    t = channel(series, "t_s", n) / 60.0
    g = partial(channel, series, n=n)
    has_batt = has_data(g("soc"))
    fig, axes = new_figure(6 if has_batt else 5, (11.0, 12.0 if has_batt else 10.5))
    L = dict(max_points=max_points)
    rho = float(fuel_density_kg_per_l)
    _run_speed(axes[0], t, g, L)
    _run_traction(axes[1], t, g, L)
    _run_engine(axes[2], t, g, L)
    if has_batt:
        _run_battery(axes[3], t, g, L)
    _run_dc_bus(axes[-2], t, g, L, has_batt)
    _run_fuel(axes[-1], t, g, L, rho)
    fig.suptitle(_run_title(title, t, g, rho, has_batt))
    return save_figure(fig, path)


def _run_speed(ax, t, g, L):
    """(1) drive cycle: static limit (masked while standing), demanded and real speed."""
    v_lim = g("v_limit_mps")
    v = g("v_mps")
    if v_lim is not None and v is not None:
        v_lim = np.where(np.abs(v) <= V_STAND_MPS, np.nan, v_lim)
    line(ax, t, v_lim, KMH, color=C_LIMIT, lw=0.8, alpha=0.6, label="static limit", **L)
    line(ax, t, g("v_demand_mps"), KMH, color=C_REQ, lw=1.0, ls="--", label="demand", **L)
    line(ax, t, v, KMH, color=C_V, lw=1.2, label="real", **L)
    ax.set_ylabel("speed [km/h]")
    ax.set_ylim(bottom=0)
    ax.set_title("drive cycle")
    legend(ax)


def _run_traction(ax, t, g, L):
    """(2) tractive effort (requested, motors, mechanical brake), power at the wheels on a twin axis."""
    line(ax, t, g("F_req_N"), 1e-3, color=C_REQ, lw=1.0, ls="--", label="F requested", **L)
    line(ax, t, g("F_trac_N"), 1e-3, color=C_TRAC, lw=1.2, label="F traction motors", **L)
    line(ax, t, g("F_mech_N"), 1e-3, color=C_MECH, lw=1.0, label="F mechanical brake", **L)
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_ylabel("force [kN]")
    tw = twin(ax, C_WHEEL)
    line(tw, t, g("P_wheel_W"), 1e-3, color=C_WHEEL, lw=0.9, alpha=0.8, label="P wheel", **L)
    tw.set_ylabel("wheel power [kW]")
    align_zero(ax, tw)
    ax.set_title("tractive effort and power at the wheels")
    legend(ax, tw)


def _run_engine(ax, t, g, L):
    """(3) diesel engine power (required, actual), engine speed on a twin axis, engine off shaded."""
    shade_off(ax, t, g("engine_on"))
    line(ax, t, g("P_eng_req_W"), 1e-3, color=C_REQ, lw=1.0, ls="--", label="P required", **L)
    line(ax, t, g("P_eng_W"), 1e-3, color=C_ENG, lw=1.2, label="P actual", **L)
    ax.set_ylabel("engine power [kW]")
    tw = twin(ax, C_NENG)
    n_req = g("n_eng_req_rpm")
    if has_data(n_req):
        line(tw, t, n_req, color=C_NENG, lw=0.8, ls=":", label="speed demand", **L)
    line(tw, t, g("n_eng_rpm"), color=C_NENG, lw=1.0, label="engine speed", **L)
    tw.set_ylabel("engine speed [rpm]")
    tw.set_ylim(bottom=0)
    ax.set_title("diesel engine power and speed")
    legend(ax, tw)


def _run_battery(ax, t, g, L):
    """(4) battery power with its limits, state of charge on a twin axis."""
    p_dis, p_ch = g("P_batt_dis_max_W"), g("P_batt_ch_max_W")
    if has_data(p_dis):
        line(ax, t, p_dis, 1e-3, color="0.55", lw=0.8, ls=":", label="discharge limit", **L)
    if has_data(p_ch):
        line(ax, t, -p_ch, 1e-3, color="0.55", lw=0.8, ls="-.", label="charge limit", **L)
    line(ax, t, g("P_batt_W"), 1e-3, color=C_BATT, lw=1.2, label="P battery (>0 discharge)", **L)
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_ylabel("battery power [kW]")
    tw = twin(ax, C_SOC)
    line(tw, t, g("soc"), 100.0, color=C_SOC, lw=1.4, label="battery SOC", **L)
    tw.set_ylabel("SOC [%]")
    ax.set_title("battery power and state of charge")
    legend(ax, tw)


def _run_dc_bus(ax, t, g, L, has_batt):
    """(5) DC-bus power split: traction, generator set (ENG), battery (ES), auxiliaries, resistor."""
    line(ax, t, g("P_trac_dc_req_W"), 1e-3, color=C_REQ, lw=1.0, ls="--", label="traction required", **L)
    line(ax, t, g("P_trac_dc_W"), 1e-3, color=C_TRAC, lw=1.2, label="traction available", **L)
    line(ax, t, g("P_gen_dc_W"), 1e-3, color=C_ENG, lw=1.1, label="ENG (generator set)", **L)
    if has_batt:
        line(ax, t, g("P_batt_W"), 1e-3, color=C_BATT, lw=1.1, label="ES (battery)", **L)
    line(ax, t, g("P_aux_W"), 1e-3, color=C_AUX, lw=0.9, label="auxiliaries", **L)
    p_res = g("P_res_W")
    if has_data(p_res) and np.nanmax(np.abs(p_res)) > 0:
        line(ax, t, p_res, 1e-3, color=C_RES, lw=0.9, label="braking resistor", **L)
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_ylabel("DC-bus power [kW]")
    ax.set_title("DC-bus power split (engine ENG / energy storage ES)" if has_batt
                 else "DC-bus power split (engine ENG, no energy storage)")
    legend(ax)


def _run_fuel(ax, t, g, L, rho):
    """(6) cumulative fuel in kg, litres on a secondary axis; the bottom panel carries the time axis."""
    line(ax, t, g("fuel_kg"), color=C_FUEL, lw=1.4, label="cumulative fuel", **L)
    ax.set_ylabel("fuel [kg]")
    ax.set_ylim(bottom=0)
    sec = ax.secondary_yaxis("right", functions=(lambda kg: kg / rho, lambda l: l * rho))
    sec.set_ylabel(f"fuel [l]  (ρ = {rho:g} kg/l)")
    ax.set_title("fuel consumption")
    ax.set_xlabel("time [min]")
    if t.size:
        span = max(t[-1] - t[0], 1e-3)
        ax.set_xlim(0.0 if 0.0 <= t[0] <= 0.02 * span else t[0], t[0] + span)


def _run_title(title, t, g, rho, has_batt):
    """The figure's title: duration, distance, fuel and whether there is a battery."""
    sup = title or "Run over time"
    if t.size:
        sup += f"  —  {t[-1] - t[0]:.1f} min"
        s = g("s_m")
        if has_data(s):
            sup += f", {np.nanmax(s) / 1000:.2f} km"
        fuel = g("fuel_kg")
        if has_data(fuel):
            f_end = fuel[np.isfinite(fuel)][-1]
            sup += f", fuel {f_end:.1f} kg = {f_end / rho:.1f} l"
        if not has_batt:
            sup += "  (no battery)"
    return sup


# ------------------------------------------------------------------------------------------ both
def write_figures(series: Mapping[str, np.ndarray], out_dir, stem: str, *,
                  fuel_density_kg_per_l: float = 0.835) -> list[Path]:
    """Write ``<stem>_duty.png`` (Fig. 24) and ``<stem>_run.png`` (Figs. 26-28) into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [
        plot_duty(series, out / f"{stem}_duty.png", title=f"{stem}: duty over distance"),
        plot_run(series, out / f"{stem}_run.png", title=f"{stem}: run over time",
                 fuel_density_kg_per_l=fuel_density_kg_per_l),
    ]
