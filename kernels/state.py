"""Named compiled state of the scene solvers (a plain-data module: nothing here is compiled).

Observables: one ordered tuple of ``Field`` per solver (``OBS`` for kernels/solve.py,
``EULER_OBS`` for the paper's scheme, kernels/eulerian/) from which everything else is derived:
the numpy record dtype the compiled loop reads and writes by name (``o = obs[0]``,
``o.max_s_theta``), the initial value of every field (the loop resets them all), the count,
the readback to the result dict (``Layout.readback``) and, through tests/kernels/test_state.py,
the check that every field has a readback key, that every key a study can write has an entry in
sweep/meta.py and that the quasi-static result carries the same keys as a solver run.  Adding
an observable is one ``Field`` here (and its update in the loop) plus one ``sweep.meta`` entry.

Why a record and not integer slots: numba compiles record fields to loads and stores at a fixed
offset, exactly as ``obs[<constant>]``, and caches such functions (``cache=True``: a second
process loads solve_scene and the paper's loop from the cache) like any other; the same speed
as hand-counted slots (docs/kernels.md).  The record is a 1-element array of float64 fields, so
the loop resets every field from ``Layout.init`` through its float64 view (kernels.observe.reset).
The scene's scalars travel the same way (kernels/params.py).

Scratch arrays (``Surf``, ``Work``, ``Vec``, ``Trace``): named slots, an ``IntEnum`` generated from
one table of ``NAME  meaning`` lines each, usable as compile-time constant indices in nopython
code (``surf[Surf.JS]``, ``work[Work.LNR:Work.G + 1]``).  They stay plain arrays because the
kernels slice them (rows as vectors, ``surf[Surf.SCRATCH:...]`` as an out-array).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from .params import Scratch


def nan2none(x):
    """float(x), or None where x is NaN or infinite (a time that never came, no crossover)."""
    return None if not math.isfinite(x) else float(x)


_READ = {
    "value": float,
    "optional": nan2none,
    "count": int,
    "flag": lambda x: bool(x > 0.5),
    "stop": lambda x: "peak" if x > 0.5 else "settled",
}


@dataclass(frozen=True)
class Field:
    """One observable of a compiled loop.

    ``kind`` says how it is read back: "value" (float), "optional" (float, None when NaN/inf:
    a time that never came), "count" (int), "flag" (bool, stored 0/1), "stop" (stored 0/1, read
    "settled"/"peak") or "rows" (the number of filled rows of the trace array, read as those
    rows).  ``key``: the readback key when it is not ``name``.  ``study``: whether a study can
    write it (then sweep/meta.py declares it; the others are diagnostics of the scene JSON).
    """

    name: str
    meaning: str
    init: float = 0.0
    kind: str = "value"
    study: bool = False
    key: str = ""

    @property
    def out(self) -> str:
        return self.key or self.name


class Layout:
    """The record layout of one solver's observables (module docstring)."""

    def __init__(self, fields):
        self.fields = tuple(fields)
        names = [f.name for f in self.fields]
        keys = [f.out for f in self.fields]
        if len(set(names)) != len(names) or len(set(keys)) != len(keys):
            raise ValueError("duplicate observable name or key")
        bad = [f.name for f in self.fields if f.kind not in _READ and f.kind != "rows"]
        if bad:
            raise ValueError(f"unknown readback kind of {bad}")
        self.dtype = np.dtype([(n, np.float64) for n in names], align=True)
        self.init = tuple(float(f.init) for f in self.fields)
        self.size = len(self.fields)

    def new(self) -> np.ndarray:
        """A fresh 1-element record array holding every field's initial value."""
        obs = np.zeros(1, dtype=self.dtype)
        obs.view(np.float64)[:] = self.init
        return obs

    def keys(self, trace: bool = True) -> tuple:
        """The readback keys, in field order (the "rows" field's only with a trace)."""
        return tuple(f.out for f in self.fields if trace or f.kind != "rows")

    def readback(self, obs: np.ndarray, trace: np.ndarray | None = None) -> dict:
        """The observables of a finished run as result-dict entries, by their keys.

        ``trace``: the trace array the run filled; its filled rows are returned under the "rows"
        field's key (the field is skipped without a trace)."""
        out = {}
        # every field is a float64 (__init__): one conversion of the record to Python floats
        for f, x in zip(self.fields, obs.view(np.float64).tolist()):
            if f.kind == "rows":
                if trace is not None:
                    out[f.out] = trace[: int(x)].copy()
            else:
                out[f.out] = _READ[f.kind](x)
        return out


INF = math.inf
NAN = math.nan

