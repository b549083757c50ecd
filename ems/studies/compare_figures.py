"""Figures of ``ems compare`` (``ems.studies.compare``): over the duties, and per duty.

Over the duties: fuel at the start SOC per strategy (bars, the lower bound marked on each duty), the
gap of every strategy to the bound, and the gap ladder of every duty (``ladder_figure``). Per duty: the SOC of every strategy overlaid (the NLP's and the DP's
planned SOC dashed); the engine's operating points on its fuel map (BSFC contours, full-load torque and
the optimal operating line, as the paper's Figs. 10 and 12), one panel per engine; the battery's
operating points (terminal power against SOC with the power limits); the power split on the DC bus over
time for the best and the worst strategy with a battery.

Only ``matplotlib.figure.Figure`` with an Agg canvas (no pyplot, no global state), as ``ems.studies.plots``.
"""
from __future__ import annotations

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import ScalarFormatter

from ems.studies.plots import decimate, save_figure
from sim import xp_numpy
from sim.backend import on as on_backend
from sim.components import battery as bat_eq
from sim.components import engine as eng_eq
from sim.components import generator as gen_eq

COLOURS = {"conventional": "tab:gray", "diesel-preferred": "tab:orange", "battery-preferred": "tab:green",
           "mpc": "tab:purple", "mpc-schedule": "tab:pink", "mpc-none": "tab:olive", "nlp": "tab:blue",
           "dp": "tab:red", "bound": "black", "ecms": "tab:cyan", "a-ecms": "tab:brown"}
RPM_PER_RADPS = 30.0 / np.pi
SCATTER_POINTS = 4000   # operating points drawn per strategy (a stride over the 1-s series)


def _figure(size, rows=1, cols=1, **kw):
    fig = Figure(figsize=size, dpi=110)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, cols, squeeze=False, **kw)


def _rows(table, strategy):
    """``strategy``'s row in every duty (None where it did not run or failed)."""
    out = []
    for d in table["duties"]:
        r = next((r for r in d["rows"] if r["strategy"] == strategy), None)
        out.append(r if r is not None and r.get("fuel_soc_corrected_kg") is not None else None)
    return out


def _bars_per_duty(table, key, fmt):
    """A figure with one group of bars per duty, one bar per strategy (the bound excepted) of ``row[key]``;
    returns (figure, axes, the values drawn)."""
    duties = [d["duty"] for d in table["duties"]]
    strategies = [s for s in table["setup"]["strategies"] if s != "bound"]
    fig, ax = _figure((max(7.0, 1.6 * len(duties) + 3.0), 4.8))
    ax = ax[0, 0]
    x = np.arange(len(duties))
    width = 0.8 / max(len(strategies), 1)
    drawn = []
    for k, s in enumerate(strategies):
        vals = [np.nan if r is None or r.get(key) is None else r[key] for r in _rows(table, s)]
        bars = ax.bar(x + (k - (len(strategies) - 1) / 2) * width, vals, width, label=s, color=COLOURS.get(s))
        ax.bar_label(bars, labels=["" if np.isnan(v) else fmt.format(v) for v in vals], fontsize=6, padding=1)
        drawn += [v for v in vals if not np.isnan(v)]
    ax.set_xticks(x, duties)
    ax.grid(True, axis="y", alpha=0.4)
    return fig, ax, drawn


def fuel_bars(path, table):
    """Fuel at the start SOC per strategy and duty; the lower bound a black line across each duty."""
    fig, ax, _ = _bars_per_duty(table, "fuel_soc_corrected_kg", "{:.1f}")
    for i, d in enumerate(table["duties"]):
        if d["bound_kg"] is not None:
            ax.hlines(d["bound_kg"], i - 0.45, i + 0.45, color="black", lw=2.0,
                      label="lower bound" if i == 0 else None)
    ax.set_ylabel("fuel at the start SOC [kg]")
    ax.set_title("Fuel per strategy and duty, with the lower bound")
    _legend_below(ax)
    return save_figure(fig, path)


def gap_bars(path, table):
    """Gap of every strategy to the lower bound [%] per duty."""
    fig, ax, drawn = _bars_per_duty(table, "gap_bound_pct", "{:.0f}")
    if drawn and min(drawn) > 0:  # the bound is below every run: a log scale shows 3 % and 300 % at once
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.set_ylabel("gap to the lower bound [%] (log scale)")
    else:  # a run at or below the bound (it should not happen; the table says where)
        ax.set_yscale("symlog", linthresh=10.0)
        ax.set_ylabel("gap to the lower bound [%] (log above 10 %)")
    ax.set_title("How far each strategy is from what no strategy can beat")
    _legend_below(ax)
    return save_figure(fig, path)


