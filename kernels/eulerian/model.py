"""The paper's Eulerian scheme (kernels/eulerian): geometry, cell states, surface and RHS.

Unknowns y = (phi_0..phi_{N-1}, a) on N cells of equal width a/N (the package docstring has the
scheme and the choices it makes where the paper does not spell them out).
"""

import numpy as np
from numba import njit

from ..fv import AUTO, CAPPED  # the surface modes of kernels.fv
from ..laws import osmotic_pressure, permeability, surface_J
from ..roots import DONE, falling_root_next, falling_root_start
from ..state import slots

# rhs's surface record (one float per slot)
Surf = slots(
    "EulerSurf",
    """
    F_FREE   free outflow per unit area Q(mu_star)/a^2
    CAPPED   1 if the cap was applied
    JS       J_s of the free surface state (also the Newton guess)
    A        radius a
    ADOT     da/dt
    SCRATCH  out-slot of the surface solve inside rhs
    """,
)
N_SURF = len(Surf)

# cell states, one row of N each
Work = slots(
    "EulerWork",
    """
    J   cell J = 1/(1 - phi)
    RC  cell-centre radius
    M   s_r - Pi
    G   s_r - s_theta
    KK  (1 - phi) k(phi)
    ST  s_theta
    B   face fluxes B_f (eq:philawFV; B[f - 1] holds B_f)
    """,
)
N_WORK_ROWS = len(Work)


