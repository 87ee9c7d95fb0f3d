"""Constitutive laws of the ideal elastomeric gel (dimensionless; Bertrand et al. 2016).

Stress scale kB T / Omega_p, lengths in dry radii.  ``w = Omega_f / Omega_p``.
"""
import math

from numba import njit


@njit(cache=True)
def osmotic_pressure(J, w, alpha, chi):
    """Pi(J) = -(1/w) [1/J + ln(1 - 1/J) - 1/(alpha J) + chi/J^2]   (eq:PiMix_nondim)."""
    x = 1.0 / J
    return -(x + math.log1p(-x) - x / alpha + chi * x * x) / w


@njit(cache=True)
def osmotic_stiffness(J, w, alpha, chi):
    """-dPi/dJ = (1/(w J^2)) [1/(J-1) + 1/alpha - 2 chi/J]   (derivative of eq:PiMix_nondim)."""
    return (1.0 / (J - 1.0) + 1.0 / alpha - 2.0 * chi / J) / (w * J * J)


@njit(cache=True)
def s_r(lam_r, J):
    """Radial effective stress (lam_r^2 - 1)/J   (eq:sigprime)."""
    return (lam_r * lam_r - 1.0) / J


@njit(cache=True)
def s_t(lam_t, J):
    """Azimuthal effective stress (lam_t^2 - 1)/J   (eq:sigprime)."""
    return (lam_t * lam_t - 1.0) / J


@njit(cache=True)
def permeability(phi, beta):
    """k(phi) = phi / (1 - phi)^beta   (eq:permeability)."""
    return phi / (1.0 - phi) ** beta


@njit(cache=True)
def permeability_J(J, beta):
    """k as a function of J: phi = 1 - 1/J, so k = (1 - 1/J) J^beta   (eq:permeability, eq:J_to_phi)."""
    return (1.0 - 1.0 / J) * J ** beta


@njit(cache=True)
def surface_residual(J, a, mu_s, w, alpha, chi):
    """s_r(J, lam_t=a) - Pi(J) - mu_s with lam_r = J/a^2   (eq:sigrstar + eq:mustar)."""
    lam_r = J / (a * a)
    return s_r(lam_r, J) - osmotic_pressure(J, w, alpha, chi) - mu_s


@njit(cache=True)
def surface_J(a, mu_s, w, alpha, chi, J_guess):
    """Surface Jacobian J_s solving s_r(J_s, a) - Pi(J_s) = mu_s   (eq:sigrstar, eq:mustar).

    The residual is strictly increasing in J for chi below the Flory-Huggins critical value
    (validated in ``sweep``), from -inf at J = 1+ to +inf, so the root is unique.  Safeguarded
    Newton in the variable z = ln(J - 1), which keeps every iterate at J > 1.
    """
    # bracket in z
    J = J_guess if J_guess > 1.0 else 2.0
    z = math.log(J - 1.0)
    zlo = -745.0
    zhi = 745.0
    for _ in range(200):
        J = 1.0 + math.exp(z)
        f = surface_residual(J, a, mu_s, w, alpha, chi)
        if f > 0.0:
            zhi = z
        else:
            zlo = z
        # d f/dz = (J - 1) * d f/dJ ;  d s_r/dJ with lam_r = J/a^2: 1/a^4 + 1/J^2
        dfdJ = 1.0 / (a * a * a * a) + 1.0 / (J * J) + osmotic_stiffness(J, w, alpha, chi)
        dz = -f / ((J - 1.0) * dfdJ)
        znew = z + dz
        if not (znew > zlo and znew < zhi):
            if zlo > -745.0 and zhi < 745.0:
                znew = 0.5 * (zlo + zhi)
            elif zlo <= -745.0:
                znew = z - 2.0
            else:
                znew = z + 2.0
        if abs(znew - z) < 1e-15 * (1.0 + abs(z)):
            z = znew
            break
        z = znew
    return 1.0 + math.exp(z)


@njit(cache=True)
def equilibrium_residual(a, mu_star, w, alpha, chi):
    """(a^2 - 1)/a^3 - Pi(a^3) - mu_star   (eq. 29: s_r(a_eq) = Pi(a_eq^3) + mu_star)."""
    J = a * a * a
    return (a * a - 1.0) / J - osmotic_pressure(J, w, alpha, chi) - mu_star


@njit(cache=True)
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


@njit(cache=True)
def mu_from_rh(rh, w):
    """Ambient chemical potential of humid air: mu_star = (1/w) ln(RH)   (Sec. swelling model)."""
    return math.log(rh) / w


@njit(cache=True)
def rh_from_mu(mu_star, w):
    """Relative humidity in equilibrium with mu_star: RH = exp(w mu_star)."""
    return math.exp(w * mu_star)


@njit(cache=True)
def count_equilibria(mu_star, w, alpha, chi):
    """Sign changes of the equilibrium residual (eq. 29) on a fine log grid of J - 1 in [1e-12, 1e9].

    1 for a unique equilibrium.  Used by input validation only.
    """
    n = 4000
    count = 0
    prev = 0.0
    for i in range(n + 1):
        z = -12.0 + 21.0 * i / n
        J = 1.0 + 10.0 ** z
        a = J ** (1.0 / 3.0)
        h = equilibrium_residual(a, mu_star, w, alpha, chi)
        if i > 0 and (h > 0.0) != (prev > 0.0):
            count += 1
        prev = h
    return count
