"""Bar charts of a duties x variants study, in the layout of the paper's Figs. 29-32.

Only ``matplotlib.figure.Figure`` with an Agg canvas (no pyplot, no global state), as ``ems.studies.plots``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ems.studies.plots import save_figure

COLOURS = {"conventional": "tab:gray", "diesel-preferred": "tab:orange", "battery-preferred": "tab:green"}


def grouped_bars(path, duties: list[str], values: dict[str, list[float]], *, ylabel: str, title: str,
                 reference: dict[str, float] | None = None, fmt: str = "{:.0f}") -> Path:
    """One group of bars per duty, one bar per variant (``values[variant][i]`` for ``duties[i]``);
    ``reference`` draws a dashed horizontal line per variant (the paper's mean, say)."""
    fig = Figure(figsize=(10.0, 4.5), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    n = len(values)
    width = 0.8 / max(n, 1)
    x = np.arange(len(duties))
    for k, (variant, vals) in enumerate(values.items()):
        colour = COLOURS.get(variant)
        bars = ax.bar(x + (k - (n - 1) / 2) * width, vals, width, label=variant, color=colour)
        ax.bar_label(bars, labels=[fmt.format(v) for v in vals], fontsize=7, padding=1)
        if reference and variant in reference:
            ax.axhline(reference[variant], color=colour, ls="--", lw=1.2,
                       label=f"{variant}: paper's mean {fmt.format(reference[variant])}")
    ax.set_xticks(x, duties)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, axis="y", alpha=0.4)
    ax.legend(fontsize=8, ncols=2)
    return save_figure(fig, path)