# The observables of kernels/solve.py, in the order of the result dict.
OBS = Layout(
    (
        Field("a_final", "radius a where the run ended", study=True),
        Field("t_final", "time where the run ended", study=True),
        Field("max_s_theta", "running maximum of max_r s_theta over the accepted and sampled states", -INF, study=True),
        Field("t_max_s_theta", "time of that maximum", study=True),
        Field("r_max_s_theta", "radius of that maximum", study=True),
        Field("max_at_surface", "1 if that maximum is at the surface r = a", kind="flag", study=True),
        Field(
            "t_crossover",
            "first release of the evaporation limit (CAPPED -> FREE); NaN: never released",
            NAN,
            "optional",
            study=True,
        ),
        Field("t50", "time a passes 50 % of its change a0 -> a_eq", NAN, "optional", study=True),
        Field("t90", "time a passes 90 % of its change", NAN, "optional", study=True),
        Field("t99", "time a passes 99 % of its change", NAN, "optional", study=True),
        Field("fd_initial", "drying flux F_d = -da/dt at t = 0+", study=True),
        Field("min_J", "smallest cell J over every accepted state (must stay > 1)", INF, study=True),
        Field("events", "surface-mode switches (releases and re-engagements)", kind="count"),
        Field(
            "t_crossover_last",
            "last release (equals t_crossover unless the limit re-engaged)",
            NAN,
            "optional",
            study=True,
        ),
        Field("recaps", "re-engagements of the limit after the first release", kind="count", study=True),
        Field("zooms", "samples between accepted states at a maximum of max_r s_theta", kind="count"),
        Field("fd_max", "largest F_d over the accepted states", -INF, study=True),
        Field("steps", "accepted steps", kind="count", study=True),
        Field("rejected", "rejected trial steps", kind="count", study=True),
        Field("rhs_evals", "right-hand-side evaluations", kind="count", study=True),
        Field(
            "stop",
            "why the loop ended: 0 settled (or a failure status), 1 peak final (peak_drop > 0)",
            kind="stop",
            key="stopped",
        ),
        Field(
            "phi_s_crossover",
            "surface porosity 1 - 1/J_s at t_crossover (NaN: never released)",
            NAN,
            "optional",
            study=True,
        ),
        Field("ever_capped", "1 once the evaporation limit has bound", kind="flag"),
        Field("max_s_theta_surface", "running maximum of s_theta at the surface", -INF),
        Field("max_s_theta_cells", "running maximum of s_theta at the cell centres", -INF),
        Field("jac_evals", "Jacobian evaluations", kind="count"),
        Field("rejected_domain", "rejections because a stage or the new state left the domain (J <= 1)", kind="count"),
        Field("trace_rows", "rows of the trace array filled", kind="rows", key="trace"),
    )
)
NOBS = OBS.size
OBS_INIT = OBS.init  # a tuple of floats: a compile-time constant in nopython code

# The observables of the paper's Eulerian scheme (kernels/eulerian/loop.py).
EULER_OBS = Layout(
    (
        Field("a_final", "radius a where the run ended", study=True),
        Field("t_final", "time where the run ended", study=True),
        Field(
            "max_s_theta",
            "maximum of s_theta over cell centres and the surface, over the accepted states",
            -INF,
            study=True,
        ),
        Field("t_max_s_theta", "time of that maximum", study=True),
        Field("max_s_theta_cells", "maximum of s_theta at cell centres", -INF),
        Field("t_max_s_theta_cells", "time of the cell-centred maximum"),
        Field("r_max_s_theta_cells", "radius of the cell-centred maximum"),
        Field("max_s_theta_surface", "maximum of the surface value (a^2 - 1)/J_s", -INF),
        Field("t_max_s_theta_surface", "time of the surface maximum"),
        Field(
            "t_crossover",
            "release of the evaporation limit (CAPPED -> FREE); NaN: never released",
            NAN,
            "optional",
            study=True,
        ),
        Field("capped_at_start", "1 if the limit binds at t = 0+", kind="flag"),
        Field("t50", "time a passes 50 % of its change a0 -> a_eq", NAN, "optional", study=True),
        Field("t90", "time a passes 90 % of its change", NAN, "optional", study=True),
        Field("t99", "time a passes 99 % of its change", NAN, "optional", study=True),
        Field("fd_initial", "F_d(0+) = min(free outflow, F_d*)", study=True),
        Field("fd_free_initial", "the grid's free outflow at t = 0"),
        Field("fd_max", "largest F_d over the accepted states", -INF, study=True),
        Field("t_fd_max", "time of that largest F_d"),
        Field("phi_min", "smallest cell porosity over the accepted states", INF),
        Field("phi_max", "largest cell porosity over the accepted states", -INF),
        Field("solid_drift", "largest relative drift of the solid volume"),
        Field("solid_final", "solid volume at the end (1/3 for the unit dry sphere)"),
        Field("rho_max", "largest spectral-radius estimate"),
        Field("events", "surface-mode switches", kind="count"),
        Field("steps", "accepted steps", kind="count", study=True),
        Field("rejected", "rejected trial steps", kind="count", study=True),
        Field("rhs_evals", "right-hand-side evaluations", kind="count", study=True),
        Field("rho_evals", "spectral-radius estimates (power iterations)", kind="count"),
    )
)
EULER_OBS_INIT = EULER_OBS.init


