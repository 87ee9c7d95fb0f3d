"""Compiled physics and numerics of the Bertrand et al. (2016) spherical-gel model.

The physics and numerics are ``@njit(cache=True, _nrt=False, no_cfunc_wrapper=True)`` functions
over floats and arrays the caller allocates (no reference counts: docs/kernels.md); beside them
are plain-data modules that the compiled code reads as constants: the layouts of the compiled
state (``state``: the observables' record, named slots of the scratch arrays), the status table
(``status``), the reference grid (``grid``, NumPy) and the SciPy reference path (``reference``,
plain Python around SciPy's BDF).  Nothing here imports ``solver`` or ``sweep``: ``solver``
turns a scene into these arrays and the results back into a dict, ``sweep`` validates input.

Every kernel is ``no_cfunc_wrapper=True``: it is called from Python (numba's Python wrapper) or
from compiled code (the native function), never through a C function pointer, and numba would
otherwise optimise and emit a C-callable wrapper beside each one (docs/kernels.md, "Wrappers and
library boundaries").

Numba's on-disk cache is keyed here by a hash of every kernel source file (subpackages too):
numba links a callee's code into its caller's cache entry, so an edit in ``laws.py`` would
otherwise leave a stale compiled ``fv.py`` behind (numba keys each file's cache on that file
alone).  Where the cache lives: ``NUMBA_CACHE_DIR`` when set (as numba reads it, not keyed);
else ``GELSWEEP_CACHE_DIR``; else a source checkout's ``.numba-cache/`` (next to its
pyproject.toml); else, for an installed package, the per-user ``$XDG_CACHE_HOME/gelsweep``
(``~/.cache/gelsweep``), never the package's own directory, which may be shared or read-only
(tests/test_wheel.py checks that an installed wheel writes nothing under site-packages).
"""

import hashlib
import os
import tempfile
from pathlib import Path

import numba


def _user_cache() -> Path:
    """$XDG_CACHE_HOME/gelsweep (~/.cache/gelsweep), or a per-user temporary directory when that
    cannot be written (no home, a read-only home on a compute node)."""
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    try:
        base = Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache"
        d = base / "gelsweep"
        d.mkdir(parents=True, exist_ok=True)
        if os.access(d, os.W_OK | os.X_OK):
            return d
    except (OSError, RuntimeError):  # RuntimeError: Path.home() without HOME or a passwd entry
        pass
    return Path(tempfile.gettempdir()) / f"gelsweep-{os.getuid() if hasattr(os, 'getuid') else 'user'}"


def _cache_dir() -> str:
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for p in sorted(here.rglob("*.py")):
        h.update(p.relative_to(here).as_posix().encode())
        h.update(p.read_bytes())
    h.update(numba.__version__.encode())
    return os.path.join(cache_base(), h.hexdigest()[:16])


def cache_base() -> str:
    """The directory under which numba's cache of these kernels goes (the kernel hash below it),
    unless NUMBA_CACHE_DIR is set: GELSWEEP_CACHE_DIR; else a source checkout's .numba-cache;
    else, for an installed package, the per-user cache directory."""
    base = os.environ.get("GELSWEEP_CACHE_DIR")
    if base:
        return base
    checkout = Path(__file__).resolve().parent.parent
    if (checkout / "pyproject.toml").is_file() and os.access(checkout, os.W_OK | os.X_OK):
        return str(checkout / ".numba-cache")
    return str(_user_cache())


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = _cache_dir()
