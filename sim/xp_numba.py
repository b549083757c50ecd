"""Math primitives for the compiled (numba, scalar float64) backend.

Every equation in ``sim`` calls only these names through the module-level ``xp``; the CasADi and
numpy backends provide the same names (``sim.xp_casadi``, ``sim.xp_numpy``).
"""
import math

import numba

jit = numba.njit(cache=True, fastmath=False)


@jit
def sqrt(x):
    return math.sqrt(x)


@jit
def fmin(a, b):
    return a if a < b else b


@jit
def fmax(a, b):
    return a if a > b else b


@jit
def fabs(x):
    return abs(x)


@jit
def if_else(cond, a, b):
    return a if cond else b


@jit
def clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@jit
def interp1(x, xs, ys):
    """Piecewise-linear interpolation on an increasing grid ``xs``, held constant outside it."""
    n = xs.shape[0]
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    w = (x - xs[lo]) / (xs[hi] - xs[lo])
    return ys[lo] + w * (ys[hi] - ys[lo])


@jit
def interp2(x, y, xs, ys, table):
    """Bilinear interpolation of ``table[i, j]`` at (xs[i], ys[j]); clamped to the grid's edges."""
    nx = xs.shape[0]
    ny = ys.shape[0]
    x = clip(x, xs[0], xs[nx - 1])
    y = clip(y, ys[0], ys[ny - 1])
    i = 0
    hi = nx - 1
    while hi - i > 1:
        mid = (i + hi) // 2
        if xs[mid] <= x:
            i = mid
        else:
            hi = mid
    j = 0
    hj = ny - 1
    while hj - j > 1:
        mid = (j + hj) // 2
        if ys[mid] <= y:
            j = mid
        else:
            hj = mid
    u = (x - xs[i]) / (xs[i + 1] - xs[i])
    w = (y - ys[j]) / (ys[j + 1] - ys[j])
    return ((1.0 - u) * (1.0 - w) * table[i, j] + u * (1.0 - w) * table[i + 1, j]
            + (1.0 - u) * w * table[i, j + 1] + u * w * table[i + 1, j + 1])
