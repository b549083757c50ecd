"""Figures of ``ems sweep`` (``ems.studies.sweep``), from the fuel over all duties of each scenario and strategy
(``ems.studies.sweep.totals``, at the start SOC):

* ``fuel_vs_battery.png``: fuel against the installed battery energy, one line per engine and strategy
  (the bound black); a scenario above the 74 t limit is marked with a cross;
* ``pareto.png``: fuel against installed battery energy of every scenario, per strategy, with the Pareto
  front (no other scenario has less fuel with no more battery) drawn as a step line;
* ``gap_vs_battery.png``: the gap of each rule (every strategy but the bound) to the bound across sizes.

Only ``matplotlib.figure.Figure`` with an Agg canvas (no pyplot), as ``ems.studies.compare_figures``.
"""
from __future__ import annotations

from pathlib import Path

from ems.studies.compare_figures import COLOURS, _figure
from ems.studies.plots import save_figure

MARKERS = "osD^v<>ph*"


def pareto_front(points):
    """The non-dominated (energy, fuel) points, by energy: least fuel for no more battery."""
    front, best = [], None
    for e, f in sorted(points):
        if best is None or f < best - 1e-12:
            front.append((e, f))
            best = f
    return front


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
