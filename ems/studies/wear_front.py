"""The trade-off between fuel and battery life: cost-optimal plans of one duty over a range of wear weights.

``ems optimize --objective cost --wear-front W1,W2,...`` solves the duty's fuel optimum and then its cost
optimum (``ems.optimal.objective``) at each wear weight, every plan with the proxy's scale calibrated once on
the fuel optimum's replay, and replays each plan in the simulator. Each point is what its replay does, not
what its plan says: the fuel at the start SOC, the cycle wear by the rainflow count of the replay's SOC trace
(``sim.components.wear``), the battery's life in years at the economics file's shifts a year (calendar ageing
included, which does not depend on the split) and the cost of a shift at its prices. The fuel optimum is one
end of the front, the largest weight the other; a weight of 1 is the cost optimum at the file's prices.

A point whose replay burns more fuel and wears the battery more than another point is dominated: the
optimisers' proxy and their model of the engine's start are not the replay, and a front that is not
monotone shows where they differ (``dominated`` marks it).

The figure (``plot``): fuel per shift against the cycle life the shift uses, the points labelled with their
weights and the fuel optimum marked; beside it the cost of a shift and the battery's life against the weight.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

ROW_KEYS = ("fuel_kg", "objective_kg", "cost_per_shift_eur", "battery_cycle_wear_share", "battery_life_years",
            "battery_throughput_kWh", "engine_h", "plan_wear_share_proxy")


def point(label: str, weight: float | None, best) -> dict:
    """One point of the front from an optimum (``ems.runs.Optimum`` priced by ``with_economics``)."""
    r = best.to_dict()
    row = {"label": label, "wear_weight": weight, "objective": r.get("objective", "fuel"),
           "replay_fuel_soc_corrected_kg": best.replay.fuel_soc_corrected_kg,
           "engine_starts": int(best.plan.starts), "replay_error_start_soc_pct": r.get("replay_error_start_soc_pct")}
    row.update({k: r.get(k) for k in ROW_KEYS})
    return row


def mark_dominated(rows: list) -> list:
    """``rows`` with ``dominated`` set where another point's replay burns no more fuel and wears the battery no
    more, and one of the two less."""
    for r in rows:
        f, w = r["replay_fuel_soc_corrected_kg"], r["battery_cycle_wear_share"]
        r["dominated"] = w is not None and any(
            o is not r and o["battery_cycle_wear_share"] is not None
            and o["replay_fuel_soc_corrected_kg"] <= f and o["battery_cycle_wear_share"] <= w
            and (o["replay_fuel_soc_corrected_kg"] < f or o["battery_cycle_wear_share"] < w) for o in rows)
    return rows


def plot(front: dict, path) -> Path:
    """The front's figure (module docstring) as a PNG at ``path``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ems.studies.plot_tools import save_figure
    rows = front["rows"]
    fig = Figure(figsize=(12.0, 5.0), dpi=110)
    FigureCanvasAgg(fig)
    ax, ax_c = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.25, 1.0]})
    wear = np.array([1e6 * r["battery_cycle_wear_share"] for r in rows])
    fuel = np.array([r["replay_fuel_soc_corrected_kg"] for r in rows])
    ax.plot(wear[1:], fuel[1:], "o-", color="tab:blue", lw=1, label="cost optimum at the wear weight")
    ax.plot(wear[:1], fuel[:1], "s", color="tab:red", ms=8, label="fuel optimum")
    for r, x, y in zip(rows, wear, fuel, strict=True):
        text = "fuel" if r["wear_weight"] is None else f"w = {r['wear_weight']:g}"
        ax.annotate(text + (" (dominated)" if r.get("dominated") else ""), (x, y), textcoords="offset points",
                    xytext=(6, 4), fontsize=8)
    ax.margins(x=0.15, y=0.1)
    ax.set_xlabel("battery cycle life used per shift [ppm], rainflow count of the replay")
    ax.set_ylabel("fuel per shift at the start SOC [kg], replayed")
    ax.set_title(f"{front['duty']}: fuel against battery wear ({front['method']})", fontsize=10)
    cost_rows = [r for r in rows if r["wear_weight"] is not None]
    weights = [r["wear_weight"] for r in cost_rows]
    x = np.arange(len(weights))
    ax_c.plot(x, [r["cost_per_shift_eur"] for r in cost_rows], "o-", color="tab:green", label="cost of a shift")
    ax_c.axhline(rows[0]["cost_per_shift_eur"], color="tab:red", ls="--", lw=1, label="the fuel optimum's cost")
    ax_c.set_xticks(x, [f"{w:g}" for w in weights])
    ax_c.set_xlabel("wear weight (1: the battery at its price)")
    ax_c.set_ylabel("cost of a shift [EUR], replayed")
    ax_l = ax_c.twinx()
    ax_l.plot(x, [r["battery_life_years"] for r in cost_rows], "^:", color="tab:purple", label="battery life")
    ax_l.set_ylabel("battery life [years], calendar ageing included")
    ax_c.set_title("cost and battery life by wear weight", fontsize=10)
    for a in (ax, ax_c):
        a.grid(True, alpha=0.4)
    ax.legend(fontsize=8, loc="best")
    lines = ax_c.get_legend_handles_labels()
    more = ax_l.get_legend_handles_labels()
    ax_c.legend(lines[0] + more[0], lines[1] + more[1], fontsize=8, loc="best")
    fig.tight_layout()
    return save_figure(fig, path)