def ladder_figure(path, table):
    """The gap ladder of every duty (``ems.studies.ladder``): each rung's gap to the bound [%], one line per
    duty, rungs in their order from the bound to the best rule."""
    rungs = ("bound", "dp model", "dp replayed", "nlp replayed", "mpc", "mpc schedule", "mpc none", "best rule")
    fig, ax = _figure((9.0, 4.8))
    ax = ax[0, 0]
    for d in table["duties"]:
        pts = [(rungs.index(r["rung"]), r["gap_bound_pct"]) for r in d.get("ladder", []) if r["gap_bound_pct"] is not None]
        if pts:
            x, y = zip(*pts, strict=True)
            ax.plot(x, y, marker="o", lw=1.2, label=d["duty"])
    ax.set_xticks(range(len(rungs)), rungs)
    ax.axhline(0.0, color="black", lw=1.0)
    ax.set_ylabel("fuel above the lower bound [%]")
    ax.set_title("Where fuel goes: from what no split can beat to what the strategies burn")
    ax.grid(True, alpha=0.4)
    _legend_below(ax)
    return save_figure(fig, path)


def _legend_below(ax):
    ax.legend(fontsize=8, ncols=5, loc="upper center", bbox_to_anchor=(0.5, -0.1), frameon=False)


def soc_overlay(path, duty, series, plans):
    """SOC over time of every strategy with a battery; planned SOC of the optimisers dashed."""
    fig, ax = _figure((10.0, 4.5))
    ax = ax[0, 0]
    for s, ser in series.items():
        if np.all(np.isnan(ser["soc"])):
            continue
        t, soc = decimate(ser["t_s"] / 60.0, 100.0 * ser["soc"])
        ax.plot(t, soc, lw=1.0, color=COLOURS.get(s), label=s)
    for s, (t, soc) in plans.items():
        ax.plot(t / 60.0, 100.0 * soc, lw=0.9, ls="--", color=COLOURS.get(s), alpha=0.8, label=f"{s} plan")
    ax.set_xlabel("time [min]")
    ax.set_ylabel("SOC [%]")
    ax.set_title(f"{duty}: state of charge of every strategy")
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize=8, ncols=3)
    return save_figure(fig, path)


def bsfc_grid(engine, n_speed=120, n_torque=120):
    """BSFC [g/kWh] of the engine's fuel map on a grid (NaN above the full-load torque): speeds [rpm],
    torques [N m], bsfc [n_torque, n_speed] for a contour plot."""
    w = np.linspace(engine.fuel_speed_radps[0], engine.fuel_speed_radps[-1], n_speed)
    m_max = on_backend(eng_eq.max_torque_Nm, xp_numpy)(w, engine)   # eq. 2, the rated-power cap included
    m = np.linspace(0.05 * m_max.max(), m_max.max(), n_torque)
    rate = np.empty((n_torque, n_speed))
    for j in range(n_speed):  # bilinear on the map: speed first, then torque
        row = np.array([np.interp(w[j], engine.fuel_speed_radps, engine.fuel_rate_kgps[:, i])
                        for i in range(len(engine.fuel_torque_Nm))])
        rate[:, j] = np.interp(m, engine.fuel_torque_Nm, row)
    bsfc = rate / (m[:, None] * w[None, :]) * 3.6e9
    bsfc[m[:, None] > m_max[None, :] + 1e-9] = np.nan
    return w * RPM_PER_RADPS, m, bsfc


