"""Math primitives for the vectorised numpy backend (arrays in, arrays out), e.g. for dynamic programming."""
import numpy as np


def jit(f):
    return f


sqrt = np.sqrt
fmin = np.fmin
fmax = np.fmax
fabs = np.abs
power = np.power


def if_else(cond, a, b):
    return np.where(cond, a, b)


def clip(x, lo, hi):
    return np.clip(x, lo, hi)


def interp1(x, xs, ys):
    return np.interp(x, xs, ys)


def interp2(x, y, xs, ys, table):
    """Bilinear interpolation, clamped to the grid's edges (same as ``sim.xp_numba.interp2``)."""
    x = np.clip(np.asarray(x, dtype=float), xs[0], xs[-1])
    y = np.clip(np.asarray(y, dtype=float), ys[0], ys[-1])
    i = np.clip(np.searchsorted(xs, x, side="right") - 1, 0, len(xs) - 2)
    j = np.clip(np.searchsorted(ys, y, side="right") - 1, 0, len(ys) - 2)
    u = (x - xs[i]) / (xs[i + 1] - xs[i])
    w = (y - ys[j]) / (ys[j + 1] - ys[j])
    return ((1 - u) * (1 - w) * table[i, j] + u * (1 - w) * table[i + 1, j]
            + (1 - u) * w * table[i, j + 1] + u * w * table[i + 1, j + 1])
