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

Only ``matplotlib.figure.Figure`` objects with an explicit Agg canvas are used, never
``matplotlib.pyplot``: no global figure registry, no backend switch, so the functions work headless
and from several threads or processes at once.

Long runs are decimated for plotting with a **min/max envelope**: each line is cut into at most
``MAX_POINTS // 2`` consecutive sample buckets and, in each bucket, the samples holding the minimum
and the maximum are kept in their original order. Peaks (power spikes, short stops) survive, which
a plain stride would drop. The envelope is computed per line, so lines on one axis may keep
different samples; the stops are detected on the full-resolution data.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.transforms import offset_copy

__all__ = ["plot_duty", "plot_run", "write_figures", "decimate", "stops", "save_figure", "MAX_POINTS"]

MAX_POINTS = 20_000          # at most this many points per plotted line
DPI = 110
V_STAND_MPS = 1e-9           # |v| at or below this counts as standing
KMH = 3.6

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


# ---------------------------------------------------------------------------------------- helpers
def decimate(x: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Min/max-envelope decimation of the line ``(x, y)`` to at most ``max_points`` points.

    The samples are split into ``max_points // 2`` consecutive buckets; from each the sample with
    the smallest and the one with the largest ``y`` are kept, in index order (so time order is
    preserved, which matters for lines against distance that double back vertically while the
    train stands). NaN samples are only kept if a whole bucket is NaN, leaving a gap in the line.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = y.size
    if n <= max_points:
        return x, y
    n_buckets = max(1, max_points // 2)
    size = -(-n // n_buckets)                      # ceil
    n_buckets = -(-n // size)
    pad = n_buckets * size - n
    yp = np.concatenate([y, np.full(pad, np.nan)]) if pad else y
    yp = yp.reshape(n_buckets, size)
    nan = np.isnan(yp)
    i_min = np.argmin(np.where(nan, np.inf, yp), axis=1)
    i_max = np.argmax(np.where(nan, -np.inf, yp), axis=1)
    base = np.arange(n_buckets) * size
    idx = np.concatenate([base + i_min, base + i_max])
    idx = np.unique(np.clip(idx, 0, n - 1))        # sorted, bucket padding never selected twice
    return x[idx], y[idx]


def stops(v: np.ndarray, v_eps: float = V_STAND_MPS) -> tuple[np.ndarray, np.ndarray]:
    """First and last sample index of every contiguous run of standing samples (``|v| <= v_eps``)."""
    standing = np.abs(np.nan_to_num(np.asarray(v, dtype=float), nan=np.inf)) <= v_eps
    if not standing.any():
        e = np.zeros(0, dtype=int)
        return e, e
    d = np.diff(standing.astype(np.int8), prepend=0, append=0)
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1


def _arr(series: Mapping[str, np.ndarray], name: str, n: int) -> np.ndarray | None:
    a = series.get(name)
    if a is None:
        return None
    a = np.asarray(a, dtype=float).ravel()
    if a.size != n:
        raise ValueError(f"channel {name!r} has {a.size} samples, expected {n}")
    return a


def _has_data(a: np.ndarray | None) -> bool:
    return a is not None and bool(np.isfinite(a).any())


def _line(ax, x, y, scale=1.0, max_points=MAX_POINTS, **kw):
    """Plot ``y * scale`` against ``x`` (decimated); returns the Line2D or None if ``y`` is None."""
    if y is None:
        return None
    xd, yd = decimate(x, y * scale, max_points)
    (ln,) = ax.plot(xd, yd, **kw)
    return ln


def _legend(ax, *axes, **kw):
    """One legend for ``ax`` and its twin axes, outside the plot area on the right.

    Legends inside the axes hide data of dense runs; outside, they sit right of the twin axis'
    tick labels (``tight_layout`` makes room for them).
    """
    handles, labels = [], []
    for a in (ax, *axes):
        h, lab = a.get_legend_handles_labels()
        handles += h
        labels += lab
    if handles:
        gap = 60 if axes else 6                   # points: clear the twin axis' ticks and label
        kw.setdefault("loc", "upper left")
        kw.setdefault("bbox_to_anchor", (1.0, 1.0))
        kw.setdefault("bbox_transform", offset_copy(ax.transAxes, fig=ax.figure, x=gap, units="points"))
        kw.setdefault("fontsize", 8)
        kw.setdefault("framealpha", 0.9)
        kw.setdefault("borderaxespad", 0.0)
        ax.legend(handles, labels, **kw)


def _align_zero(ax1, ax2):
    """Rescale two y axes so that zero is at the same height on both (signed force vs power)."""
    (a1, b1), (a2, b2) = ax1.get_ylim(), ax2.get_ylim()
    if not (a1 <= 0 <= b1 and a2 <= 0 <= b2) or b1 <= 0 or b2 <= 0:
        return
    r = max(-a1 / b1, -a2 / b2)                    # depth below zero relative to height above
    ax1.set_ylim(-r * b1, b1)
    ax2.set_ylim(-r * b2, b2)


def _twin(ax, color):
    tw = ax.twinx()
    tw.tick_params(axis="y", colors=color)
    tw.yaxis.label.set_color(color)
    return tw


def _shade_off(ax, t, flag, label="engine off", max_spans=500):
    """Grey background where ``flag`` < 0.5 (e.g. engine stopped)."""
    if flag is None or not np.isfinite(flag).any():
        return
    off = np.nan_to_num(flag, nan=1.0) < 0.5
    if not off.any():
        return
    d = np.diff(off.astype(np.int8), prepend=0, append=0)
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    if starts.size > max_spans:
        return
    for k, (i, j) in enumerate(zip(starts, ends)):
        ax.axvspan(t[i], t[j], color="0.9", zorder=0, lw=0, label=label if k == 0 else None)


def _new_figure(n_panels: int, size: tuple[float, float]):
    fig = Figure(figsize=size, dpi=DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_panels, 1, sharex=True, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, alpha=0.4)
    return fig, axes


def save_figure(fig: Figure, path) -> Path:
    """Lay out, write (creating the folder) and release ``fig``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    fig.clear()
    return path


def _n(series: Mapping[str, np.ndarray], key: str) -> int:
    if key not in series:
        raise KeyError(f"series lacks the channel {key!r}")
    return int(np.asarray(series[key]).size)


# ------------------------------------------------------------------------------------------ duty
def plot_duty(series: Mapping[str, np.ndarray], path, *, title: str | None = None,
              max_points: int = MAX_POINTS) -> Path:
    """The duty over distance, like Fig. 24 of the paper; writes a PNG to ``path`` and returns it.

    Panels against ``s_m`` in km: (1) static speed limit ``v_limit_mps`` and real speed ``v_mps``
    in km/h, stops as blue dots at v = 0; (2) ``grade_permille``; (3) ``F_run_N + F_grade_N`` in
    kN; (4) ``mass_kg`` in t. Samples are drawn in time order, so while the train stands (``s``
    constant) a change of mass or of the limit is a vertical step at the stop. The speed limit,
    which the simulator logs as 0 while standing, is masked there so that it does not dip to zero
    at every stop. The piecewise-constant quantities are drawn as steps (``steps-pre``: the value
    logged at the end of a step holds over that step).
    """
    n = _n(series, "s_m")
    s_km = _arr(series, "s_m", n) / 1000.0
    v = _arr(series, "v_mps", n)
    if v is None:
        raise KeyError("series lacks the channel 'v_mps'")
    v_lim = _arr(series, "v_limit_mps", n)
    grade = _arr(series, "grade_permille", n)
    f_run = _arr(series, "F_run_N", n)
    f_grade = _arr(series, "F_grade_N", n)
    mass = _arr(series, "mass_kg", n)
    i0, i1 = stops(v)

    fig, (ax_v, ax_g, ax_f, ax_m) = _new_figure(4, (11.0, 9.0))
    step = dict(drawstyle="steps-pre", max_points=max_points)

    if v_lim is not None:
        v_lim = np.where(np.abs(v) <= V_STAND_MPS, np.nan, v_lim)
        _line(ax_v, s_km, v_lim, KMH, color=C_LIMIT, lw=1.2, ls="--", label="static speed limit", **step)
    _line(ax_v, s_km, v, KMH, max_points=max_points, color=C_V, lw=1.2, label="real speed")
    if i0.size:
        ax_v.plot(s_km[i0], np.zeros(i0.size), "o", color=C_STOP, ms=5, clip_on=False, zorder=5,
                  label=f"stops ({i0.size})")
    ax_v.set_ylabel("speed [km/h]")
    ax_v.set_ylim(bottom=0)
    ax_v.set_title("speed profile")
    _legend(ax_v)

    _line(ax_g, s_km, grade, color="tab:green", lw=1.2, label="effective grade", **step)
    ax_g.axhline(0.0, color="0.5", lw=0.6)
    ax_g.set_ylabel("grade [‰]")
    ax_g.set_title("track grade (in the direction of travel, > 0 uphill)")
    if _has_data(grade) and np.nanmax(np.abs(grade)) < 0.5:
        ax_g.set_ylim(-1, 1)                      # flat track: do not magnify round-off

    if f_run is not None or f_grade is not None:
        f_sum = (np.zeros(n) if f_run is None else f_run) + (np.zeros(n) if f_grade is None else f_grade)
        _line(ax_f, s_km, f_sum, 1e-3, color="tab:orange", lw=1.2, label="running + grade resistance",
              **step)
        ax_f.axhline(0.0, color="0.5", lw=0.6)
    ax_f.set_ylabel("force [kN]")
    ax_f.set_title("sum of running and grade resistance of the train")

    _line(ax_m, s_km, mass, 1e-3, color="tab:gray", lw=1.4, label="locomotive + wagons", **step)
    ax_m.set_ylabel("mass [t]")
    ax_m.set_ylim(bottom=0)
    ax_m.set_title("train weight")
    ax_m.set_xlabel("distance travelled s [km]")
    if n:
        ax_m.set_xlim(np.nanmin(s_km), max(np.nanmax(s_km), np.nanmin(s_km) + 1e-3))

    sup = title or "Duty over distance"
    if n:
        sup += f"  —  {s_km[-1]:.2f} km, {i0.size} stops"
    fig.suptitle(sup)
    return save_figure(fig, path)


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
    n = _n(series, "t_s")
    t = _arr(series, "t_s", n) / 60.0
    g = lambda name: _arr(series, name, n)        # noqa: E731
    soc = g("soc")
    has_batt = _has_data(soc)
    n_panels = 6 if has_batt else 5
    fig, axes = _new_figure(n_panels, (11.0, 12.0 if has_batt else 10.5))
    ax_v, ax_f, ax_e = axes[:3]
    ax_b = axes[3] if has_batt else None
    ax_dc, ax_fuel = axes[-2:]
    L = dict(max_points=max_points)

    # (1) drive cycle
    v_lim = g("v_limit_mps")
    v = g("v_mps")
    if v_lim is not None and v is not None:
        v_lim = np.where(np.abs(v) <= V_STAND_MPS, np.nan, v_lim)
    _line(ax_v, t, v_lim, KMH, color=C_LIMIT, lw=0.8, alpha=0.6, label="static limit", **L)
    _line(ax_v, t, g("v_demand_mps"), KMH, color=C_REQ, lw=1.0, ls="--", label="demand", **L)
    _line(ax_v, t, v, KMH, color=C_V, lw=1.2, label="real", **L)
    ax_v.set_ylabel("speed [km/h]")
    ax_v.set_ylim(bottom=0)
    ax_v.set_title("drive cycle")
    _legend(ax_v)

    # (2) tractive effort, power at the wheels
    _line(ax_f, t, g("F_req_N"), 1e-3, color=C_REQ, lw=1.0, ls="--", label="F requested", **L)
    _line(ax_f, t, g("F_trac_N"), 1e-3, color=C_TRAC, lw=1.2, label="F traction motors", **L)
    _line(ax_f, t, g("F_mech_N"), 1e-3, color=C_MECH, lw=1.0, label="F mechanical brake", **L)
    ax_f.axhline(0.0, color="0.5", lw=0.6)
    ax_f.set_ylabel("force [kN]")
    tw = _twin(ax_f, C_WHEEL)
    _line(tw, t, g("P_wheel_W"), 1e-3, color=C_WHEEL, lw=0.9, alpha=0.8, label="P wheel", **L)
    tw.set_ylabel("wheel power [kW]")
    _align_zero(ax_f, tw)
    ax_f.set_title("tractive effort and power at the wheels")
    _legend(ax_f, tw)

    # (3) diesel engine
    _shade_off(ax_e, t, g("engine_on"))
    _line(ax_e, t, g("P_eng_req_W"), 1e-3, color=C_REQ, lw=1.0, ls="--", label="P required", **L)
    _line(ax_e, t, g("P_eng_W"), 1e-3, color=C_ENG, lw=1.2, label="P actual", **L)
    ax_e.set_ylabel("engine power [kW]")
    tw = _twin(ax_e, C_NENG)
    n_req = g("n_eng_req_rpm")
    if _has_data(n_req):
        _line(tw, t, n_req, color=C_NENG, lw=0.8, ls=":", label="speed demand", **L)
    _line(tw, t, g("n_eng_rpm"), color=C_NENG, lw=1.0, label="engine speed", **L)
    tw.set_ylabel("engine speed [rpm]")
    tw.set_ylim(bottom=0)
    ax_e.set_title("diesel engine power and speed")
    _legend(ax_e, tw)

    # (4) battery
    if has_batt:
        p_dis, p_ch = g("P_batt_dis_max_W"), g("P_batt_ch_max_W")
        if _has_data(p_dis):
            _line(ax_b, t, p_dis, 1e-3, color="0.55", lw=0.8, ls=":", label="discharge limit", **L)
        if _has_data(p_ch):
            _line(ax_b, t, -p_ch, 1e-3, color="0.55", lw=0.8, ls="-.", label="charge limit", **L)
        _line(ax_b, t, g("P_batt_W"), 1e-3, color=C_BATT, lw=1.2, label="P battery (>0 discharge)", **L)
        ax_b.axhline(0.0, color="0.5", lw=0.6)
        ax_b.set_ylabel("battery power [kW]")
        tw = _twin(ax_b, C_SOC)
        _line(tw, t, soc, 100.0, color=C_SOC, lw=1.4, label="battery SOC", **L)
        tw.set_ylabel("SOC [%]")
        ax_b.set_title("battery power and state of charge")
        _legend(ax_b, tw)

    # (5) DC bus
    _line(ax_dc, t, g("P_trac_dc_req_W"), 1e-3, color=C_REQ, lw=1.0, ls="--", label="traction required", **L)
    _line(ax_dc, t, g("P_trac_dc_W"), 1e-3, color=C_TRAC, lw=1.2, label="traction available", **L)
    _line(ax_dc, t, g("P_gen_dc_W"), 1e-3, color=C_ENG, lw=1.1, label="ENG (generator set)", **L)
    if has_batt:
        _line(ax_dc, t, g("P_batt_W"), 1e-3, color=C_BATT, lw=1.1, label="ES (battery)", **L)
    _line(ax_dc, t, g("P_aux_W"), 1e-3, color=C_AUX, lw=0.9, label="auxiliaries", **L)
    p_res = g("P_res_W")
    if _has_data(p_res) and np.nanmax(np.abs(p_res)) > 0:
        _line(ax_dc, t, p_res, 1e-3, color=C_RES, lw=0.9, label="braking resistor", **L)
    ax_dc.axhline(0.0, color="0.5", lw=0.6)
    ax_dc.set_ylabel("DC-bus power [kW]")
    ax_dc.set_title("DC-bus power split (engine ENG / energy storage ES)" if has_batt
                    else "DC-bus power split (engine ENG, no energy storage)")
    _legend(ax_dc)

    # (6) fuel
    fuel = g("fuel_kg")
    _line(ax_fuel, t, fuel, color=C_FUEL, lw=1.4, label="cumulative fuel", **L)
    ax_fuel.set_ylabel("fuel [kg]")
    ax_fuel.set_ylim(bottom=0)
    rho = float(fuel_density_kg_per_l)
    sec = ax_fuel.secondary_yaxis("right", functions=(lambda kg: kg / rho, lambda l: l * rho))
    sec.set_ylabel(f"fuel [l]  (ρ = {rho:g} kg/l)")
    ax_fuel.set_title("fuel consumption")
    ax_fuel.set_xlabel("time [min]")
    if n:
        span = max(t[-1] - t[0], 1e-3)
        ax_fuel.set_xlim(0.0 if 0.0 <= t[0] <= 0.02 * span else t[0], t[0] + span)

    sup = title or "Run over time"
    if n:
        sup += f"  —  {t[-1] - t[0]:.1f} min"
        s = g("s_m")
        if _has_data(s):
            sup += f", {np.nanmax(s) / 1000:.2f} km"
        if _has_data(fuel):
            f_end = fuel[np.isfinite(fuel)][-1]
            sup += f", fuel {f_end:.1f} kg = {f_end / rho:.1f} l"
        if not has_batt:
            sup += "  (no battery)"
    fig.suptitle(sup)
    return save_figure(fig, path)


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
