"""Physics estimates of a scene, in closed form or from the constitutive laws (kernels.laws).

A "scene" here is any object with sweep.scene.Scene's attributes (mu0, mu, fd_star, beta,
omega_ratio, alpha, chi, rtol, drying).  The kernels are imported inside the functions: importing
this module (as Scene validation does) does not load numba.
"""

from __future__ import annotations

import math
from functools import lru_cache

from .policy import DEFAULT_POLICY, Policy


def chi_critical(alpha: float) -> float:
    """Flory-Huggins critical chi: (1 + alpha**-0.5)**2 / 2.

    Above it the mixing free energy is non-convex (spinodal), the effective diffusivity turns
    negative for some J and the equilibrium need not be unique: the model is ill-posed.
    """
    return 0.5 * (1.0 + alpha**-0.5) ** 2


@lru_cache(maxsize=65536)
def _n_equilibria(mu, w, alpha, chi):
    # a study validates every grid point up front: thousands of scenes share these four numbers
    from kernels.laws import count_equilibria

    return int(count_equilibria(mu, w, alpha, chi))


def equilibrium_problem(scene):
    """Why the scene's material has no usable equilibrium at mu0 or at mu, in words (None if it has
    one at both): numerically dry (J - 1 < 1e-12) or not unique.  Scene validation raises it."""
    for name in ("mu0", "mu"):
        m = getattr(scene, name)
        n = _n_equilibria(m, scene.omega_ratio, scene.alpha, scene.chi)
        if n == 0:
            return (
                f"{name} = {m:g} with omega_ratio = {scene.omega_ratio:g} puts the equilibrium at J - 1 < 1e-12 "
                f"(numerically dry, RH = exp(omega_ratio*{name}) = {math.exp(scene.omega_ratio * m):.3g}); "
                f"raise {name} or lower omega_ratio"
            )
        if n != 1:
            return (
                f"material parameters omega_ratio = {scene.omega_ratio:g}, alpha = {scene.alpha:g}, "
                f"chi = {scene.chi:g} give {n} equilibria at {name} = {m:g}; a unique equilibrium is "
                "required (lower chi or omega_ratio)"
            )
    return None


@lru_cache(maxsize=4096)
def equilibrium_radius(mu: float, w: float, alpha: float, chi: float) -> float:
    """a_eq at ambient mu (kernels.laws.a_eq), memoised: one scene asks for its two radii from
    the Peclet number, the quasi-static check and the run itself."""
    from kernels.laws import a_eq

    return a_eq(mu, w, alpha, chi)


def radii(scene) -> tuple:
    """(a0, a_eq) of a scene: the equilibrium radii at mu0 and at mu."""
    w, al, ch = scene.omega_ratio, scene.alpha, scene.chi
    return equilibrium_radius(scene.mu0, w, al, ch), equilibrium_radius(scene.mu, w, al, ch)


def drying_peclet(scene):
    """Pe = F_d* / D(J_eq) of a drying scene with a finite limit, else None."""
    if not (scene.drying and math.isfinite(scene.fd_star)):
        return None
    w, al, ch = scene.omega_ratio, scene.alpha, scene.chi
    return scene.fd_star / diffusivity(equilibrium_radius(scene.mu, w, al, ch) ** 3, w, al, ch, scene.beta)


@lru_cache(maxsize=4096)
def diffusivity(J: float, w: float, alpha: float, chi: float, beta: float) -> float:
    """D(J) (kernels.laws.effective_diffusivity), memoised: a run asks for a scene's Peclet number
    several times (time tolerance, first grid, split, time regime) and the quasi-static check for
    D(3 sqrt 3), each otherwise a call through numba's dispatcher."""
    from kernels.laws import effective_diffusivity

    return effective_diffusivity(J, w, alpha, chi, beta)


def quasi_static_error(scene, policy: Policy = DEFAULT_POLICY):
    """Estimated relative error of the closed-form max_s_theta, policy.qs_c F_d* / D(3 sqrt 3)
    (solver.policy: its calibration), or None where it does not apply (swelling; a quasi-static
    maximum not at a = sqrt 3 inside the path; free drying)."""
    if not scene.drying or not math.isfinite(scene.fd_star):
        return None
    w, al, ch = scene.omega_ratio, scene.alpha, scene.chi
    a0, aeq = radii(scene)
    if not (aeq < math.sqrt(3.0) < a0):
        return None
    D = diffusivity(3.0 * math.sqrt(3.0), w, al, ch, scene.beta)
    return policy.qs_c * scene.fd_star / D


def skin_front_radius(a0: float, a_stop: float, a_eq: float) -> float:
    """Reference radius R_s of a sharp drying front once the radius has gone from a0 to a_stop
    (on the way to a_eq), by the skin mass balance: the shell [R_s, 1] has dried to J_eq and the
    core kept J0, so R_s**3 = 1 - (a0**3 - a_stop**3) / (a0**3 - a_eq**3) (0 past the end)."""
    a0c, aeqc = a0**3, a_eq**3
    rs3 = 1.0 - (a0c - a_stop**3) / (a0c - aeqc)
    return max(rs3, 0.0) ** (1.0 / 3.0)


def quasi_static_max(scene) -> float:
    """The F_d* -> 0 limit of max_s_theta: closed form (kernels.quasistatic), no solve."""
    import numpy as np

    from kernels.quasistatic import quasistatic_scene

    out = np.zeros(7)
    quasistatic_scene(*radii(scene), 1.0, out)
    return float(out[0])


def fh_limit_a(rh: float, alpha: float, chi: float) -> float:
    """Equilibrium radius in air for Omega_f/Omega_p -> 0 at relative humidity rh in (0, 1).

    Eq. 29, s_r(a) = Pi(a^3) + mu*, times w = Omega_f/Omega_p with mu* = ln(RH)/w and
    Pi = -(1/w) B(1/J): w (a^2 - 1)/a^3 = -B(1/J) + ln RH.  As w -> 0 the elastic term vanishes
    and the Flory-Huggins condition B(1/J) = 1/J + ln(1 - 1/J) - 1/(alpha J) + chi/J^2 = ln RH
    remains.  B rises from -inf (J -> 1+) to 0- (J -> inf) for chi below the critical value, so
    for 0 < RH < 1 the root is unique; brentq on z = ln(J - 1) in [-60, 60] (J - 1 from 9e-27 to
    1e26), with ln(1 - 1/J) = -ln(1 + e^-z) (no cancellation at either end; z - ln(1 + e^z)
    loses 1e-15 absolute near swollen, measured).
    """
    from scipy.optimize import brentq

    from kernels.laws import mixing_bracket

    if not (0.0 < rh < 1.0):
        raise ValueError(f"RH must lie in (0, 1) for a finite size in air, got {rh!r}")
    ln_rh = math.log(rh)

    def g(z):
        x = 1.0 / (1.0 + math.exp(z))
        return mixing_bracket(x, -math.log1p(math.exp(-z)), x / alpha, chi) - ln_rh

    z = brentq(g, -60.0, 60.0, xtol=1e-14, rtol=1e-15, maxiter=500)
    return (1.0 + math.exp(z)) ** (1.0 / 3.0)
