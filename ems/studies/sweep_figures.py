"""Figures of ``ems sweep`` (``ems.studies.sweep``), from the fuel over all duties of each scenario and strategy
(``ems.studies.sweep.totals``, at the start SOC):

* ``fuel_vs_battery.png``: fuel against the installed battery energy, one line per engine and strategy
  (the bound black); a scenario above the 74 t limit is marked with a cross;
* ``pareto.png``: fuel against installed battery energy of every scenario, per strategy, with the Pareto
  front (no other scenario has less fuel with no more battery) drawn as a step line;
* ``gap_vs_battery.png``: the gap of each rule (every strategy but the bound) to the bound across sizes;

and with ``--objective cost`` (``write_cost_figures``, from ``ems.studies.sweep_cost.cost_result``):

* ``cost_of_ownership.png``: the cost of ownership per year against the swept size (installed battery
  energy, else the engine's rated power, else the first swept field), one line per strategy (and engine or
  other swept value), each strategy's optimum starred; beside it, the best strategy's cost in its parts
  (capital annuity, operating cost, battery replacements), which shows what moves the optimum;
* ``cost_pareto.png``: capital cost against running cost per year of every scenario per strategy, the front
  as a step line, each point labelled with its size, and the line of equal cost of ownership through the best
  optimum (slope -1 / annuity factor: where it touches the front is the optimum).

Only ``matplotlib.figure.Figure`` with an Agg canvas (no pyplot), as ``ems.studies.compare_figures``.
"""
from __future__ import annotations

from pathlib import Path

from ems.studies.compare_figures import COLOURS, _figure
from ems.studies.plots import save_figure
from ems.studies.sweep_cost import pareto_front

MARKERS = "osD^v<>ph*"




def _lines(ax, tot, strategies, value, engines):
    for s in strategies:
        for i, eng in enumerate(engines):
            pts = sorted((t["installed_kWh"], t[value], t["over_mass_limit"]) for t in tot
                         if t["strategy"] == s and t["engine_model"] == eng and t[value] is not None)
            if not pts:
                continue
            ls = "--" if s == "bound" else "-"
            ax.plot([p[0] for p in pts], [p[1] for p in pts], ls, marker=MARKERS[i % len(MARKERS)], ms=4,
                    color=COLOURS.get(s, "tab:brown"), label=f"{s}, {eng}" if len(engines) > 1 else s)
            over = [p for p in pts if p[2]]
            if over:
                ax.plot([p[0] for p in over], [p[1] for p in over], "x", color="red", ms=9, mew=1.5)


def _legend(ax):
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))


def write_figures(tot, strategies, out) -> list[str]:
    """The figures of a sweep from its totals per scenario and strategy (``ems.studies.sweep.totals``)."""
    if not tot:
        return []
    out = Path(out)
    engines = list(dict.fromkeys(t["engine_model"] for t in tot))
    written = []
    over_note = " (x: above 74 t)" if any(t["over_mass_limit"] for t in tot) else ""

    fig, ax = _figure((10, 4.8))
    _lines(ax[0, 0], tot, strategies, "fuel_kg", engines)
    ax[0, 0].set(xlabel="installed battery energy [kWh]", ylabel="fuel at the start SOC [kg]",
                 title="Fuel against battery size" + over_note)
    ax[0, 0].grid(alpha=0.3)
    _legend(ax[0, 0])
    written.append(str(save_figure(fig, out / "fuel_vs_battery.png")))

    fig, ax = _figure((10, 4.8))
    a = ax[0, 0]
    for s in strategies:
        pts = [(t["installed_kWh"], t["fuel_kg"]) for t in tot if t["strategy"] == s and t["fuel_kg"] is not None]
        if not pts:
            continue
        c = COLOURS.get(s, "tab:brown")
        a.scatter([p[0] for p in pts], [p[1] for p in pts], s=14, color=c, alpha=0.5)
        front = pareto_front(pts)
        a.step([p[0] for p in front], [p[1] for p in front], where="post", color=c, lw=1.5, label=f"{s}: front")
    a.set(xlabel="installed battery energy [kWh]", ylabel="fuel at the start SOC [kg]",
          title="Pareto front: fuel against installed battery energy")
    a.grid(alpha=0.3)
    _legend(a)
    written.append(str(save_figure(fig, out / "pareto.png")))

    rules = [s for s in strategies if s != "bound"]
    if "bound" in strategies and rules:
        fig, ax = _figure((10, 4.8))
        _lines(ax[0, 0], tot, rules, "gap_bound_pct", engines)
        ax[0, 0].set(xlabel="installed battery energy [kWh]", ylabel="gap to the lower bound [%]",
                     title="Gap of the strategies to the bound across sizes" + over_note)
        ax[0, 0].grid(alpha=0.3)
        _legend(ax[0, 0])
        written.append(str(save_figure(fig, out / "gap_vs_battery.png")))
    return written


