"""One scene: a sphere, one parameter set, one sudden change of the ambient chemical potential.

``Scene`` is frozen and validated on construction against ``PARAMS``, the one table of every
parameter's meaning, units, default and allowed range (with the reason for each end).  The
CLI's ``--help`` and error messages and the README's parameter table are produced from it
(tests/cli/test_docs_agree.py checks the README is current); every message names the
parameter, what is wrong and what is allowed.  ``run_scene`` is pure, picklable and never
writes files; it hands the scene to the solver package (solver.resolution: the grid ladder and
its rules, solver.policy: their calibrated constants, solver.driver: the compiled solver), and
the physics checks of validation are solver.physics's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from solver.physics import chi_critical, equilibrium_problem
from solver.policy import DEFAULT_POLICY, Policy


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
    kind: str = "real"  # "real" | "whole" | "times" | "choice"
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    why_lo: str = ""
    why_hi: str = ""
    hi_text: str = ""
    also: str = ""  # a further condition, in words
    choices: tuple = ()  # ((value, meaning), ...) for kind "choice"
    default_text: str = ""  # the default in words, when its value alone does not say it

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


_MU_LO = (
    "a sanity bound, RH = exp(omega_ratio*mu) = e**-128 there at the paper's omega_ratio; "
    "the equilibrium rule is stricter"
)
_MU_HI = "RH = exp(omega_ratio*mu) <= 1: no wetter than pure water"
_SANITY = "a sanity bound"

# The one table of Scene parameters, in the order of the dataclass fields below (and of the CLI
# options and the README table).  Units: the paper's scales (Sec. III): stress and chemical
# potential kB T/Omega_p, time tau = eta a_d**2 Omega_p/(k0 kB T), length a_d (dry radius).
PARAMS = {
    p.name: p
    for p in (
        Param(
            "mu0",
            "ambient chemical potential before t = 0 (the gel starts in uniform equilibrium with it)",
            "kB T/Omega_p",
            0.0,
            lo=-1e6,
            hi=0.0,
            why_lo=_MU_LO,
            why_hi=_MU_HI,
        ),
        Param(
            "mu",
            "ambient chemical potential from t = 0+ (below mu0: drying, above: swelling); mu = ln(RH)/omega_ratio",
            "kB T/Omega_p",
            -5e3,
            lo=-1e6,
            hi=0.0,
            why_lo=_MU_LO,
            why_hi=_MU_HI,
            also="different from mu0",
        ),
        Param(
            "fd_star",
            "evaporation limit F_d* on the drying flux F_d = -da/dt (inf: free drying)",
            "a_d/tau",
            math.inf,
            lo=0.0,
            hi=math.inf,
            lo_open=True,
            why_lo="a zero limit never dries",
            why_hi="free drying",
            default_text="inf (free drying)",
        ),
        Param(
            "beta",
            "permeability exponent: k(phi) = phi/(1 - phi)**beta",
            "1",
            1.5,
            lo=0.0,
            hi=4.0,
            why_lo="k(phi) must grow with the porosity phi",
            why_hi=f"{_SANITY} around the literature's 1.5-1.85",
        ),
        Param(
            "omega_ratio",
            "w = Omega_f/Omega_p: volume of a solvent molecule over that of a polymer molecule",
            "1",
            1.28e-4,
            lo=1e-7,
            hi=0.1,
            lo_open=True,
            why_lo=f"{_SANITY}, the osmotic pressure scales as 1/omega_ratio",
            why_hi=f"{_SANITY}, a polymer molecule is far larger than a solvent molecule: the paper has ~1e-4",
        ),
        Param(
            "alpha",
            "volume per polymer chain over that per solvent molecule (Flory-Huggins mixing entropy)",
            "1",
            250.0,
            lo=1.0,
            hi=1e6,
            why_lo="a polymer chain fills at least one solvent site",
            why_hi=f"{_SANITY}, chi's critical value is within 0.2 % of 1/2 there",
        ),
        Param(
            "chi",
            "Flory-Huggins interaction parameter (enthalpy of mixing); its critical value is "
            f"{chi_critical(250.0):.6g} at the default alpha = 250",
            "1",
            0.4,
            lo=-10.0,
            hi=None,
            hi_open=True,
            hi_text="(1 + alpha**-0.5)**2/2",
            why_lo=f"{_SANITY}, polymer-solvent pairs lie around 0-0.5",
            why_hi="the Flory-Huggins critical value: at or above it the mixing free energy is not convex "
            "and the equilibrium is not unique",
        ),
        Param(
            "rtol",
            "relative accuracy target on max_s_theta, t_crossover and t99 (grid ladder and time steps)",
            "1",
            1e-3,
            lo=1e-10,
            hi=0.1,
            why_lo=f"{_SANITY}, the time steps grow like rtol**-1/3: 120,000 at 1e-10 on 100 cells",
            why_hi=f"{_SANITY}, 10 % is no accuracy target",
        ),
        Param(
            "cells",
            "cells of one fixed grid, without error estimates (default: the grid ladder chooses them "
            "from rtol and gives error estimates)",
            "1",
            None,
            kind="whole",
            lo=8,
            hi=20000,
            why_lo=f"{_SANITY}, the ladder starts at 24",
            why_hi=f"{_SANITY} on the work, ~0.2 us per cell and step and more steps on more cells",
            default_text="none (chosen from rtol)",
        ),
        Param(
            "times",
            "times at which a(t) is reported (a_at)",
            "tau",
            (),
            kind="times",
            why_lo="t = 0: the initial state",
            default_text="none",
        ),
        Param(
            "method",
            "time integration",
            "-",
            "auto",
            kind="choice",
            choices=(
                (
                    "auto",
                    "ROS34PW2 on the grid ladder, or the closed-form quasi-static model where its error "
                    "estimate is below rtol/2 (very small fd_star)",
                ),
                ("rosenbrock", "ROS34PW2: order 3, L-stable, analytic tridiagonal Jacobian"),
                ("ros2", "ROS2: order 2, L-stable"),
                ("rkc", "RKC2: stabilised explicit, order 2"),
                ("explicit", "Heun at its stability limit: a slow baseline"),
            ),
        ),
        Param(
            "grid",
            "cells in the reference radius",
            "-",
            "clustered",
            kind="choice",
            choices=(
                ("clustered", "widths shrinking 8x towards the surface (fast drying: a skin grid for the stress peak)"),
                ("uniform", "equal widths"),
                (
                    "paper",
                    "the paper's Eulerian scheme: N equal cells of the current radius (default "
                    f"{DEFAULT_POLICY.paper_cells}), one grid, "
                    "no extrapolation nor error estimate",
                ),
            ),
        ),
    )
}

# Rules that join parameters (checked in Scene.__post_init__ and solver.physics.equilibrium_problem); the README and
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


def params_markdown() -> str:
    """The README's parameter table (between its ``scene-params`` markers), from PARAMS."""

    def md(s):
        return s.replace("|", "\\|").replace("*", "\\*")

    rows = ["| parameter | CLI option | meaning | units | default | allowed |", "|---|---|---|---|---|---|"]
    for p in PARAMS.values():
        rows.append(
            f"| `{p.name}` | `{p.option}` | {md(p.meaning)} | {md(p.units)} | {md(p.default_words())} "
            f"| {md(p.allowed())} |"
        )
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
            raise SceneError(
                f"mu = {show(self.mu)} equals mu0: nothing would happen; allowed: mu in {P['mu'].range_text()}"
            )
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
        problem = equilibrium_problem(self)
        if problem is not None:
            raise SceneError(problem)

    @property
    def drying(self) -> bool:
        return self.mu < self.mu0

    def replace(self, **changes) -> Scene:
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        kw.update(changes)
        return Scene(**kw)


