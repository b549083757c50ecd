"""Math primitives for the compiled (numba, scalar float64) backend.

Every equation in ``sim`` calls only these names through the module-level ``xp``; the CasADi and
numpy backends provide the same names (``sim.xp_casadi``, ``sim.xp_numpy``).
"""
import math

from sim.numba_cache import cached_njit

jit = cached_njit(fastmath=False)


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
def power(x, y):
    return math.pow(x, y)


@jit
def if_else(cond, a, b):
    return a if cond else b


@jit
def clip(x, lo, hi):
    return lo if x < lo else (hi if x > hi else x)


@jit
def bracket(x, xs):
    """Index i of the grid cell [xs[i], xs[i+1]] that holds x (binary search; x clamped to the grid)."""
    lo = 0
    hi = xs.shape[0] - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@jit
def interp1(x, xs, ys):
    """Piecewise-linear interpolation on an increasing grid ``xs``, held constant outside it."""
    n = xs.shape[0]
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    i = bracket(x, xs)
    w = (x - xs[i]) / (xs[i + 1] - xs[i])
    return ys[i] + w * (ys[i + 1] - ys[i])


@jit
def interp2(x, y, xs, ys, table):
    """Bilinear interpolation of ``table[i, j]`` at (xs[i], ys[j]); clamped to the grid's edges."""
    x = clip(x, xs[0], xs[xs.shape[0] - 1])
    y = clip(y, ys[0], ys[ys.shape[0] - 1])
    i = bracket(x, xs)
    j = bracket(y, ys)
    u = (x - xs[i]) / (xs[i + 1] - xs[i])
    w = (y - ys[j]) / (ys[j + 1] - ys[j])
    return ((1.0 - u) * (1.0 - w) * table[i, j] + u * (1.0 - w) * table[i + 1, j]
            + (1.0 - u) * w * table[i, j + 1] + u * w * table[i + 1, j + 1])