def _size_axis(axes):
    """(key of the cost rows, axis label, unit) of the figures' x: the installed battery energy when it is
    swept (or nothing is), else the engine's rated power, else the first swept field."""
    from ems.studies.scenario import ENGINE
    if not axes or "battery.capacity_kWh" in axes:
        return "installed_kWh", "installed battery energy [kWh]", "kWh"
    if ENGINE in axes:
        return "engine_kW", "engine rated power [kW]", "kW"
    return axes[0], axes[0], ""


def _groups(rows, axes, x_key):
    """The rows by the swept values other than the x axis (label -> rows); one group without other axes."""
    from ems.studies.scenario import ENGINE
    others = [p for p in axes if p != x_key and not (x_key == "installed_kWh" and p == "battery.capacity_kWh")
              and not (x_key == "engine_kW" and p == ENGINE)]
    groups: dict = {}
    for r in rows:
        label = ", ".join(f"{r.get(p)}" if p == ENGINE else f"{p.split('.')[-1]}={r.get(p):g}" for p in others)
        groups.setdefault(label, []).append(r)
    return groups


def _size(x) -> str:
    """A size as a label: whole units from 10 on (103.472 kWh is "103"), else 3 significant digits."""
    return f"{x:.0f}" if abs(x) >= 10 else f"{x:.3g}"


