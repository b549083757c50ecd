"""What the figures of ``ems.studies`` share: the decimation of long lines, stop detection, channel access,
lines, legends and twin axes, figures with an Agg canvas and their saving.

Only ``matplotlib.figure.Figure`` objects with an explicit Agg canvas are used, never
``matplotlib.pyplot``: no global figure registry, no backend switch, so the functions work headless
and from several threads or processes at once.

Long runs are decimated for plotting with a **min/max envelope** (``decimate``): each line is cut into at
most ``MAX_POINTS // 2`` consecutive sample buckets and, in each bucket, the samples holding the minimum
and the maximum are kept in their original order. Peaks (power spikes, short stops) survive, which
a plain stride would drop.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.transforms import offset_copy

MAX_POINTS = 20_000          # at most this many points per plotted line
DPI = 110
V_STAND_MPS = 1e-9           # |v| at or below this counts as standing
KMH = 3.6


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


def channel(series: Mapping[str, np.ndarray], name: str, n: int) -> np.ndarray | None:
    a = series.get(name)
    if a is None:
        return None
    a = np.asarray(a, dtype=float).ravel()
    if a.size != n:
        raise ValueError(f"channel {name!r} has {a.size} samples, expected {n}")
    return a


def has_data(a: np.ndarray | None) -> bool:
    return a is not None and bool(np.isfinite(a).any())


def line(ax, x, y, scale=1.0, max_points=MAX_POINTS, **kw):
    """Plot ``y * scale`` against ``x`` (decimated); returns the Line2D or None if ``y`` is None."""
    if y is None:
        return None
    xd, yd = decimate(x, y * scale, max_points)
    (ln,) = ax.plot(xd, yd, **kw)
    return ln


def legend(ax, *axes, **kw):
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


def align_zero(ax1, ax2):
    """Rescale two y axes so that zero is at the same height on both (signed force vs power)."""
    (a1, b1), (a2, b2) = ax1.get_ylim(), ax2.get_ylim()
    if not (a1 <= 0 <= b1 and a2 <= 0 <= b2) or b1 <= 0 or b2 <= 0:
        return
    r = max(-a1 / b1, -a2 / b2)                    # depth below zero relative to height above
    ax1.set_ylim(-r * b1, b1)
    ax2.set_ylim(-r * b2, b2)


def twin(ax, color):
    tw = ax.twinx()
    tw.tick_params(axis="y", colors=color)
    tw.yaxis.label.set_color(color)
    return tw


def shade_off(ax, t, flag, label="engine off", max_spans=500):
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


def new_figure(n_panels: int, size: tuple[float, float]):
    fig = Figure(figsize=size, dpi=DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_panels, 1, sharex=True, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, alpha=0.4)
    return fig, axes


def save_figure(fig: Figure, path) -> Path:
    """Lay out, write (creating the folder; atomically, ``ems.outputs.atomic_path``) and release ``fig``."""
    from ems.outputs import atomic_path
    path = Path(path)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=DPI, format=path.suffix.lstrip(".") or "png")
    fig.clear()
    return path


def n_samples(series: Mapping[str, np.ndarray], key: str) -> int:
    if key not in series:
        raise KeyError(f"series lacks the channel {key!r}")
    return int(np.asarray(series[key]).size)
