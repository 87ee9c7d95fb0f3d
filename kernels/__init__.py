"""Compiled physics and numerics of the Bertrand et al. (2016) spherical-gel model.

The physics and numerics are ``@njit(cache=True)`` functions over floats and arrays the caller
allocates; beside them are plain-data modules that the compiled code reads as constants: the
layouts of the compiled state (``state``: the observables' record, named slots of the scratch
arrays), the status table (``status``), the reference grid (``grid``, NumPy) and the SciPy
reference path (``reference``, plain Python around SciPy's BDF).  Nothing here imports
``solver`` or ``sweep``: ``solver`` turns a scene into these arrays and the results back into a
dict, ``sweep`` validates input.

Numba's on-disk cache is keyed here by a hash of every kernel source file (subpackages too):
numba links a callee's code into its caller's cache entry, so an edit in ``laws.py`` would
otherwise leave a stale compiled ``fv.py`` behind (numba keys each file's cache on that file
alone).
"""

import hashlib
import os
from pathlib import Path

import numba


def _cache_dir() -> str:
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for p in sorted(here.rglob("*.py")):
        h.update(p.relative_to(here).as_posix().encode())
        h.update(p.read_bytes())
    h.update(numba.__version__.encode())
    base = os.environ.get("GELSWEEP_CACHE_DIR") or str(here.parent / ".numba-cache")
    return os.path.join(base, h.hexdigest()[:16])


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = _cache_dir()