def _stride(n, most=SCATTER_POINTS):
    return max(1, n // most)


def operating_line_torque_Nm(vehicle):
    """The optimal operating line (Fig. 12) as engine speed [rad/s] and torque [N m]: the generator's torque
    (its inverted map, ``sim.components.generator``) at each electric output of the line."""
    eng = vehicle.engine
    w = np.asarray(eng.oline_speed_radps)
    torque = on_backend(gen_eq.torque_for_power_Nm, xp_numpy)(w, np.asarray(eng.oline_power_W), vehicle.generator)
    return w, torque


def engine_points(path, duty, series, engines: dict):
    """Engine operating points (speed, torque while running) of every strategy on its engine's fuel map.
    ``engines``: panel title -> (vehicle, strategies running its engine)."""
    fig, axes = _figure((6.0 * len(engines), 5.0), 1, len(engines))
    for ax, (name, (vehicle, strategies)) in zip(axes[0], engines.items()):
        eng = vehicle.engine
        rpm, trq, bsfc = bsfc_grid(eng)
        lo = np.nanmin(bsfc)
        cs = ax.contour(rpm, trq, bsfc, levels=lo * np.array([1.01, 1.03, 1.06, 1.1, 1.2, 1.35, 1.6, 2.0, 3.0]),
                        colors="0.55", linewidths=0.7)
        ax.clabel(cs, fontsize=6, fmt="%.0f")
        w = np.linspace(eng.idle_speed_radps, eng.max_speed_radps, 200)
        ax.plot(w * RPM_PER_RADPS, on_backend(eng_eq.max_torque_Nm, xp_numpy)(w, eng), color="black", lw=1.3,
                label="full-load torque")
        w_line, m_line = operating_line_torque_Nm(vehicle)
        ax.plot(w_line * RPM_PER_RADPS, m_line, color="0.2", ls="--", lw=1.0, label="optimal operating line (Fig. 12)")
        for s in strategies:
            ser = series.get(s)
            if ser is None:
                continue
            on = ser["engine_on"] > 0.5
            k = _stride(int(on.sum()))
            ax.scatter(ser["n_eng_rpm"][on][::k], ser["M_eng_Nm"][on][::k], s=5, alpha=0.35,
                       color=COLOURS.get(s), label=s)
        ax.set_xlim(rpm[0] * 0.95, rpm[-1] * 1.02)
        ax.set_ylim(0.0, 1.08 * float(np.max(eng.maxtrq_Nm)))
        ax.set_xlabel("engine speed [rpm]")
        ax.set_ylabel("engine torque [N m]")
        ax.set_title(f"{duty}: {name}, operating points on BSFC [g/kWh] (Fig. 10)", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="lower right", markerscale=2.5)
    return save_figure(fig, path)


def battery_points(path, duty, series, battery, dt_s):
    """Battery terminal power against SOC of every strategy with a battery, with its power limits for a
    step of ``dt_s`` (``sim.components.battery.power_limits_W``) over the SOC window."""
    fig, ax = _figure((8.0, 5.0))
    ax = ax[0, 0]
    grid = np.linspace(battery.soc_min, battery.soc_max, 400)
    p_dis, p_ch = on_backend(bat_eq.power_limits_W, xp_numpy)(grid, dt_s, battery)
    ax.plot(100.0 * grid, p_dis / 1e3, color="black", lw=1.0, label="power limits")
    ax.plot(100.0 * grid, -p_ch / 1e3, color="black", lw=1.0)
    for s, ser in series.items():
        if np.all(np.isnan(ser["soc"])):
            continue
        soc = 100.0 * ser["soc"]
        k = _stride(len(soc))
        moving = np.abs(ser["P_batt_W"]) > 1.0
        ax.scatter(soc[moving][::k], ser["P_batt_W"][moving][::k] / 1e3, s=5, alpha=0.35, color=COLOURS.get(s),
                   label=s)
    ax.axhline(0.0, color="0.3", lw=0.6)
    ax.set_xlabel("SOC [%]")
    ax.set_ylabel("battery terminal power [kW] (> 0 discharge)")
    ax.set_title(f"{duty}: battery operating points")
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize=8, markerscale=2.5)
    return save_figure(fig, path)


def power_split(path, duty, series, best, worst):
    """DC-bus power split over time (generator set, battery, traction, resistor) of two strategies."""
    shown = [s for s in dict.fromkeys([best, worst]) if s in series]
    fig, axes = _figure((11.0, 3.4 * max(1, len(shown))), max(1, len(shown)), 1, sharex=True)
    for ax, s in zip(axes[:, 0], shown):
        ser = series[s]
        t = ser["t_s"] / 60.0
        for name, label, colour in (("P_trac_dc_W", "traction (DC)", "0.4"), ("P_gen_dc_W", "generator set", "tab:orange"),
                                    ("P_batt_W", "battery", "tab:green"), ("P_res_W", "braking resistor", "tab:red")):
            x, y = decimate(t, ser[name] / 1e3)
            ax.plot(x, y, lw=0.7, color=colour, label=label)
        tag = "best" if s == best else "worst"
        ax.set_title(f"{duty}: {s} ({tag} of the strategies with a battery), "
                     f"fuel {ser['fuel_kg'][-1]:.2f} kg", fontsize=9)
        ax.set_ylabel("power [kW]")
        ax.grid(True, alpha=0.4)
        ax.legend(fontsize=7, ncols=4, loc="upper right")
    axes[-1, 0].set_xlabel("time [min]")
    return save_figure(fig, path)
