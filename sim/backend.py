"""One set of equations, three backends.

Equations are plain module-level functions that use math only through the module global ``xp``
(``sim.xp_numba`` in their home module) and call other equations by name. ``@equation`` compiles
them with numba (cached on disk), which is the simulator's hot path. ``on(fn, xp_module)`` re-binds
the same code object to another backend's primitives (``sim.xp_casadi`` for the NLP and the MPC,
``sim.xp_numpy`` for array evaluation), rebinding every equation it calls as well. So there is one
source text per equation and no hand-written twin.

Discrete decisions (engine on/off, brake mode) are arguments of the equations, never hidden ``if``s
that a symbolic backend could not trace.
"""
from __future__ import annotations

import types

from sim import xp_numba

_REGISTRY: dict = {}  # python function -> compiled dispatcher, filled at import time by @equation


def equation(fn):
    """Mark ``fn`` as a backend-neutral equation and return its compiled (numba) version."""
    compiled = xp_numba.jit(fn)
    _REGISTRY[fn] = compiled
    return compiled


def _source_function(obj):
    """The python function behind a compiled equation, or None if ``obj`` is not one."""
    fn = getattr(obj, "py_func", None)
    return fn if fn in _REGISTRY else None


def on(compiled_fn, xp_module, _memo=None):
    """The equation ``compiled_fn`` (and everything it calls) evaluated with ``xp_module``'s primitives."""
    memo = {} if _memo is None else _memo
    fn = _source_function(compiled_fn)
    if fn is None:
        raise TypeError(f"{compiled_fn!r} is not an @equation")
    key = (fn, xp_module)
    if key in memo:
        return memo[key]
    glb = dict(fn.__globals__)
    glb["xp"] = xp_module
    clone = types.FunctionType(fn.__code__, glb, fn.__name__, fn.__defaults__, fn.__closure__)
    clone.__doc__ = fn.__doc__
    memo[key] = clone
    for name in fn.__code__.co_names:
        target = fn.__globals__.get(name)
        if _source_function(target) is not None:
            glb[name] = on(target, xp_module, memo)
    return clone
