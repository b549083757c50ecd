"""Math primitives for the CasADi backend: the same equations traced into symbolic expressions.

Interpolation tables become ``casadi.interpolant`` functions (linear, like the compiled backend), built
once per table and cached on the table's identity. Smoothing for gradient-based solvers is not done
here: an optimiser that wants it builds its own backend module with smooth ``fmin``/``fmax``.
"""
import casadi as ca
import numpy as np


def jit(f):
    return f


sqrt = ca.sqrt
fmin = ca.fmin
fmax = ca.fmax
fabs = ca.fabs


def if_else(cond, a, b):
    return ca.if_else(cond, a, b)


def clip(x, lo, hi):
    return ca.fmin(ca.fmax(x, lo), hi)


_TABLES: dict = {}


def _interpolant(originals, grids, values):
    """One interpolant per table; the entry holds the original arrays so that their ids stay unique."""
    key = tuple(id(a) for a in originals)
    entry = _TABLES.get(key)
    if entry is None:
        entry = (ca.interpolant(f"table{len(_TABLES)}", "linear", grids, values), originals)
        _TABLES[key] = entry
    return entry[0]


def interp1(x, xs, ys):
    xs_c = np.asarray(xs, dtype=float)
    ys_c = np.asarray(ys, dtype=float)
    f = _interpolant((xs, ys), [xs_c], ys_c)
    return f(clip(x, float(xs_c[0]), float(xs_c[-1])))


def interp2(x, y, xs, ys, table):
    xs_c = np.asarray(xs, dtype=float)
    ys_c = np.asarray(ys, dtype=float)
    # casadi wants the values in Fortran order (first grid fastest)
    f = _interpolant((xs, ys, table), [xs_c, ys_c], np.asarray(table, dtype=float).ravel(order="F"))
    return f(ca.vertcat(clip(x, float(xs_c[0]), float(xs_c[-1])), clip(y, float(ys_c[0]), float(ys_c[-1]))))
