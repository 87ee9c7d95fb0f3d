"""One scene: a sphere, one parameter set, one sudden change of the ambient chemical potential.

``Scene`` is frozen and validated on construction against ``PARAMS``, the one table of every
parameter's meaning, units, default and allowed range (with the reason for each end).  The
CLI's ``--help`` and error messages and the README's parameter table are produced from it
(tests/cli/test_docs_agree.py checks the README is current); every message names the
parameter, what is wrong and what is allowed.  ``run_scene`` is pure, picklable and never
writes files.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields

import numpy as np


def _tidy(s: str) -> str:
    """'-1e+06' -> '-1e6', '1e-07' -> '1e-7', '7.0' -> '7' (numbers as a person writes them)."""
    mant, e, exp = s.partition("e")
    if mant.endswith(".0"):
        mant = mant[:-2]
    if not e:
        return mant
    sign = "-" if exp.startswith("-") else ""
    return f"{mant}e{sign}{exp.lstrip('+-').lstrip('0') or '0'}"


def show(v) -> str:
    """A value in a message, exactly (repr precision): 7, -11, 0.45, 1e-10, inf, NaN."""
    if isinstance(v, float):
        if math.isnan(v):
            return "NaN"
        return _tidy(repr(v))
    return str(v)


def _num(x) -> str:
    """A bound in a range, compactly (6 significant digits)."""
    return _tidy(f"{x:g}")


class SceneError(ValueError):
    """Invalid scene input; the message names the parameter, what is wrong and what is allowed."""


@dataclass(frozen=True)
class Param:
    """One Scene parameter: its meaning, units, default and allowed range, stated once.

    ``units`` is "1" for dimensionless numbers, else the scale the number is measured in (the
    paper's: stress and chemical potential in kB T/Omega_p, time in tau, lengths in a_d).
    ``lo``/``hi`` with ``lo_open``/``hi_open`` give the range; ``why_lo``/``why_hi`` say why
    each end is where it is.  ``hi_text``: an upper bound that depends on other parameters
    (chi's, on alpha), checked by the caller with the value passed to ``check``.
    """

    name: str
    meaning: str
    units: str
    default: object
    kind: str = "real"            # "real" | "whole" | "times" | "choice"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    why_lo: str = ""
    why_hi: str = ""
    hi_text: str = ""
    also: str = ""                # a further condition, in words
    choices: tuple = ()           # ((value, meaning), ...) for kind "choice"
    default_text: str = ""        # the default in words, when its value alone does not say it

    @property
    def option(self) -> str:
        return "--" + self.name.replace("_", "-")

    @property
    def values(self) -> tuple:
        return tuple(c for c, _ in self.choices)

    def default_words(self) -> str:
        if self.default_text:
            return self.default_text
        return show(self.default) if isinstance(self.default, float) else str(self.default)

    def range_text(self, hi=None) -> str:
        """The allowed set, short: "[0, 4]", "(0, inf]", "[-10, 0.565153)" (hi given), ..."""
        if self.kind == "choice":
            return "one of " + ", ".join(self.values)
        if self.kind == "times":
            return "finite numbers >= 0"
        top = _num(hi) if hi is not None else (self.hi_text or _num(self.hi))
        s = f"{'(' if self.lo_open else '['}{_num(self.lo)}, {top}{')' if self.hi_open else ']'}"
        if self.kind == "whole":
            s = "whole numbers in " + s
        return s + (f", {self.also}" if self.also else "")

    def reasons(self) -> str:
        """Why the ends are where they are: "lo: why; hi: why"."""
        if self.kind == "times":
            return self.why_lo
        out = []
        if self.why_lo:
            out.append(f"{_num(self.lo)}: {self.why_lo}")
        if self.why_hi:
            out.append(f"{self.hi_text or _num(self.hi)}: {self.why_hi}")
        return "; ".join(out)

    def allowed(self) -> str:
        """The allowed set with its reasons, in words (for --help and the README)."""
        r = self.reasons()
        return self.range_text() + (f" ({r})" if r else "")

    def number(self, value) -> float:
        """value as a float; SceneError if it is not a number or NaN."""
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise SceneError(f"{self.name} must be a number, got {value!r}; allowed: {self.range_text()}") from None
        if math.isnan(v):
            raise SceneError(f"{self.name} = NaN is not a number; allowed: {self.range_text()}")
        return v

    def check(self, v: float, hi=None, where: str = "") -> None:
        """SceneError naming the violated end (and why it is there) if v is outside the range.

        ``hi``: the value of a parameter-dependent upper bound (``hi_text``); ``where``: the
        parameters it depends on, in words (" for alpha = 250")."""
        top = self.hi if hi is None else hi
        allowed = f"allowed: {self.range_text(hi)}{where}"
        if v <= self.lo if self.lo_open else v < self.lo:
            rel = "at or below" if self.lo_open else "below"
            raise SceneError(f"{self.name} = {show(v)} is {rel} {_num(self.lo)} ({self.why_lo}); {allowed}")
        if v >= top if self.hi_open else v > top:
            rel = "at or above" if self.hi_open else "above"
            bound = _num(top) + (f" = {self.hi_text}" if self.hi_text else "")
            raise SceneError(f"{self.name} = {show(v)} is {rel} {bound} ({self.why_hi}); {allowed}")


def chi_critical(alpha: float) -> float:
    """Flory-Huggins critical chi: (1 + alpha**-0.5)**2 / 2.

    Above it the mixing free energy is non-convex (spinodal), the effective diffusivity turns
    negative for some J and the equilibrium need not be unique: the model is ill-posed.
    """
    return 0.5 * (1.0 + alpha ** -0.5) ** 2


_MU_LO = "a sanity bound, RH = exp(omega_ratio*mu) = e**-128 there at the paper's omega_ratio; the equilibrium rule is stricter"
_MU_HI = "RH = exp(omega_ratio*mu) <= 1: no wetter than pure water"
_SANITY = "a sanity bound"

# The one table of Scene parameters, in the order of the dataclass fields below (and of the CLI
# options and the README table).  Units: the paper's scales (Sec. III): stress and chemical
# potential kB T/Omega_p, time tau = eta a_d**2 Omega_p/(k0 kB T), length a_d (dry radius).
PARAMS = {p.name: p for p in (
    Param("mu0", "ambient chemical potential before t = 0 (the gel starts in uniform equilibrium with it)",
          "kB T/Omega_p", 0.0, lo=-1e6, hi=0.0, why_lo=_MU_LO, why_hi=_MU_HI),
    Param("mu", "ambient chemical potential from t = 0+ (below mu0: drying, above: swelling); "
          "mu = ln(RH)/omega_ratio", "kB T/Omega_p", -5e3, lo=-1e6, hi=0.0, why_lo=_MU_LO, why_hi=_MU_HI,
          also="different from mu0"),
    Param("fd_star", "evaporation limit F_d* on the drying flux F_d = -da/dt (inf: free drying)", "a_d/tau",
          math.inf, lo=0.0, hi=math.inf, lo_open=True, why_lo="a zero limit never dries",
          why_hi="free drying", default_text="inf (free drying)"),
    Param("beta", "permeability exponent: k(phi) = phi/(1 - phi)**beta", "1", 1.5, lo=0.0, hi=4.0,
          why_lo="k(phi) must grow with the porosity phi",
          why_hi=f"{_SANITY} around the literature's 1.5-1.85"),
    Param("omega_ratio", "w = Omega_f/Omega_p: volume of a solvent molecule over that of a polymer molecule",
          "1", 1.28e-4, lo=1e-7, hi=0.1, lo_open=True,
          why_lo=f"{_SANITY}, the osmotic pressure scales as 1/omega_ratio",
          why_hi=f"{_SANITY}, a polymer molecule is far larger than a solvent molecule: the paper has ~1e-4"),
    Param("alpha", "volume per polymer chain over that per solvent molecule (Flory-Huggins mixing entropy)",
          "1", 250.0, lo=1.0, hi=1e6, why_lo="a polymer chain fills at least one solvent site",
          why_hi=f"{_SANITY}, chi's critical value is within 0.2 % of 1/2 there"),
    Param("chi", "Flory-Huggins interaction parameter (enthalpy of mixing); its critical value is "
          f"{chi_critical(250.0):.6g} at the default alpha = 250", "1", 0.4, lo=-10.0, hi=None,
          hi_open=True, hi_text="(1 + alpha**-0.5)**2/2",
          why_lo=f"{_SANITY}, polymer-solvent pairs lie around 0-0.5",
          why_hi="the Flory-Huggins critical value: at or above it the mixing free energy is not convex "
                 "and the equilibrium is not unique"),
    Param("rtol", "relative accuracy target on max_s_theta, t_crossover and t99 (grid ladder and time steps)",
          "1", 1e-3, lo=1e-10, hi=0.1,
          why_lo=f"{_SANITY}, the time steps grow like rtol**-1/3: 120,000 at 1e-10 on 100 cells",
          why_hi=f"{_SANITY}, 10 % is no accuracy target"),
    Param("cells", "cells of one fixed grid, without error estimates (default: the grid ladder chooses them "
          "from rtol and gives error estimates)", "1", None, kind="whole", lo=8, hi=20000,
          why_lo=f"{_SANITY}, the ladder starts at 24",
          why_hi=f"{_SANITY} on the work, ~0.2 us per cell and step and more steps on more cells",
          default_text="none (chosen from rtol)"),
    Param("times", "times at which a(t) is reported (a_at)", "tau", (), kind="times",
          why_lo="t = 0: the initial state", default_text="none"),
    Param("method", "time integration", "-", "auto", kind="choice", choices=(
        ("auto", "ROS34PW2 on the grid ladder, or the closed-form quasi-static model where its error "
                 "estimate is below rtol/2 (very small fd_star)"),
        ("rosenbrock", "ROS34PW2: order 3, L-stable, analytic tridiagonal Jacobian"),
        ("ros2", "ROS2: order 2, L-stable"),
        ("rkc", "RKC2: stabilised explicit, order 2"),
        ("explicit", "Heun at its stability limit: a slow baseline"))),
    Param("grid", "cells in the reference radius", "-", "clustered", kind="choice", choices=(
        ("clustered", "widths shrinking 8x towards the surface (fast drying: a skin grid for the stress peak)"),
        ("uniform", "equal widths"),
        ("paper", "the paper's Eulerian scheme: N equal cells of the current radius (default 100), one grid, "
                  "no extrapolation nor error estimate"))),
)}

# Rules that join parameters (checked in Scene.__post_init__ and sweep.equilibrium); the README and
# --help quote them.  The -2.05e5 is measured (bisection on count_equilibria; tests/cli/test_docs_agree.py).
JOINT_RULES = (
    "mu differs from mu0",
    "chi is below the critical value (1 + alpha**-0.5)**2/2 of the given alpha",
    "at mu0 and at mu the material (omega_ratio, alpha, chi) has one equilibrium, and not a numerically dry "
    "one (J - 1 >= 1e-12): for the paper's material mu >= -2.05e5, RH >= 4e-12",
)

METHODS = PARAMS["method"].values
GRIDS = PARAMS["grid"].values  # paper: the paper's Eulerian scheme (kernels/eulerian, solver.schemes.solve_paper)
# the numeric ranges as (lo, hi) pairs, for callers that want the numbers
MU_RANGE = (PARAMS["mu"].lo, PARAMS["mu"].hi)
BETA_RANGE = (PARAMS["beta"].lo, PARAMS["beta"].hi)
OMEGA_RATIO_RANGE = (PARAMS["omega_ratio"].lo, PARAMS["omega_ratio"].hi)
ALPHA_RANGE = (PARAMS["alpha"].lo, PARAMS["alpha"].hi)
CELLS_RANGE = (PARAMS["cells"].lo, PARAMS["cells"].hi)
RTOL_RANGE = (PARAMS["rtol"].lo, PARAMS["rtol"].hi)
PAPER_GRID_CELLS = 100


def params_markdown() -> str:
    """The README's parameter table (between its ``scene-params`` markers), from PARAMS."""
    def md(s):
        return s.replace("|", "\\|").replace("*", "\\*")

    rows = ["| parameter | CLI option | meaning | units | default | allowed |", "|---|---|---|---|---|---|"]
    for p in PARAMS.values():
        rows.append(f"| `{p.name}` | `{p.option}` | {md(p.meaning)} | {md(p.units)} | {md(p.default_words())} "
                    f"| {md(p.allowed())} |")
    rows.append("")
    rows.append("Together: " + "; ".join(md(r) for r in JOINT_RULES) + ".")
    for p in PARAMS.values():
        if p.kind == "choice":
            rows.append("")
            rows.append(f"`{p.name}`: " + "; ".join(f"`{c}` {md(m)}" for c, m in p.choices) + ".")
    return "\n".join(rows) + "\n"


def _d(name):
    return PARAMS[name].default


@dataclass(frozen=True)
class Scene:
    """Parameters of one scene (dimensionless, as in the paper).  Defaults: the paper's drying
    scene.  Meaning, units, defaults and allowed ranges: ``PARAMS`` (``python -m sweep scene
    --help``, the README's parameter table)."""

    mu0: float = _d("mu0")
    mu: float = _d("mu")
    fd_star: float = _d("fd_star")
    beta: float = _d("beta")
    omega_ratio: float = _d("omega_ratio")
    alpha: float = _d("alpha")
    chi: float = _d("chi")
    rtol: float = _d("rtol")
    cells: int | None = _d("cells")
    times: tuple = _d("times")
    method: str = _d("method")
    grid: str = _d("grid")

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731  (frozen dataclass)
        P = PARAMS
        fd = self.fd_star
        if isinstance(fd, str) and fd.strip().lower() in ("inf", "infinity", "free"):
            set_("fd_star", math.inf)
        for name in ("mu0", "mu", "fd_star", "beta", "omega_ratio", "alpha", "rtol"):
            v = P[name].number(getattr(self, name))
            P[name].check(v)
            set_(name, v)
        if self.mu == self.mu0:
            raise SceneError(f"mu = {show(self.mu)} equals mu0: nothing would happen; "
                             f"allowed: mu in {P['mu'].range_text()}")
        chi = P["chi"].number(self.chi)
        P["chi"].check(chi, hi=chi_critical(self.alpha), where=f" for alpha = {show(self.alpha)}")
        set_("chi", chi)
        if self.cells is not None:
            c = P["cells"].number(self.cells)
            if math.isinf(c) or c != int(c):
                raise SceneError(f"cells = {show(c)} is not a whole number; allowed: {P['cells'].range_text()}")
            P["cells"].check(c)
            set_("cells", int(c))
        times = tuple(P["times"].number(t) for t in (self.times or ()))
        for t in times:
            if not t >= 0.0 or math.isinf(t):
                raise SceneError(f"times = {show(t)} is not finite and >= 0; allowed: {P['times'].range_text()}")
        set_("times", times)
        for name in ("method", "grid"):
            v = getattr(self, name)
            if v not in P[name].values:
                raise SceneError(f"{name} = {v!r} is not known; allowed: {P[name].range_text()}")
        from .equilibrium import check_unique_equilibrium

        check_unique_equilibrium(self)

    @property
    def drying(self) -> bool:
        return self.mu < self.mu0

    def replace(self, **changes) -> "Scene":
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        kw.update(changes)
        return Scene(**kw)


# Resolution policy (measured: docs/numerics.md "Grid convergence").  With cells=None a scene is
# solved on a ladder of grids N0, 2 N0, 4 N0, ... and the observables that converge smoothly are
# Richardson-extrapolated (order 2, the measured asymptotic order) from the two finest grids
# (the last one may be MAX_CELLS itself, a ratio r in [1.5, 2): _next_cells, /(r**2 - 1)).
# The ladder stops when the error estimate of every target observable is below rtol, or at
# MAX_CELLS with resolved = 0 (the values and their error estimates are still reported):
#   |x_2N - x_N| / 3 of the last pair (the estimated error of the fine grid, an upper bound for
#   the extrapolated value in the asymptotic range), or, from three levels on, the change of the
#   extrapolated value between the last two pairs when that is smaller (an estimate of the error
#   of the previous extrapolation, so again an upper bound of the last one's when converging).
# The time-integration tolerance is rtol * TIME_TOL_FACTOR so that grid differences dominate, and
# rtol itself for fast drying (Pe >= PE_LOOSE_TIME): there the steps are set by the drying front
# crossing the cells more than by the tolerance: on the fracture-map workload (F_d* 6.8e4..1e6 x
# 3 beta) going from tol = rtol/4 to rtol moved max_s_theta by <= 2.6e-5, t_crossover by <= 1.1e-5
# and t99 by <= 1.3e-4, for 25 % fewer steps; below, slow near-uniform drying makes the maximum
# sensitive to the time tolerance (it moved by up to 6e-4 at F_d* ~ 2e2 on 24/48 cells).
# The first grid grows with the drying Peclet number Pe = F_d* / D(J_eq) (D: effective diffusivity
# at the equilibrium state, i.e. in the dry skin that carries the maximum) and with 1/sqrt(rtol):
# N0 = GRID_C Pe**GRID_Q (rtol / 1e-3)**-0.5.  Calibrated on 108 drying scenes (F_d* 1e2..1e6 x
# beta 1..2.5, chi 0/0.4, w 5e-5..5e-4, mu* -5e3/-2e4): the smallest N whose pair (N, 2N) meets
# 1e-3 on both targets fits 39 Pe**0.40 (log residual std 0.21); GRID_C = 45 is 1.15x that, so most
# scenes stop after two levels.  Too coarse a start costs a third level (~4x); too fine ~N^2 (the
# drying front crosses every cell, so steps grow like N).  Free drying and swelling use
# BASE_CELLS (the free-drying maximum sits at the surface at t = 0+ and needs no skin resolution).
BASE_CELLS = 48
GRID_C = 45.0
GRID_Q = 0.4
MIN_CELLS = 24
MAX_CELLS = 1600
TIME_TOL_FACTOR = 0.25
PE_LOOSE_TIME = 10.0
SETTLE = 1e-5
T_MAX = 1e6
MAX_STEPS = 2_000_000
TARGETS = ("max_s_theta", "t_crossover")          # the accuracy target of a scene
EXTRAPOLATED = ("max_s_theta", "t_crossover", "t50", "t90", "t99")
PEAK_DROP = 0.05   # peak-only runs stop once max_r s_t is falling and 5 % below its maximum
TIME_COURSE = ("t50", "t90", "t99", "a_final", "t_final")   # (and a_at): need the run to equilibrium


def resolve(scene: Scene):
    """(method name, method code, time-integration tolerance) for a scene."""
    from kernels.solve import M_HEUN, M_RKC2, M_ROS2, M_ROS34

    method = "rosenbrock" if scene.method == "auto" else scene.method
    code = {"rosenbrock": M_ROS34, "ros2": M_ROS2, "rkc": M_RKC2, "explicit": M_HEUN}[method]
    if scene.cells is not None or (drying_peclet(scene) or 0.0) >= PE_LOOSE_TIME:
        return method, code, scene.rtol
    return method, code, scene.rtol * TIME_TOL_FACTOR


def solve_on_grid(scene: Scene, cells: int, tol: float, trace_rows: int = 0, peak_drop: float = 0.0,
                  times=None, r_skin=None) -> dict:
    """One solve of the scene on one grid of ``cells`` cells (no extrapolation).

    peak_drop > 0 (drying): stop once the stress peak and t_crossover are final (kernels.solve
    _peak_final); the time-course keys (t50..t99, a_at, a_final, t_final) are then None
    (``a_stop``, ``t_stop``: where the run ended, either way).  ``times`` overrides scene.times
    (the a(t) report times).  ``r_skin``: the skin grid (kernels.grid.skin_faces) instead of
    scene.grid."""
    from kernels import grid, solve, state, status
    from kernels.laws import a_eq as a_eq_fn

    method, code, _ = resolve(scene)
    w, al, ch = scene.omega_ratio, scene.alpha, scene.chi
    a0 = a_eq_fn(scene.mu0, w, al, ch)
    aeq = a_eq_fn(scene.mu, w, al, ch)
    R_f = grid.reference_faces(cells, scene.grid) if r_skin is None else grid.skin_faces(cells, r_skin, SKIN_FRACTION)
    dvref, Rc = grid.geometry(R_f)
    v = grid.uniform_state(R_f, a0 ** 3)
    times_in = tuple(scene.times if times is None else times)
    times = np.asarray(times_in, dtype=float)
    order = np.argsort(times, kind="stable")
    times = times[order]
    a_at = np.full(times.shape, np.nan)
    trace = np.zeros((trace_rows, state.NTRACE_COLS))
    obs = state.OBS.new()
    work, vec, surf, tmp = state.scratch(cells)
    h0 = 1e-14
    t0 = time.perf_counter()
    st = solve.solve_scene(code, v, dvref, Rc, w, al, ch, scene.beta, scene.mu, scene.fd_star, a0, aeq,
                           tol, h0, T_MAX, MAX_STEPS, SETTLE, times, a_at, trace, obs, work, vec, surf, tmp,
                           peak_drop, None if code == solve.M_ROS34 else 1)  # None: the default stepper only
    wall = time.perf_counter() - t0
    a_at_out = np.empty_like(a_at)
    a_at_out[order] = a_at
    a_at_list = [state.nan2none(x) for x in a_at_out]
    rb = state.OBS.readback(obs, trace if trace_rows else None)
    own = _a_at_own_err(times_in, a_at_list, a0, aeq, rb["a_final"], rb["t_final"], tol)
    out = {
        "a0": float(a0),
        "a_eq": float(aeq),
        **rb,
        "a_at": a_at_list,
        # one grid: no estimate of its grid error, so a bound only where a_at = a_eq (after t_final)
        "a_at_err": [e if (t <= 0.0 or t > rb["t_final"]) else None for t, e in zip(times_in, own)],
        "wall_s": wall,
        "method": method,
        "cells": cells,
        "grid": scene.grid if r_skin is None else "skin",
        "r_skin": None if r_skin is None else float(r_skin),
        "a_stop": rb["a_final"],
        "t_stop": rb["t_final"],
        "status": status.word(st),
        "status_code": int(st),
        "message": status.message(st),
    }
    if out["stopped"] == "peak":
        out["message"] = "stopped once the stress peak and t_crossover were final"
        for k in TIME_COURSE:
            out[k] = None
        out["a_at"] = [None] * len(out["a_at"])
        out["a_at_err"] = [None] * len(out["a_at"])
    return out


def _a_at_own_err(times, a_at, a0, a_eq, a_final, t_final, tol):
    """Per requested time, the error of one grid's a(t) apart from its grid error (None where a_at
    is None): 0 at t <= 0 (a0, exact); else the step control's tolerance on a, A_TOL_FACTOR tol
    min(a, |a0 - a_eq|) (the time-integration part: measured global errors of a are 0.1-0.3 of it,
    e.g. free drying, 96/192 cells, tol 2.5e-4: <= 8e-6 against 3e-5), plus, after t_final, where
    a_at = a_eq (kernels.solve: the run stopped settled), the settling bound |a(t_final) - a_eq|
    (a approaches a_eq monotonically)."""
    from kernels.solve import A_TOL_FACTOR

    da = abs(a0 - a_eq)
    out = []
    for t, a in zip(times, a_at):
        if a is None:
            out.append(None)
        elif t <= 0.0:
            out.append(0.0)
        else:
            e = A_TOL_FACTOR * tol * min(abs(a), da)
            if t > t_final:
                e += abs(a_final - a_eq)
            out.append(float(e))
    return out


def _a_at_ladder(coarse: dict, fine: dict, tol: float, times):
    """(a_at, a_at_err) of a ladder from its two finest levels: Richardson (order 2) as t50..t99,
    with the error bound |a_2N - a_N| r/(r**2 - 1) (r = N_fine/N_coarse) plus the levels' own
    time-integration and settling parts (_a_at_own_err) weighted as in the extrapolation.

    Why r/(r**2 - 1) and not the other keys' 1/(r**2 - 1): a(t) converges like t50, which in free
    drying is not yet at order 2 on the ladder's grids (successive-difference ratios 2.2-2.8 on
    48..384 cells at t = 1e-6..2e-4, 3.1-3.5 on 768/1536; t50 alike), where |a_2N - a_N|/3 would
    understate the extrapolated value's error by up to 1.3x; r/(r**2 - 1) (2/3 for r = 2) bounds it
    for any order >= 1.  Evaporation-limited drying (F_d* 1e4) and swelling are at order 2 (ratios
    3.5-4), where this is a 2x margin."""
    r = fine["cells"] / coarse["cells"]
    c = 1.0 / (r * r - 1.0)
    own_c = _a_at_own_err(times, coarse["a_at"], coarse["a0"], coarse["a_eq"], coarse["a_final"],
                          coarse["t_final"], tol)
    own_f = _a_at_own_err(times, fine["a_at"], fine["a0"], fine["a_eq"], fine["a_final"], fine["t_final"], tol)
    vals, errs = [], []
    for ac, af, ec, ef in zip(coarse["a_at"], fine["a_at"], own_c, own_f):
        if ac is None or af is None:
            vals.append(None)
            errs.append(None)
            continue
        # clipped to [a0, a_eq] as the levels' own values are (kernels.solve: why)
        lo, hi = min(fine["a0"], fine["a_eq"]), max(fine["a0"], fine["a_eq"])
        vals.append(min(hi, max(lo, af + c * (af - ac))))
        errs.append(abs(af - ac) * r * c + (1.0 + c) * ef + c * ec)
    return vals, errs


def drying_peclet(scene: Scene):
    """Pe = F_d* / D(J_eq) of a drying scene with a finite limit, else None."""
    import math as _m

    from kernels.laws import a_eq as a_eq_fn
    from kernels.laws import effective_diffusivity

    if not (scene.drying and _m.isfinite(scene.fd_star)):
        return None
    w, al, ch = scene.omega_ratio, scene.alpha, scene.chi
    J_eq = a_eq_fn(scene.mu, w, al, ch) ** 3
    return scene.fd_star / effective_diffusivity(J_eq, w, al, ch, scene.beta)


def first_grid(scene: Scene) -> int:
    """First grid of the ladder: GRID_C Pe**GRID_Q (rtol/1e-3)**-0.5 (BASE_CELLS without a finite
    drying limit), rounded up to a multiple of 8 in [MIN_CELLS, MAX_CELLS/2]."""
    import math as _m

    pe = drying_peclet(scene)
    n = BASE_CELLS if pe is None else GRID_C * pe ** GRID_Q * (scene.rtol / 1e-3) ** -0.5
    n = int(_m.ceil(n / 8.0 - 1e-9)) * 8
    return max(MIN_CELLS, min(MAX_CELLS // 2, n))


def cost_hint(scene: Scene) -> float:
    """Relative cost of a scene for scheduling (longest first): the finest grid of a two-level
    ladder, squared (the drying front crosses every cell, and each step costs N); for fast drying
    the skin peak ladder's plus the time-course ladder's."""
    if scene.cells is not None:
        return float(scene.cells) ** 2
    if scene.grid == "clustered" and (drying_peclet(scene) or 0.0) >= PE_SPLIT:
        # skin peak ladder + the time-course ladder (three levels from TIME_FIRST_GRID)
        return float(2 * skin_first_grid(scene)) ** 2 + float(4 * TIME_FIRST_GRID) ** 2
    return float(2 * first_grid(scene)) ** 2


def _richardson_div(coarse: dict, fine: dict) -> float:
    """r**2 - 1 for the refinement ratio r = N_fine / N_coarse (3 for the usual doubling)."""
    r = fine["cells"] / coarse["cells"]
    return r * r - 1.0


def _extrapolate(coarse: dict, fine: dict, key: str):
    """Richardson value (order 2) of one observable from grids N and r N (r = 2, or less for a
    last level at MAX_CELLS); None if missing."""
    xc, xf = coarse.get(key), fine.get(key)
    if xc is None or xf is None:
        return None
    return xf + (xf - xc) / _richardson_div(coarse, fine)


# Quasi-static shortcut (appendix Quasi-static model).  Its error on max_s_theta is linear in F_d*
# and, across materials, QS_C * F_d* / D(J*) with D the effective diffusivity at the state of the
# quasi-static maximum J* = 3 sqrt 3 (a = sqrt 3): QS_C = 0.345 +- 2 % measured for beta 1..2.5,
# w 5e-5..5e-4, chi 0..0.4, mu -5e3..-2e4 (tests/kernels/test_quasistatic.py re-measures it).
# It is used, for method "auto" with cells=None, when twice that estimate is below rtol.
QS_C = 0.345
QS_SAFETY = 2.0


def quasi_static_error(scene: Scene):
    """Estimated relative error of the closed-form max_s_theta, or None where it does not apply
    (swelling; a quasi-static maximum not at a = sqrt 3 inside the path; free drying)."""
    import math as _m

    from kernels.laws import a_eq as a_eq_fn
    from kernels.laws import effective_diffusivity

    if not scene.drying or not _m.isfinite(scene.fd_star):
        return None
    w, al, ch = scene.omega_ratio, scene.alpha, scene.chi
    a0 = a_eq_fn(scene.mu0, w, al, ch)
    aeq = a_eq_fn(scene.mu, w, al, ch)
    if not (aeq < _m.sqrt(3.0) < a0):
        return None
    D = effective_diffusivity(3.0 * _m.sqrt(3.0), w, al, ch, scene.beta)
    return QS_C * scene.fd_star / D


def run_quasi_static(scene: Scene) -> dict:
    """The closed-form quasi-static model with the run_scene keys (method 'quasi-static')."""
    from kernels.laws import a_eq as a_eq_fn
    from kernels.quasistatic import quasistatic_scene

    t0 = time.perf_counter()
    w, al, ch = scene.omega_ratio, scene.alpha, scene.chi
    a0 = a_eq_fn(scene.mu0, w, al, ch)
    aeq = a_eq_fn(scene.mu, w, al, ch)
    o = np.zeros(7)
    quasistatic_scene(a0, aeq, scene.fd_star, o)
    err = quasi_static_error(scene)
    t_eq = o[3]
    da = abs(a0 - aeq)
    sign = 1.0 if aeq > a0 else -1.0
    a_at = [float(aeq if scene.fd_star * t >= da else a0 + sign * scene.fd_star * max(t, 0.0)) for t in scene.times]
    # a(t) of the full model equals a0 - F_d* t exactly while the limit binds (the capped outflow is
    # a^2 F_d*), i.e. until its t_c; after it lags the closed form, by at most F_d* (t_eq - t_c)
    # (it lies between a_qs(t) and a(t_c)).  So the bound is F_d* t_crossover_err from
    # t_eq - t_crossover_err on, 0 before.
    dt_c = 0.1 * err * t_eq
    a_at_err = [float(scene.fd_star * dt_c) if t > t_eq - dt_c else 0.0 for t in scene.times]
    return {
        "a0": float(a0), "a_eq": float(aeq), "a_final": float(aeq), "t_final": float(t_eq),
        "max_s_theta": float(o[0]), "t_max_s_theta": float(o[1]), "r_max_s_theta": float(o[2]),
        "max_at_surface": True,  # uniform: the surface carries the maximum too
        "t_crossover": float(t_eq), "t50": float(o[4]), "t90": float(o[5]), "t99": float(o[6]),
        "a_at": a_at, "a_at_err": a_at_err, "fd_initial": float(scene.fd_star), "min_J": float(aeq ** 3), "events": 1,
        "t_crossover_last": float(t_eq), "recaps": 0,
        "zooms": 0, "fd_max": float(scene.fd_star), "steps": 0, "rejected": 0, "rhs_evals": 0,
        "wall_s": time.perf_counter() - t0, "method": "quasi-static", "cells": 0, "grid": scene.grid,
        "status": "ok", "status_code": 0,
        "message": f"closed-form quasi-static model (estimated error {err:.2g} < rtol/{QS_SAFETY:g})",
        "max_s_theta_err": float(err * o[0]),
        # measured: the quasi-static t_c is ~100x closer to the full model than its max stress
        "t_crossover_err": float(dt_c),
        "extrapolated": False, "resolved": 1, "levels": [], "warnings": [],   # meets rtol: tolerance_warnings
        # the other keys of a solver run (tests/kernels/test_state.py): the uniform sphere has its
        # maximum everywhere and reaches equilibrium, its surface too, at t_eq
        "phi_s_crossover": float(1.0 - 1.0 / aeq ** 3), "ever_capped": True, "max_s_theta_surface": float(o[0]),
        "max_s_theta_cells": float(o[0]), "jac_evals": 0, "rejected_domain": 0, "stopped": "settled",
        "a_stop": float(aeq), "t_stop": float(t_eq), "r_skin": None, "t50_err": None, "t90_err": None, "t99_err": None,
    }


def run_scene(scene: Scene, trace_rows: int = 0) -> dict:
    """Solve one scene; returns the observables as a flat dict (the ``--json`` keys).

    With ``scene.cells`` given: one grid, as asked.  With ``cells=None`` (the default): the
    grid ladder of the resolution policy above; the result carries the extrapolated values, their
    error estimates ``<key>_err``, the finest grid's other observables and ``cells`` = the finest
    grid; ``levels`` lists the grids, ``wall_s``/``steps``/``rhs_evals`` add up all of them.
    ``trace_rows`` > 0 also returns ``trace`` (of the finest grid): per accepted step t, a, F_d,
    phi_s, max_r s_t, mu_s, capped.  No fields are stored otherwise.
    """
    _, _, tol = resolve(scene)
    if scene.grid == "paper":
        # the paper's uniformly stretched Eulerian grid, for comparison with its figures: one grid,
        # no extrapolation (its values depend on the grid; docs/numerics.md)
        from solver.schemes import solve_paper

        out = solve_paper(scene, scene.cells or PAPER_GRID_CELLS, rtol=scene.rtol)
        out.setdefault("levels", [out["cells"]])
        out.setdefault("a_at", [None] * len(scene.times))  # the paper grid does not report a(t)
        out.setdefault("a_at_err", [None] * len(scene.times))
        for k in TARGETS:
            out.setdefault(k + "_err", None)
        out.setdefault("extrapolated", False)
        out.setdefault("resolved", -1)
        out["warnings"] = tolerance_warnings(scene, out)   # 2.704 at F_d* = 1e4 (converged 2.930): say so
        return out
    if scene.method == "auto" and scene.cells is None and not trace_rows:
        e = quasi_static_error(scene)
        if e is not None and QS_SAFETY * e <= scene.rtol:
            return run_quasi_static(scene)
    if scene.cells is not None:
        out = solve_on_grid(scene, scene.cells, tol, trace_rows)
        out["levels"] = [scene.cells]
        for k in TARGETS:
            out[k + "_err"] = None
        out["extrapolated"] = False
        out["resolved"] = -1  # one grid as asked: no error estimate
        out["warnings"] = tolerance_warnings(scene, out)
        return out
    if scene.drying and not trace_rows and (drying_peclet(scene) or 0.0) >= PE_SPLIT:
        return _run_split(scene, tol)
    done = TARGETS + TIME_TARGETS
    lad = _ladder(scene, tol, first_grid(scene), TARGETS + TIME_REPORTED, trace_rows=trace_rows, done_keys=done)
    out = _ladder_result(scene, lad, TARGETS + TIME_REPORTED, done_keys=done)
    if trace_rows and "trace" not in out:
        out["trace"] = solve_on_grid(scene, out["cells"], tol, trace_rows)["trace"]
    out["warnings"] = tolerance_warnings(scene, out)
    return out


# Fast drying (Pe >= PE_SPLIT): each group of observables gets the resolution it needs.  The stress
# peak and t_crossover need fine grids but only the start of the run (the peak-stop rule), the
# time course (t50..t99, a(t), a_final) the whole run but coarse grids (its error is set by the bulk,
# not the skin).  Two ladders: peak runs stopped at the peak (kernels.solve._peak_final, tested in
# tests/kernels/test_peak_stop.py) from first_grid, and full runs from TIME_FIRST_GRID with their
# own error estimates on t50, t90, t99.  Below PE_SPLIT one ladder of full runs serves both:
# measured (wall of the single ladder / the split, beta 1.5 and 1.85): 0.62-0.97 at Pe 15-35 (the
# extra coarse runs cost more than the stopped tails save), 0.85 and 1.19 at Pe ~50, 1.07-1.82 at
# Pe 71-164 (F_d* 5e5-1e6).
PE_SPLIT = 60.0
TIME_FIRST_GRID = 48
TIME_TARGETS = ("t99",)            # the drying time; t50, t90 get estimates but no criterion
TIME_REPORTED = ("t50", "t90", "t99")


def _ladder(scene: Scene, tol: float, cells: int, targets, trace_rows: int = 0, peak_drop: float = 0.0,
            times=None, done_keys=None, r_skin=None) -> dict:
    """Solve on N, 2N, 4N, ... until the error estimate of every one of done_keys (default: the
    targets; estimates are made for all targets) is below rtol, or MAX_CELLS."""
    done_keys = targets if done_keys is None else done_keys
    levels = []
    extrap_prev = None
    extrap, errs, done = {}, {}, False
    while True:
        r = solve_on_grid(scene, cells, tol, trace_rows if _next_cells(cells) is None else 0, peak_drop=peak_drop,
                          times=times, r_skin=r_skin)
        levels.append(r)
        if r["status_code"] != 0 or len(levels) < 2:
            if r["status_code"] != 0:
                break
            cells *= 2
            continue
        coarse, fine = levels[-2], levels[-1]
        extrap = {k: _extrapolate(coarse, fine, k) for k in EXTRAPOLATED}
        errs = {}
        for k in targets:
            x = extrap[k]
            if x is None:
                errs[k] = None
                continue
            errs[k] = abs(fine[k] - coarse[k]) / _richardson_div(coarse, fine)
            if extrap_prev is not None and extrap_prev.get(k) is not None:
                errs[k] = min(errs[k], abs(x - extrap_prev[k]))
        done = all(errs[k] is None or errs[k] <= scene.rtol * abs(extrap[k]) for k in done_keys)
        nxt = _next_cells(cells)
        if done or nxt is None:
            break
        extrap_prev = extrap
        cells = nxt
    return dict(levels=levels, extrap=extrap, errs=errs, done=done, cells=cells, tol=tol,
                times=tuple(scene.times if times is None else times))


LAST_RATIO_MIN = 1.5   # a last level at MAX_CELLS only if it refines by at least this much


def _next_cells(cells: int):
    """The ladder's next grid: 2N, or MAX_CELLS as a last, shorter step when 2N would pass it and
    MAX_CELLS >= LAST_RATIO_MIN N (Richardson with r = MAX_CELLS/N); None at the end."""
    if 2 * cells <= MAX_CELLS:
        return 2 * cells
    last = (MAX_CELLS // 8) * 8
    return last if last >= LAST_RATIO_MIN * cells else None


def _ladder_result(scene: Scene, lad: dict, targets, done_keys=None) -> dict:
    """The finest level's dict with the extrapolated values, estimates and the ladder's totals."""
    levels, extrap, errs, done = lad["levels"], lad["extrap"], lad["errs"], lad["done"]
    out = dict(levels[-1])
    if len(levels) >= 2 and out["status_code"] == 0:
        for k in EXTRAPOLATED:
            out[k] = extrap[k]
        for k in targets:
            out[k + "_err"] = errs[k]
        out["a_at"], out["a_at_err"] = _a_at_ladder(levels[-2], levels[-1], lad["tol"], lad["times"])
        out["extrapolated"] = True
        out["resolved"] = 1 if done else 0
        if not done:
            out["message"] = (f"{out['message']}; the error estimate is above rtol = {scene.rtol:g} at the finest grid "
                              f"({lad['cells']} cells): " + ", ".join(
                                  f"{k} ~ {errs[k] / abs(extrap[k]):.2g} relative" for k in (done_keys or targets)
                                  if errs[k] is not None and extrap[k]))
    else:
        for k in targets:
            out[k + "_err"] = None
        out["extrapolated"] = False
        out["resolved"] = -1
    out["levels"] = [lv["cells"] for lv in levels]
    for k in ("wall_s", "steps", "rhs_evals", "rejected"):
        out[k] = sum(lv[k] for lv in levels)
    return out


def tolerance_warnings(scene: Scene, out: dict) -> list:
    """Why a result falls short of ``scene.rtol``, one line each; empty exactly when resolved == 1.

    Every path of run_scene that can return without meeting rtol says so here (and in
    ``resolved``): one grid as asked (``cells`` given, or ``grid = "paper"``: no estimate, the
    values are those of that grid), the ladder stopped at MAX_CELLS above rtol, a failed scene.
    The quasi-static shortcut meets rtol by its calibrated estimate (resolved = 1): measured
    against the full ladder at F_d* = 1e-2 and 1e-1, max_s_theta within 1.3e-6 and 2.6e-5, t50,
    t99 and t_crossover within 2.6e-6."""
    resolved, rtol = out.get("resolved"), scene.rtol
    if resolved == 1:
        return []
    if out.get("status_code", 0) != 0:
        return [f"no error estimate: the scene did not finish (status {out.get('status')}), "
                f"so rtol = {rtol:g} is not met"]
    if resolved == 0:
        over = [f"{k} ~ {out[k + '_err'] / abs(out[k]):.2g}" for k in TARGETS + TIME_TARGETS
                if out.get(k + "_err") is not None and out.get(k) and out[k + "_err"] > rtol * abs(out[k])]
        finest = f"{max(out['levels'])} cells" + (f", time course {max(out['time_levels'])} cells"
                                                  if out.get("time_levels") else "")
        return [f"does not meet rtol = {rtol:g}: the grid ladder stopped at its finest grid ({finest}; MAX_CELLS = "
                f"{MAX_CELLS}) with relative error estimates " + (", ".join(over) if over else "above rtol")]
    if scene.grid == "paper":
        return [f"rtol = {rtol:g} is not checked: grid = paper is one grid of {out['cells']} cells (the paper's "
                "Eulerian scheme), no error estimate, values of that grid (they differ from the converged ones: "
                "docs/numerics.md); rtol sets only its time-step tolerance"]
    if scene.cells is not None:
        return [f"rtol = {rtol:g} is not checked: cells = {scene.cells} asks for one grid, no error estimate; "
                "rtol sets only the time-step tolerance (leave cells unset for the grid ladder)"]
    return [f"rtol = {rtol:g} is not checked: no error estimate"]


# The skin grid of the peak ladder (docs/numerics.md "Skin grid").  Before the stress peak of fast
# drying the dry skin grows from the surface to a depth set by the solvent lost, and the error of
# max_s_theta and t_crossover is set by the cell width where the drying front passes, not at the
# surface nor in the core (at F_d* = 1e6, beta 1.5: the same values on grids with 8x-2048x surface
# clustering at equal N, and on skin grids with equal skin widths and different cores).  So the
# peak ladder puts SKIN_FRACTION of its cells, uniformly, in [r_skin, 1]: r_skin from a coarse
# pilot peak run, by the mass balance of a sharp front at the pilot's stop (a_stop):
#     R_s^3 = 1 - (a0^3 - a_stop^3) / (a0^3 - a_eq^3),   1 - r_skin = SKIN_MARGIN (1 - R_s),
# repeated once on the pilot's own skin grid (the first pilot's skin may be a cell or two).  First
# grid SKIN_C Pe**GRID_Q (rtol/1e-3)**-0.5: calibrated on 13 scenes (F_d* 4.6e5..3e6 x beta
# 1.5..2.5, chi 0, w 5e-4, mu* -2e4, alpha 100), whose smallest two-level N lay at 0.6..1.1 of
# 20 Pe**0.4; at equal accuracy the skin grid needs ~1/2 to 1/3 of the clustered grid's cells.
SKIN_FRACTION = 0.9
SKIN_MARGIN = 1.1
SKIN_C = 22.0
SKIN_PILOT_CELLS = 48
SKIN_R_RANGE = (0.02, 0.995)


def skin_radius(scene: Scene, tol: float):
    """(r_skin, pilots): r_skin of the peak ladder's skin grid from two pilot peak runs on
    SKIN_PILOT_CELLS cells (fewer at loose rtol), or None if a pilot did not stop at the peak (the
    peak ladder then uses scene.grid); pilots: their result dicts (for the cost totals)."""
    r_skin, pilots = None, []
    # SKIN_PILOT_CELLS, or half the first skin grid when that is smaller (loose rtol: 24-cell pilots
    # place r_skin within 2-4 % of 1 - r_skin of the 48-cell ones, well inside the margin)
    cells = max(MIN_CELLS, min(SKIN_PILOT_CELLS, 8 * math.ceil(skin_first_grid(scene) / 16.0)))
    for _ in range(2):
        p = solve_on_grid(scene, cells, tol, peak_drop=PEAK_DROP, times=(), r_skin=r_skin)
        pilots.append(p)
        if p["status_code"] != 0 or p["stopped"] != "peak":
            return None, pilots
        a0c, aeqc = p["a0"] ** 3, p["a_eq"] ** 3
        rs3 = 1.0 - (a0c - p["a_stop"] ** 3) / (a0c - aeqc)
        r = 1.0 - SKIN_MARGIN * (1.0 - max(rs3, 0.0) ** (1.0 / 3.0))
        r_skin = min(max(r, SKIN_R_RANGE[0]), SKIN_R_RANGE[1])
    return r_skin, pilots


def skin_first_grid(scene: Scene) -> int:
    """First grid of the skin peak ladder: SKIN_C Pe**GRID_Q (rtol/1e-3)**-0.5, rounded up to a
    multiple of 8 in [MIN_CELLS, MAX_CELLS/2]."""
    n = SKIN_C * drying_peclet(scene) ** GRID_Q * (scene.rtol / 1e-3) ** -0.5
    n = int(math.ceil(n / 8.0 - 1e-9)) * 8
    return max(MIN_CELLS, min(MAX_CELLS // 2, n))


def _run_split(scene: Scene, tol: float) -> dict:
    """Fast drying: the peak ladder (runs stopped at the peak, on the skin grid) plus the
    time-course ladder (full runs on scene.grid)."""
    r_skin, pilots = skin_radius(scene, tol) if scene.grid == "clustered" else (None, [])
    n1 = first_grid(scene) if r_skin is None else skin_first_grid(scene)
    peak = _ladder_result(scene, _ladder(scene, tol, n1, TARGETS, peak_drop=PEAK_DROP, times=(), r_skin=r_skin),
                          TARGETS)
    for k in ("wall_s", "steps", "rhs_evals", "rejected"):
        peak[k] += sum(p[k] for p in pilots)
    timec = _ladder_result(scene, _ladder(scene, tol, TIME_FIRST_GRID, TIME_REPORTED, done_keys=TIME_TARGETS),
                           TIME_REPORTED,
                           done_keys=TIME_TARGETS)
    out = dict(peak)
    for k in TIME_COURSE + ("a_at", "a_at_err"):
        out[k] = timec[k]
    out["min_J"] = min(peak["min_J"], timec["min_J"])
    if peak.get("stopped") == "peak":
        # a re-engagement after the peak stop would only be seen by the full (coarse) runs; without
        # one, the last release is the first, t_crossover, at the peak ladder's accuracy
        out["recaps"] = timec["recaps"]
        out["t_crossover_last"] = out["t_crossover"] if timec["recaps"] == 0 else timec["t_crossover_last"]
    for k in TIME_REPORTED:
        out[k + "_err"] = timec.get(k + "_err")
    out["time_levels"] = timec["levels"]
    out["time_resolved"] = timec["resolved"]
    out["r_skin"] = r_skin
    if r_skin is not None:
        out["grid"] = "skin+" + scene.grid   # the peak ladder on the skin grid, the time course on scene.grid
    if peak["resolved"] >= 0 and timec["resolved"] >= 0:
        out["resolved"] = min(peak["resolved"], timec["resolved"])  # as the single ladder: targets and t99
    for k in ("wall_s", "steps", "rhs_evals", "rejected"):
        out[k] = peak[k] + timec[k]
    if timec["status_code"] != 0 and out["status_code"] == 0:
        out["status"], out["status_code"], out["message"] = timec["status"], timec["status_code"], timec["message"]
    elif out["status_code"] == 0:
        out["message"] = ("stress peak and t_crossover from runs stopped once final; time course from runs to "
                          "equilibrium" + ("" if timec["resolved"] == 1 else
                                           f" (its error estimate is above rtol: {timec['message']})"))
        if peak["resolved"] != 1:
            out["message"] = peak["message"] + "; " + out["message"]
    out["warnings"] = tolerance_warnings(scene, out)
    return out


def run_batch(scenes) -> list:
    """Run several scenes in one call (one result dict each, in order)."""
    return [run_scene(s) for s in scenes]
