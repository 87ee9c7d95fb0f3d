"""Compiled physics and numerics of the Bertrand et al. (2016) spherical-gel model.

Everything here is a pure ``@njit(cache=True)`` function over floats and arrays the
caller allocates.  The Python layer (``sweep``) validates input and turns integer status
codes into messages.

Numba's on-disk cache is keyed here by a hash of every kernel source file: numba links a
callee's code into its caller's cache entry, so an edit in ``laws.py`` would otherwise leave
a stale compiled ``fv.py`` behind (numba keys each file's cache on that file alone).
"""
import hashlib
import os
from pathlib import Path

import numba


def _cache_dir() -> str:
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for p in sorted(here.glob("*.py")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    h.update(numba.__version__.encode())
    base = os.environ.get("GELSWEEP_CACHE_DIR") or str(here.parent / ".numba-cache")
    return os.path.join(base, h.hexdigest()[:16])


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = _cache_dir()
