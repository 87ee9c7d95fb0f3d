"""One scene: a sphere, one parameter set, one sudden change of the ambient chemical potential.

``Scene`` is frozen and validated on construction (every message names the parameter and its
allowed range); ``run_scene`` is pure, picklable and never writes files.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields

import numpy as np

# Allowed ranges, stated once; the CLI, the study layer and the docs quote these.
BETA_RANGE = (0.0, 4.0)          # permeability exponent; literature 1.5-1.85
OMEGA_RATIO_RANGE = (1e-7, 1e-1)  # w = Omega_f/Omega_p > 0; the paper uses ~1e-4
ALPHA_RANGE = (1.0, 1e6)          # alpha > 0; >= 1 (a polymer is at least one solvent site)
MU_RANGE = (-1e6, 0.0)            # mu <= 0: no wetter than pure water (RH <= 1)
CELLS_RANGE = (8, 20000)
RTOL_RANGE = (1e-10, 1e-1)
METHODS = ("auto", "rosenbrock", "explicit")
GRIDS = ("clustered", "uniform")


class SceneError(ValueError):
    """Invalid scene input; the message names the parameter and the allowed range."""


def chi_critical(alpha: float) -> float:
    """Flory-Huggins critical chi: (1 + alpha**-0.5)**2 / 2.

    Above it the mixing free energy is non-convex (spinodal), the effective diffusivity turns
    negative for some J and the equilibrium need not be unique: the model is ill-posed.
    """
    return 0.5 * (1.0 + alpha ** -0.5) ** 2


def _finite(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SceneError(f"{name} must be a number, got {value!r}") from None
    if math.isnan(v):
        raise SceneError(f"{name} must be a number, got NaN")
    return v


def _in_range(name, v, lo, hi, lo_open=False, hi_open=False, what=""):
    bad = (v <= lo if lo_open else v < lo) or (v >= hi if hi_open else v > hi)
    if bad or math.isinf(v):
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        raise SceneError(f"{name} = {v!r} is outside the allowed range {lb}{lo:g}, {hi:g}{rb}{what}")


@dataclass(frozen=True)
class Scene:
    """Parameters of one scene (dimensionless, as in the paper).  Defaults: the paper's drying scene."""

    mu0: float = 0.0                 # initial ambient chemical potential (uniform equilibrium)
    mu: float = -5e3                 # ambient chemical potential from t = 0+
    fd_star: float = math.inf        # evaporation limit F_d*; inf = free drying
    beta: float = 1.5                # permeability exponent
    omega_ratio: float = 1.28e-4     # w = Omega_f / Omega_p
    alpha: float = 250.0
    chi: float = 0.4
    rtol: float = 1e-3               # accuracy target on max_s_theta and t_crossover
    cells: int | None = None         # None: chosen from rtol
    times: tuple = ()                # report a(t) at these times
    method: str = "auto"
    grid: str = "clustered"

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731  (frozen dataclass)
        for name in ("mu0", "mu", "beta", "omega_ratio", "alpha", "chi", "rtol"):
            set_(name, _finite(name, getattr(self, name)))
        fd = self.fd_star
        if isinstance(fd, str) and fd.strip().lower() in ("inf", "infinity", "free"):
            fd = math.inf
        fd = _finite("fd_star", fd)
        if not fd > 0.0:
            raise SceneError(f"fd_star = {fd!r} is outside the allowed range (0, inf] (inf = free drying)")
        set_("fd_star", fd)
        _in_range("mu0", self.mu0, *MU_RANGE, what=" (mu0 <= 0: no wetter than pure water)")
        _in_range("mu", self.mu, *MU_RANGE, what=" (mu <= 0: no wetter than pure water)")
        if self.mu == self.mu0:
            raise SceneError(f"mu must differ from mu0 (both {self.mu!r}): nothing would happen")
        _in_range("beta", self.beta, *BETA_RANGE)
        _in_range("omega_ratio", self.omega_ratio, *OMEGA_RATIO_RANGE, lo_open=True)
        _in_range("alpha", self.alpha, *ALPHA_RANGE)
        chic = chi_critical(self.alpha)
        if not (-10.0 <= self.chi < chic):
            raise SceneError(
                f"chi = {self.chi!r} is outside the allowed range [-10, {chic:.6g}) for alpha = {self.alpha:g}: "
                "at or above the Flory-Huggins critical value (1 + alpha**-0.5)**2/2 the equilibrium is not unique"
            )
        _in_range("rtol", self.rtol, *RTOL_RANGE)
        if self.cells is not None:
            c = _finite("cells", self.cells)
            if c != int(c):
                raise SceneError(f"cells must be a whole number, got {self.cells!r}")
            _in_range("cells", c, *CELLS_RANGE)
            set_("cells", int(c))
        times = tuple(_finite("times", t) for t in (self.times or ()))
        for t in times:
            if not t >= 0.0 or math.isinf(t):
                raise SceneError(f"times must be finite and >= 0, got {t!r}")
        set_("times", times)
        if self.method not in METHODS:
            raise SceneError(f"method = {self.method!r} is not one of {', '.join(METHODS)}")
        if self.grid not in GRIDS:
            raise SceneError(f"grid = {self.grid!r} is not one of {', '.join(GRIDS)}")
        from .equilibrium import check_unique_equilibrium

        check_unique_equilibrium(self)

    @property
    def drying(self) -> bool:
        return self.mu < self.mu0

    def replace(self, **changes) -> "Scene":
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        kw.update(changes)
        return Scene(**kw)


def run_scene(scene: Scene) -> dict:
    """Solve one scene; returns the observables as a flat dict (the ``--json`` keys)."""
    raise NotImplementedError("kernels.solver is being written")
