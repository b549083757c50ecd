"""Quasi-static plant model and time-stepping simulator of a series-hybrid shunting locomotive.

Reference: Z. Mašek, V. Lenoch, T. Lelek, "Simulation Model of Hybrid Shunting Locomotive",
Transactions on Electrical Engineering 5 (2016) 3, DOI 10.14311/TEE.2016.3.075 ("the paper").
Equation numbers in docstrings refer to it.
"""

import hashlib as _hashlib
import os as _os
from pathlib import Path as _Path

import numba as _numba


def _compiled_cache_dir() -> str:
    """Numba's on-disk cache, keyed by a hash of the compiled packages' sources.

    Numba invalidates a cached function when its own file changes, but not when a function it calls
    (in another file) changes; a cache per source hash can never serve stale machine code. Set
    ``HYBRID_SHUNTER_CACHE`` to choose the parent folder (default: ~/.cache/hybrid-shunter).
    """
    here = _Path(__file__).resolve().parent
    digest = _hashlib.sha256()
    for pkg in (here, here.parent / "ems"):
        for f in sorted(pkg.rglob("*.py")):
            text = f.read_bytes()
            if b"numba" in text or b"xp_numba" in text or b"@equation" in text:  # compiled code only
                digest.update(str(f.relative_to(here.parent)).encode())
                digest.update(text)
    root = _Path(_os.environ.get("HYBRID_SHUNTER_CACHE", _Path.home() / ".cache" / "hybrid-shunter"))
    return str(root / f"numba-{digest.hexdigest()[:16]}")


_numba.config.CACHE_DIR = _compiled_cache_dir()