def write_cost_figures(costs: dict, axes, out) -> list[str]:
    """``cost_of_ownership.png`` and ``cost_pareto.png`` (module docstring) of ``costs``
    (``ems.studies.sweep_cost.cost_result``), in kEUR."""
    own = [r for r in costs["cost_of_ownership"] if r.get("cost_of_ownership_per_year_eur") is not None]
    if not own:
        return []
    out = Path(out)
    x_key, x_label, x_unit = _size_axis(axes)
    strategies = list(dict.fromkeys(r["strategy"] for r in own))
    optimal = {o["strategy"]: o for o in costs["cost_optimal"]}
    best = next((o for o in costs["cost_optimal"] if o["best"]), None)
    k = 1e-3   # EUR -> kEUR
    written = []

    fig, ax = _figure((12, 4.8), cols=2, gridspec_kw={"width_ratios": [1.25, 1]})
    a = ax[0, 0]
    for s in strategies:
        groups = _groups([r for r in own if r["strategy"] == s], axes, x_key)
        for i, (label, rs) in enumerate(groups.items()):
            rs = sorted(rs, key=lambda r: r[x_key])
            a.plot([r[x_key] for r in rs], [k * r["cost_of_ownership_per_year_eur"] for r in rs], "-",
                   marker=MARKERS[i % len(MARKERS)], ms=4, color=COLOURS.get(s, "tab:brown"),
                   label=f"{s}, {label}" if label else s)
            over = [r for r in rs if r.get("over_mass_limit")]
            if over:
                a.plot([r[x_key] for r in over], [k * r["cost_of_ownership_per_year_eur"] for r in over], "x",
                       color="red", ms=9, mew=1.5)
        o = optimal.get(s)
        if o is not None:
            row = next(r for r in own if r["scenario_id"] == o["scenario_id"] and r["strategy"] == s)
            other = next(iter(_groups([row], axes, x_key)))
            a.plot([o[x_key]], [k * o["cost_of_ownership_per_year_eur"]], "*", ms=15, mec="black", mew=0.8,
                   color=COLOURS.get(s, "tab:brown"), zorder=5,
                   label=f"{s} optimum: {_size(o[x_key])} {x_unit}{', ' + other if other else ''}, "
                         f"{k * o['cost_of_ownership_per_year_eur']:.1f} kEUR/yr")
    a.set(xlabel=x_label, ylabel="cost of ownership [kEUR/year]",
          title="Cost of ownership per year (capital annuity + running cost)"
                + ("\n(x: above 74 t, not eligible)" if any(r.get("over_mass_limit") for r in own) else ""))
    a.grid(alpha=0.3)
    a.legend(fontsize=7, loc="best")

    b = ax[0, 1]
    if best is not None:
        rs = [r for r in own if r["strategy"] == best["strategy"]]
        groups = _groups(rs, axes, x_key)
        label, rs = next((g for g in groups.items() if any(r["scenario_id"] == best["scenario_id"] for r in g[1])),
                         next(iter(groups.items())))
        rs = sorted(rs, key=lambda r: r[x_key])
        xs = [r[x_key] for r in rs]
        parts = (("capital_per_year_eur", "capital annuity", "tab:blue"),
                 ("operating_cost_per_year_eur", "fuel, maintenance, CO2, grid", "tab:orange"),
                 ("battery_replacement_per_year_eur", "battery replacements", "tab:green"))
        bottom = [0.0] * len(rs)
        for key, name, colour in parts:
            vals = [k * r[key] for r in rs]
            b.bar(range(len(rs)), vals, bottom=bottom, color=colour, alpha=0.8, label=name, width=0.7)
            bottom = [u + v for u, v in zip(bottom, vals)]
        for i, r in enumerate(rs):
            life = r.get("battery_life_years")
            b.annotate(f"{k * r['cost_of_ownership_per_year_eur']:.0f}" + ("" if life is None else f"\n{life:.1f} y"),
                       (i, bottom[i]), ha="center", va="bottom", fontsize=6.5, xytext=(0, 2), textcoords="offset points")
        b.set_xticks(range(len(rs)), [_size(x) for x in xs], fontsize=7)
        for tick, r in zip(b.get_xticklabels(), rs):
            if r.get("over_mass_limit"):
                tick.set_color("red")
        b.set_ylim(0, 1.38 * max(bottom))      # room for the labels and, above them, the legend
        b.set(xlabel=x_label, ylabel="[kEUR/year]",
              title=f"Its parts: {best['strategy']}{', ' + label if label else ''}\n(labels: total, battery life"
                    + ("; red: above 74 t)" if any(r.get("over_mass_limit") for r in rs) else ")"))
        b.legend(fontsize=7, loc="upper center", ncol=2)
        b.grid(alpha=0.3, axis="y")
    written.append(str(save_figure(fig, out / "cost_of_ownership.png")))

    fig, ax = _figure((10, 5.2))
    a = ax[0, 0]
    front = costs["pareto"]
    for s in strategies:
        c = COLOURS.get(s, "tab:brown")
        rs = [r for r in own if r["strategy"] == s]
        a.scatter([k * r["capital_cost_eur"] for r in rs], [k * r["running_cost_per_year_eur"] for r in rs], s=18,
                  color=c, alpha=0.6)
        over = [r for r in rs if r.get("over_mass_limit")]
        if over:
            a.plot([k * r["capital_cost_eur"] for r in over], [k * r["running_cost_per_year_eur"] for r in over], "x",
                   color="red", ms=9, mew=1.5)
        f = sorted((r for r in front if r["strategy"] == s), key=lambda r: r["capital_cost_eur"])
        if f:
            a.step([k * r["capital_cost_eur"] for r in f], [k * r["running_cost_per_year_eur"] for r in f],
                   where="post", color=c, lw=1.5, marker="o", ms=5, mfc="none", label=f"{s}: front")
        o = optimal.get(s)
        if o is not None:
            a.plot([k * o["capital_cost_eur"]], [k * o["running_cost_per_year_eur"]], "*", ms=15, color=c,
                   mec="black", mew=0.8, zorder=5, label=f"{s}: least cost of ownership")
    labelled = {}
    for r in own:   # each scenario's size once, beside its lowest point
        if r["scenario_id"] not in labelled or r["running_cost_per_year_eur"] < labelled[r["scenario_id"]][1]:
            labelled[r["scenario_id"]] = (r["capital_cost_eur"], r["running_cost_per_year_eur"], r[x_key])
    for cx, ry, x in labelled.values():
        a.annotate(_size(x), (k * cx, k * ry), fontsize=6.5, xytext=(4, -10), textcoords="offset points")
    a.margins(0.08)
    ylim = a.get_ylim()
    if best is not None and best.get("capital_per_year_eur") and best["capital_cost_eur"]:
        a_f = best["capital_per_year_eur"] / best["capital_cost_eur"]      # the annuity factor [1/year]
        xs = [min(k * r["capital_cost_eur"] for r in own), max(k * r["capital_cost_eur"] for r in own)]
        total = k * best["cost_of_ownership_per_year_eur"]
        a.plot(xs, [total - a_f * x for x in xs], ":", color="gray", lw=1,
               label=f"equal cost of ownership ({total:.1f} kEUR/yr)")
        a.set_ylim(ylim)        # the line may run below the points: the axes stay on the points
    a.set(xlabel="capital cost: battery, engine, generator [kEUR]", ylabel="running cost [kEUR/year]",
          title=f"Capital against running cost per year\n(labels: {x_label.split(' [')[0]}"
                f"{f' [{x_unit}]' if x_unit else ''}" + ("; x: above 74 t, not on the front)" if any(
                    r.get("over_mass_limit") for r in own) else ")"))
    a.grid(alpha=0.3)
    _legend(a)
    written.append(str(save_figure(fig, out / "cost_pareto.png")))
    return written