def geometry(cells: int):
    """Unit-radius geometry of the uniformly stretched grid: faces, centres, cell volumes / a^3."""
    xf = np.linspace(0.0, 1.0, cells + 1)
    xc = 0.5 * (xf[1:] + xf[:-1])  # r_i = (i - 1/2) dr (appendix), not volume midpoints
    vol = (xf[1:] ** 3 - xf[:-1] ** 3) / 3.0
    return xf, xc, vol


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def cell_states(phi, a, xf, xc, w, alpha, chi, beta, work):
    """J, centre radius, m = s_r - Pi, g = s_r - s_t, (1-phi) k and s_t at cell centres.

    eq:phi_to_u (cumulative integral), eq:J_to_phi, eq:sigprime, eq:PiMix_nondim.  Returns 0, or
    1 if some phi is outside (0, 1).
    """
    n = phi.shape[0]
    S = 0.0  # int_0^{r_f} r^2 (1 - phi) dr at the current face
    for i in range(n):
        p = phi[i]
        if not (p > 0.0 and p < 1.0):
            return 1
        rlo = a * xf[i]
        rhi = a * xf[i + 1]
        rc = a * xc[i]
        Sc = S + (1.0 - p) * (rc * rc * rc - rlo * rlo * rlo) / 3.0
        Rc = (3.0 * Sc) ** (1.0 / 3.0)  # r - u_s at the centre (eq:phi_to_u)
        lam_t = rc / Rc
        J = 1.0 / (1.0 - p)
        lam_r = J / (lam_t * lam_t)
        sr = (lam_r * lam_r - 1.0) / J
        stt = (lam_t * lam_t - 1.0) / J
        work[Work.J, i] = J
        work[Work.RC, i] = rc
        work[Work.M, i] = sr - osmotic_pressure(J, w, alpha, chi)
        work[Work.G, i] = sr - stt
        work[Work.KK, i] = (1.0 - p) * permeability(p, beta)
        work[Work.ST, i] = stt
        S += (1.0 - p) * (rhi * rhi * rhi - rlo * rlo * rlo) / 3.0
    return 0


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def surface_flux(mu_s, a, m_in, g_in, rc_in, mat, Js_guess, out):
    """Outward fluid flux Q (per steradian) through r = a for surface potential mu_s.

    The outer half of the surface cell: from its centre rc_in to the surface state J_s
    (kernels.laws.surface_J, eq:sigrstar + eq:mustar), k at the surface state; mat: the
    MATERIAL record (kernels.params).  out[0] = J_s.
    """
    Js = surface_J(a, mu_s, mat.w, mat.alpha, mat.chi, Js_guess)
    lam_r = Js / (a * a)
    g_s = (lam_r * lam_r - a * a) / Js
    dmudr = (mu_s - m_in) / (a - rc_in) + (g_in + g_s) / (0.5 * (a + rc_in))
    ks = permeability(1.0 - 1.0 / Js, mat.beta)
    out[0] = Js
    return -a * a * ks * dmudr


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def rhs(y, mode, pb, work, surf, dydt):
    """dy/dt of the paper's scheme (module docstring) in surface mode FREE, CAPPED or AUTO.

    pb: kernels.params.Problem with the grid an EulerGeometry.  surf (Surf): F_FREE, CAPPED, JS
    (free), A, ADOT, SCRATCH.  Returns 0, or 1 outside the domain.
    """
    xf = pb.geo.xf
    mat = pb.mat
    n = y.shape[0] - 1
    a = y[n]
    if not (a > 0.0 and a < 1e100):
        return 1
    phi = y[:n]
    if cell_states(phi, a, xf, pb.geo.xc, mat.w, mat.alpha, mat.chi, mat.beta, work) != 0:
        return 1
    m = work[Work.M]
    g = work[Work.G]
    kk = work[Work.KK]
    rcs = work[Work.RC]
    B = work[Work.B]
    tmp = surf[Surf.SCRATCH : Surf.SCRATCH + 1]
    Qf = surface_flux(pb.amb.mu_star, a, m[n - 1], g[n - 1], rcs[n - 1], mat, surf[Surf.JS], tmp)
    if not (tmp[0] > 1.0 and Qf == Qf):
        return 1
    surf[Surf.JS] = tmp[0]
    surf[Surf.F_FREE] = Qf / (a * a)
    surf[Surf.A] = a
    cap = a * a * pb.amb.fd_star
    Qs = Qf
    surf[Surf.CAPPED] = 0.0
    if mode == CAPPED or (mode == AUTO and Qf > cap):
        Qs = cap
        surf[Surf.CAPPED] = 1.0
    adot = -Qs / (a * a)
    surf[Surf.ADOT] = adot
    dr = a / n
    # interior faces f = 1..n-1 between cells f-1 and f; B[f-1] holds B_f
    for f in range(1, n):
        rf = a * xf[f]
        dmudr = (m[f] - m[f - 1]) / dr + (g[f - 1] + g[f]) / rf
        pu = phi[f - 1] if adot < 0.0 else phi[f]  # donor cell of the grid-motion flux
        B[f - 1] = rf * rf * rf * pu / a * adot + rf * rf * 0.5 * (kk[f - 1] + kk[f]) * dmudr
    B[n - 1] = a * a * adot
    a3 = a * a * a
    for i in range(n):
        Bin = B[i - 1] if i > 0 else 0.0
        dydt[i] = -3.0 * phi[i] / a * adot + (B[i] - Bin) / (a3 * pb.geo.vol[i])
    dydt[n] = adot
    return 0


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def solid_volume(y, vol):
    """sum_i V_i (1 - phi_i) per steradian (1/3 for the unit dry sphere)."""
    n = y.shape[0] - 1
    a = y[n]
    s = 0.0
    for i in range(n):
        s += vol[i] * (1.0 - y[i])
    return a * a * a * s


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def capped_surface_J(y, amb, mat, work, Js_guess, out):
    """J_s of the evaporation-limited surface: mu_d in [mu_star, m_in] with Q(mu_d) = a^2 F_d*.

    Needs work from an rhs call at y.  kernels.roots' falling-root search in mu from mu_star
    (Illinois regula falsi on a bracket grown upward, as kernels.fv.capped_surface_mu); mu_star
    itself when Q(mu_star) does not exceed the cap.  Returns mu_d; out[0] = J_s.

    Q(mu_s) is NOT monotone on this grid: k(phi_s) grows as the surface wets.  Measured at t = 0,
    300 cells: Q/a^2 = 1.189e5 at mu_star = -5e3, a maximum 1.249e5 near mu_s = -3e3, then falling.
    So for F_d* just below the grid's F_d(0+) the root mu_d lies beyond the maximum, far from
    mu_star: the surface stress at t = 0+ jumps (21.4 at 0.999 F_d(0+), 28.74 above it).
    """
    n = y.shape[0] - 1
    a = y[n]
    m_in = work[Work.M, n - 1]
    g_in = work[Work.G, n - 1]
    rc_in = work[Work.RC, n - 1]
    mu_star = amb.mu_star
    target = a * a * amb.fd_star
    out[0] = Js_guess  # each surface solve starts from the last one's J_s
    s = falling_root_start(mu_star, max(1.0, abs(m_in - mu_star)), np.bool_(True))
    while s.phase != DONE:
        q = surface_flux(s.x, a, m_in, g_in, rc_in, mat, out[0], out)
        s = falling_root_next(s, q - target, np.int64(60), 1e-12 * target, 200)
    return s.x
