"""numba's on-disk cache for this project's compiled functions only.

``cached_njit(**options)`` is ``numba.njit(cache=True, **options)`` except for where the cache lives: a
folder per hash of the compiled packages' sources, ``$HYBRID_SHUNTER_CACHE/numba-<hash>/`` (default
parent ~/.cache/hybrid-shunter). numba invalidates a cached function when its own file changes, but not
when a function it calls (in another file) changes; a cache per source hash can never serve stale
machine code.

The folder is given to each of our dispatchers through its own cache object (a locator class of our own,
tried first), so numba's process-wide configuration (``numba.config.CACHE_DIR``, ``NUMBA_CACHE_DIR``)
is neither read nor changed for these functions, and other numba users in the same process keep
numba's defaults. If our folder cannot be written, numba's own locators are tried next, as for any
``cache=True`` function. ``NUMBA_CACHE_LOCATOR_CLASSES``, if set, overrides every locator (ours too).
"""
from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

import numba
from numba.core import caching as _caching
from numba.core.dispatcher import Dispatcher

ENV_VAR = "HYBRID_SHUNTER_CACHE"
_ROOT = Path(__file__).resolve().parent.parent       # the folder holding sim/ and ems/
_PACKAGES = (_ROOT / "sim", _ROOT / "ems")


def _is_compiled_source(text: bytes) -> bool:
    return b"numba" in text or b"xp_numba" in text or b"@equation" in text


@functools.cache
def sources_digest() -> str:
    """Hash of the compiled packages' sources (files that use numba), taken once per process."""
    digest = hashlib.sha256()
    for pkg in _PACKAGES:
        for f in sorted(pkg.rglob("*.py")):
            text = f.read_bytes()
            if _is_compiled_source(text):
                digest.update(str(f.relative_to(_ROOT)).encode())
                digest.update(text)
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    """The folder of this source version's compiled code (``HYBRID_SHUNTER_CACHE`` read on each call)."""
    root = Path(os.environ.get(ENV_VAR) or Path.home() / ".cache" / "hybrid-shunter")
    return root / f"numba-{sources_digest()}"


def _is_project_file(py_file: str) -> bool:
    path = Path(py_file).resolve()
    return any(path.is_relative_to(pkg) for pkg in _PACKAGES)


class ProjectCacheLocator(_caching._SourceFileBackedLocatorMixin, _caching._CacheLocator):
    """Like numba's ``UserProvidedCacheLocator`` with ``cache_dir()`` in place of ``config.CACHE_DIR``,
    and only for files under sim/ and ems/."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(cache_dir() / self.get_suitable_cache_subpath(py_file))

    def get_cache_path(self):
        return self._cache_path

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _is_project_file(py_file):
            return None
        return super().from_function(py_func, py_file)


class _ProjectCacheImpl(_caching.CompileResultCacheImpl):
    _locator_classes = [ProjectCacheLocator, *_caching.CompileResultCacheImpl._locator_classes]


class ProjectFunctionCache(_caching.FunctionCache):
    _impl_class = _ProjectCacheImpl


def cached_njit(**options):
    """Decorator: ``numba.njit(**options)`` with its disk cache in ``cache_dir()``."""
    if "cache" in options:
        raise TypeError("cached_njit always caches; do not pass cache=")

    def decorate(fn):
        disp = numba.njit(**options)(fn)
        if isinstance(disp, Dispatcher):       # not with NUMBA_DISABLE_JIT=1 (then the python function)
            disp._cache = ProjectFunctionCache(disp.py_func)   # what ``enable_caching`` does, our locator
        return disp

    return decorate