def run_scene(scene: Scene, trace_rows: int = 0, policy: Policy = DEFAULT_POLICY, fields_at=None):
    """Solve one scene; returns the observables as a flat dict (the ``--json`` keys).

    With ``scene.cells`` given: one grid, as asked.  With ``cells=None`` (the default): the
    grid ladder of the resolution policy (solver.resolution, its constants in solver.policy);
    the result carries the extrapolated values, their error estimates ``<key>_err``, the finest
    grid's other observables and ``cells`` = the finest grid; ``levels`` lists the grids,
    ``wall_s``/``steps``/``rhs_evals`` add up all of them.  ``trace_rows`` > 0 also returns
    ``trace`` (of the finest grid): per accepted step t, a, F_d, phi_s, max_r s_t, mu_s, capped.
    No fields are stored otherwise.  ``policy``: the numerics constants, e.g.
    ``dataclasses.replace(DEFAULT_POLICY, max_cells=800)`` for a smaller cell budget.

    ``fields_at`` (times >= 0): returns an ``xarray.Dataset`` instead, the space-time fields at
    exactly those times and the time series of every accepted step (sweep.analysis.fields.scene_fields:
    the layout), with the scalars as attributes.  Asking for fields runs the full model (never
    the quasi-static shortcut) and records every accepted step.
    """
    if fields_at is not None:
        from sweep.analysis.fields import scene_fields

        return scene_fields(scene, fields_at, policy=policy)
    # imported here, not at the top: the solver's modules load numba and the kernels (~0.7 s),
    # which --help, the bad-input checks before validation and the plot command do not need
    from solver.resolution import run

    return run(scene, trace_rows, policy)


def run_batch(scenes, policy: Policy = DEFAULT_POLICY) -> list:
    """Run several scenes in one call (one result dict each, in order)."""
    return [run_scene(s, policy=policy) for s in scenes]
