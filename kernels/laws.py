"""Constitutive laws of the ideal elastomeric gel (dimensionless; Bertrand et al. 2016).

Stress scale kB T / Omega_p, lengths in dry radii.  ``w = Omega_f / Omega_p``.
"""

import math

from numba import njit


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def mixing_bracket(x, ln_1mx, x_alpha, chi):
    """The bracket of eq:PiMix_nondim at x = 1/J, x + ln(1 - x) - x/alpha + chi x^2, so that
    Pi = -bracket/w.  Callers pass ln(1 - x) and x/alpha in the form they have at hand (log1p;
    ln x - ln(1 + x) near dry; the vectorised log and 1/alpha of kernels.fv.cell_states): the law
    is stated once, and each caller keeps its own rounding.  Measured: cell_states
    calling this compiles to the same 3072 instructions as with the formula inline (two
    independent ones in another order); calling osmotic_pressure(J) there instead takes 1.3-1.6x
    the time of cell_states (a scalar log1p per cell, 200 cells) and moves s_r - Pi by an ulp."""
    return x + ln_1mx - x_alpha + chi * x * x


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def osmotic_pressure(J, w, alpha, chi):
    """Pi(J) = -(1/w) [1/J + ln(1 - 1/J) - 1/(alpha J) + chi/J^2]   (eq:PiMix_nondim)."""
    x = 1.0 / J
    return -mixing_bracket(x, math.log1p(-x), x / alpha, chi) / w


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def osmotic_stiffness(J, w, alpha, chi):
    """-dPi/dJ = (1/(w J^2)) [1/(J-1) + 1/alpha - 2 chi/J]   (derivative of eq:PiMix_nondim)."""
    return (1.0 / (J - 1.0) + 1.0 / alpha - 2.0 * chi / J) / (w * J * J)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def s_r(lam_r, J):
    """Radial effective stress (lam_r^2 - 1)/J   (eq:sigprime)."""
    return (lam_r * lam_r - 1.0) / J


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def s_t(lam_t, J):
    """Azimuthal effective stress (lam_t^2 - 1)/J   (eq:sigprime)."""
    return (lam_t * lam_t - 1.0) / J


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def permeability(phi, beta):
    """k(phi) = phi / (1 - phi)^beta   (eq:permeability)."""
    return phi / (1.0 - phi) ** beta


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def permeability_phi_J(phi, J_beta):
    """k = phi/(1 - phi)^beta = phi J^beta from phi and J^beta = 1/(1 - phi)^beta   (eq:permeability,
    eq:J_to_phi); kernels.fv.cell_states has J^beta from its vectorised exp."""
    return phi * J_beta


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def permeability_J(J, beta):
    """k as a function of J: phi = 1 - 1/J, so k = (1 - 1/J) J^beta   (eq:permeability, eq:J_to_phi)."""
    return permeability_phi_J(1.0 - 1.0 / J, math.exp(beta * math.log(J)))  # J^beta; exp/log is cheaper than pow


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def permeability_J_slope(J, k, beta):
    """dk/dJ = k (1/(J - 1) + (beta - 1)/J), given k = permeability_J(J, beta)   (derivative of permeability_J)."""
    return k * (1.0 / (J - 1.0) + (beta - 1.0) / J)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def surface_residual(J, a, mu_s, w, alpha, chi):
    """s_r(J, lam_t=a) - Pi(J) - mu_s with lam_r = J/a^2   (eq:sigrstar + eq:mustar)."""
    lam_r = J / (a * a)
    return s_r(lam_r, J) - osmotic_pressure(J, w, alpha, chi) - mu_s


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def surface_residual_x(x, a, mu_s, w, alpha, chi):
    """surface_residual in x = J - 1 > 0, with ln(1 - 1/J) = ln x - ln(1 + x) exact near dry."""
    J = 1.0 + x
    iJ = 1.0 / J
    Pi = -mixing_bracket(iJ, math.log(x) - math.log1p(x), iJ / alpha, chi) / w
    return J / (a * a * a * a) - iJ - Pi - mu_s


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def surface_J(a, mu_s, w, alpha, chi, J_guess):
    """Surface Jacobian J_s solving s_r(J_s, a) - Pi(J_s) = mu_s   (eq:sigrstar, eq:mustar).

    The residual is strictly increasing in J for chi below the Flory-Huggins critical value
    (validated in ``sweep``), from -inf at J = 1+ to +inf, so the root is unique.  Safeguarded
    Newton in z = ln(J - 1) (every iterate has J > 1), bisection when Newton leaves the bracket.
    """
    x = J_guess - 1.0
    if not (x > 0.0 and x < 1e300):
        x = 1.0
    z = math.log(x)
    zlo = -700.0
    zhi = 700.0
    dz_old = zhi - zlo
    for _ in range(300):
        x = math.exp(z)
        f = surface_residual_x(x, a, mu_s, w, alpha, chi)
        if f == 0.0:
            break
        if f > 0.0:
            zhi = z
        else:
            zlo = z
        J = 1.0 + x
        # d f/dz = x d f/dJ, d f/dJ = 1/a^4 + 1/J^2 + (1/(w J^2)) (1/x + 1/alpha - 2 chi/J)
        dfdz = x * (1.0 / (a * a * a * a) + 1.0 / (J * J)) + (1.0 + x / alpha - 2.0 * chi * x / J) / (w * J * J)
        dz = -f / dfdz
        # rtsafe: bisect when Newton leaves the bracket or does not halve the step
        if not (zlo < z + dz < zhi) or abs(2.0 * dz) > abs(dz_old):
            dz = 0.5 * (zlo + zhi) - z
        dz_old = dz
        z += dz
        if abs(dz) < 1e-14 * (1.0 + abs(z)) or zhi - zlo < 1e-14 * (1.0 + abs(z)):
            break
    return 1.0 + math.exp(z)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def surface_J_slope(Js, a, w, alpha, chi):
    """dJ_s/da at fixed mu_s: -R_a/R_J = (4 J_s/a^5) / (1/a^4 + 1/J_s^2 - dPi/dJ)   (IFT on surface_residual)."""
    a4 = a * a * a * a
    return 4.0 * Js / (a4 * a) / (1.0 / a4 + 1.0 / (Js * Js) + osmotic_stiffness(Js, w, alpha, chi))


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def equilibrium_residual(a, mu_star, w, alpha, chi):
    """(a^2 - 1)/a^3 - Pi(a^3) - mu_star   (eq. 29: s_r(a_eq) = Pi(a_eq^3) + mu_star)."""
    J = a * a * a
    return (a * a - 1.0) / J - osmotic_pressure(J, w, alpha, chi) - mu_star


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def a_eq(mu_star, w, alpha, chi):
    """Equilibrium radius: uniform, isotropic J = a^3 with the surface condition   (eq. 29).

    The same surface condition evaluated at a uniform state, so a scene started at
    equilibrium is an exact fixed point of the discrete model.
    """
    # isotropic: surface_residual(J=a^3, a) == equilibrium_residual(a); bisection in ln(a^3-1)
    zlo = -60.0
    zhi = 30.0
    for _ in range(300):
        zm = 0.5 * (zlo + zhi)
        a = (1.0 + math.exp(zm)) ** (1.0 / 3.0)
        if equilibrium_residual(a, mu_star, w, alpha, chi) > 0.0:
            zhi = zm
        else:
            zlo = zm
        if zhi - zlo < 1e-15 * (1.0 + abs(zm)):
            break
    return (1.0 + math.exp(0.5 * (zlo + zhi))) ** (1.0 / 3.0)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def mu_from_rh(rh, w):
    """Ambient chemical potential of humid air: mu_star = (1/w) ln(RH)   (Sec. swelling model)."""
    return math.log(rh) / w


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def rh_from_mu(mu_star, w):
    """Relative humidity in equilibrium with mu_star: RH = exp(w mu_star)."""
    return math.exp(w * mu_star)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def count_equilibria(mu_star, w, alpha, chi):
    """Sign changes of the equilibrium residual (eq. 29) on a fine log grid of J - 1 in [1e-12, 1e9].

    1 for a unique equilibrium.  Used by input validation only.
    """
    n = 4000
    count = 0
    prev = 0.0
    for i in range(n + 1):
        z = -12.0 + 21.0 * i / n
        J = 1.0 + 10.0**z
        a = J ** (1.0 / 3.0)
        h = equilibrium_residual(a, mu_star, w, alpha, chi)
        if i > 0 and (h > 0.0) != (prev > 0.0):
            count += 1
        prev = h
    return count


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def effective_diffusivity(J, w, alpha, chi, beta):
    """D(J) = (1 - phi) k(phi) (1/w) [1/(J-1) + 1/alpha - 2 chi/J]: the rate at which internal
    transport evens out the fluid content (MODEL.md, 'Why this is numerically hard')."""
    phi = 1.0 - 1.0 / J
    return (1.0 - phi) * permeability(phi, beta) * (1.0 / (J - 1.0) + 1.0 / alpha - 2.0 * chi / J) / w