def slots(name: str, table: str) -> type[IntEnum]:
    """Named slots 0, 1, ... of a scratch array (an IntEnum) from a table of lines ``NAME  meaning``."""
    names = [line.split(maxsplit=1)[0] for line in table.splitlines() if line.strip()]
    return IntEnum(name, [(n, i) for i, n in enumerate(names)])


# kernels.fv.rhs_mode's surface record (one float per slot).
Surf = slots(
    "Surf",
    """
    F_FREE   free outflow per unit area Q(mu_star)/a^2 of the last rhs_mode call
    CAPPED   1 if that call applied the evaporation limit
    JS       J_s of the free surface state of that call (also the next surface solve's Newton guess)
    A        radius a of that state
    SCRATCH  out-slot of the surface solve inside rhs_mode
    DA       |a0 - a_eq|, the scene's change of a: a scale of steppers.error_norm
    DJ       |a0^3 - a_eq^3|, the scene's change of J: a scale of steppers.error_norm
    """,
)
N_SURF = len(Surf)

# kernels.fv's cell states, one row of N each (rhs_mode fills them; the Jacobian and the
# observers read them).  fv.cell_states relies on LNR, M, G and K, ST, Q being adjacent rows.
Work = slots(
    "Work",
    """
    J    cell Jacobian J = cell volume / reference volume
    RC   cell-centre radius r_c
    LNR  ln r_c
    M    s_r - Pi
    G    s_r - s_theta
    K    permeability k(J)
    ST   s_theta
    Q    fluid flux out through the cell's outer face
    """,
)
N_WORK_ROWS = len(Work)

# kernels.solve.solve_scene's scratch vectors, one row of N each.
Vec = slots(
    "Vec",
    """
    F0     rhs at the accepted state
    K1     stage 1 (Rosenbrock), Y_(j-1) (RKC2)
    K2     stage 2 (Rosenbrock, Heun), Y_(j-2) (RKC2)
    Y2     stage argument (Rosenbrock, Heun), F(Y_(j-1)) (RKC2)
    VNEW   the trial state
    FNEW   rhs at the trial state
    ERR    embedded error estimate of the trial
    LO     Jacobian, sub-diagonal
    DI     Jacobian, diagonal
    UP     Jacobian, super-diagonal
    MLO    shifted matrix I - gamma h A, sub-diagonal
    MDI    shifted matrix, diagonal
    MUP    shifted matrix, super-diagonal
    C      Thomas factor c
    D      Thomas factor d
    FP     rhs scratch (refreshing a stale state, a zoom sample's start)
    VBEST  the release search's trial state, a zoom sample's state
    FBEST  rhs at that state
    K3     stage 3 (ROS34PW2)
    K4     stage 4 (ROS34PW2)
    TMP    matrix-vector scratch (ROS34PW2)
    VA     the older of the last two accepted states (zoom history)
    FA     rhs there
    VB     the newer of the last two accepted states
    FB     rhs there
    """,
)
NVEC = len(Vec)

# Columns of the trace (one row per accepted state while rows last).
Trace = slots(
    "Trace",
    """
    T       time t
    A       radius a
    FD      drying flux F_d = -da/dt
    PHI_S   surface porosity 1 - 1/J_s
    MAX_ST  max_r s_theta
    MU_S    surface chemical potential mu_s
    CAPPED  1 while the evaporation limit binds
    """,
)
NTRACE_COLS = len(Trace)


def scratch(cells: int) -> Scratch:
    """Scratch(work, vec, surf, tmp): zeroed scratch arrays of kernels.solve.solve_scene for ``cells`` cells."""
    return Scratch(np.zeros((N_WORK_ROWS, cells)), np.zeros((NVEC, cells)), np.zeros(N_SURF), np.zeros(2))
