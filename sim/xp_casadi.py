"""Math primitives for the CasADi backend: the same equations traced into symbolic expressions.

Interpolation tables become ``casadi.interpolant`` functions (linear, like the compiled backend), built
once per table and kept in a small cache keyed by the table's values (grids and data), not by the arrays'
identities: equal tables share one function, a table changed in place or a new one at a freed array's
address never gets another's, and a long sweep over many vehicles keeps only the latest
``TABLE_CACHE_SIZE`` tables. Smoothing for gradient-based solvers is not done here: an optimiser that
wants it builds its own backend module with smooth ``fmin``/``fmax``.
"""
import hashlib
from collections import OrderedDict

import casadi as ca
import numpy as np


def jit(f):
    return f


sqrt = ca.sqrt
fmin = ca.fmin
fmax = ca.fmax
fabs = ca.fabs
power = ca.power


def if_else(cond, a, b):
    return ca.if_else(cond, a, b)


def clip(x, lo, hi):
    return ca.fmin(ca.fmax(x, lo), hi)


TABLE_CACHE_SIZE = 64     # tables kept; a vehicle has four (OCV, maximum torque, fuel map, operating line)
_TABLES: OrderedDict = OrderedDict()     # value key -> casadi interpolant, least recently used first


def _table_key(grids, values) -> str:
    """A digest of the table's shape and values (float64 bytes), so equal tables give equal keys."""
    digest = hashlib.sha256()
    for a in (*grids, values):
        a = np.ascontiguousarray(a, dtype=float)
        digest.update(repr(a.shape).encode())
        digest.update(a.tobytes())
    return digest.hexdigest()


def _interpolant(grids, values):
    """One interpolant per table (by value), the ``TABLE_CACHE_SIZE`` most recently used kept."""
    key = _table_key(grids, values)
    f = _TABLES.get(key)
    if f is None:
        f = ca.interpolant(f"table_{key[:16]}", "linear", grids, values)
        _TABLES[key] = f
        if len(_TABLES) > TABLE_CACHE_SIZE:
            _TABLES.popitem(last=False)
    else:
        _TABLES.move_to_end(key)
    return f


def interp1(x, xs, ys):
    xs_c = np.asarray(xs, dtype=float)
    ys_c = np.asarray(ys, dtype=float)
    f = _interpolant([xs_c], ys_c)
    return f(clip(x, float(xs_c[0]), float(xs_c[-1])))


def interp2(x, y, xs, ys, table):
    xs_c = np.asarray(xs, dtype=float)
    ys_c = np.asarray(ys, dtype=float)
    # casadi wants the values in Fortran order (first grid fastest)
    f = _interpolant([xs_c, ys_c], np.asarray(table, dtype=float).ravel(order="F"))
    return f(ca.vertcat(clip(x, float(xs_c[0]), float(xs_c[-1])), clip(y, float(ys_c[0]), float(ys_c[-1]))))
