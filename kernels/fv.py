"""Finite-volume discretisation of fluid conservation in cumulative-volume variables.

State: v[i] = r**3/3 at the outer material face of cell i (i = 0..N-1; v[N-1] = a**3/3).
Each cell keeps its solid volume dvref[i] exactly, so solid is conserved by construction, and
    dv[i]/dt = -Q[i],   Q = -r**2 k(phi) dmu/dr   (eq:phi_law in Lagrangian form, eq:darcy)
is the fluid volume flux (per steradian) out through face i.  Mechanical equilibrium
(eq:equilibrium) enters only through differences of mu between neighbouring cells, so Q[i]
depends on v[i-1], v[i], v[i+1] and the Jacobian is tridiagonal.

Cell index diagram (faces are where v lives):
    centre |-- cell 0 --|-- cell 1 --| ... |-- cell N-1 --| surface (r = a)
          v=0         v[0]         v[1]  v[N-2]         v[N-1]
"""

import math

import numpy as np
from numba import njit

from .laws import mixing_bracket, permeability_J, permeability_phi_J, surface_J, surface_residual_x
from .roots import DONE, falling_root_next, falling_root_start
from .state import Surf, Work
from .vecmath import vexp, vlog

THIRD = 1.0 / 3.0


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True)
def work_rows(work):
    """The cell-state rows of a (state.N_WORK_ROWS, N) work array (kernels.state.Work): J, r_c,
    ln r_c, m = s_r - Pi, g = s_r - s_t, k, s_t, Q (the layout rhs_mode fills and
    analytic_jacobian and the observers read).  For kernels only: compiled without reference
    counts (tests/kernels/test_params.py), the views must not reach Python."""
    return (
        work[Work.J],
        work[Work.RC],
        work[Work.LNR],
        work[Work.M],
        work[Work.G],
        work[Work.K],
        work[Work.ST],
        work[Work.Q],
    )


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def cell_states(v, pb, work):
    """Cell J, centre radius, s_r - Pi, s_r - s_t, k and s_t into the work rows J..ST   (eq:J_to_u,
    eq:sigprime, eq:PiMix_nondim).

    work rows (kernels.state.Work): J, RC = r_c, LNR = ln r_c, M = s_r - Pi, G = s_r - s_t, K = k,
    ST = s_t (Q: scratch here).  Array passes around one vectorised log (of 1.5 (v_lo + v_hi),
    u = 1 - 1/J and J: rows LNR..G as one array) and one exp (rows ST..Q), kernels/vecmath, with
    rows not yet needed as their int64 scratch: ln r_c = ln(1.5 (v_lo + v_hi))/3, r_c = e^(ln r_c),
    J^beta = e^(beta ln J), ln(1 - 1/J) from ln u with the log1p correction.  Returns 0, or 1 if
    some J is not > 1 (the state is outside the model's domain).
    """
    n = v.shape[0]
    dvref, Rc = pb.geo
    w, alpha, chi, beta = pb.mat.w, pb.mat.alpha, pb.mat.chi, pb.mat.beta
    J, rc, lnr, m, g, k, st, q = work_rows(work)
    J[0] = v[0] / dvref[0]
    lnr[0] = 1.5 * v[0]
    for i in range(1, n):
        J[i] = (v[i] - v[i - 1]) / dvref[i]
        lnr[i] = 1.5 * (v[i - 1] + v[i])
    ok = True
    for i in range(n):
        Ji = J[i]
        ok = ok & (Ji > 1.0) & (Ji < 1e300)
        m[i] = 1.0 - 1.0 / Ji
        g[i] = Ji
    if not ok:
        return 1
    # row by row (elementwise, so the same numbers as one call over the three rows): a reshape
    # would compile numba's shape-error formatting into every caller
    ibuf = work[Work.K].view(np.int64)
    vlog(lnr, ibuf)  # ln(1.5 (v_lo + v_hi))
    vlog(m, ibuf)  # ln u
    vlog(g, ibuf)  # ln J
    for i in range(n):
        lnr[i] = THIRD * lnr[i]
        st[i] = lnr[i]
        q[i] = beta * g[i]
    ibuf = work[Work.G].view(np.int64)
    vexp(st, ibuf)  # r_c
    vexp(q, ibuf)  # J^beta
    ia = 1.0 / alpha
    iw = 1.0 / w
    for i in range(n):
        Ji = J[i]
        x = 1.0 / Ji
        u = 1.0 - x
        # ln(1 - x) = log1p(-x) from ln u, u = fl(1 - x): corrected for the rounding of u
        l1p = m[i] - ((u - 1.0) + x) / u if u != 1.0 else -x
        pi = -mixing_bracket(x, l1p, x * ia, chi) * iw  # laws.osmotic_pressure(J)
        r_c = st[i]
        rc[i] = r_c
        lam_t = r_c / Rc[i]
        lt2 = lam_t * lam_t
        lam_r = Ji / lt2
        sr = (lam_r * lam_r - 1.0) * x
        stt = (lt2 - 1.0) * x
        m[i] = sr - pi
        g[i] = sr - stt
        k[i] = permeability_phi_J(u, q[i])  # laws.permeability_J(J, beta)
        st[i] = stt
    return 0


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def surface_flux(mu_s, a, work, mat, Js_guess, out):
    """Outward flux Q through r = a for surface chemical potential mu_s   (eq:sigrstar, eq:mustar).

    The surface state J_s solves s_r(J_s, a) - Pi(J_s) = mu_s; mu just inside is
    m_N - sigma_r(r_N) with sigma_r(r_N) = int_{r_N}^a 2 (s_r - s_t)/r dr (trapezoid in ln r),
    the last cell's states from work (a cell_states call).  Writes out[0] = J_s and returns Q.
    """
    Js = surface_J(a, mu_s, mat.w, mat.alpha, mat.chi, Js_guess)
    out[0] = Js
    return _outflow(Js, mu_s, a, work, mat.beta)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def _outflow(Js, mu_s, a, work, beta):
    """Q through r = a between the last cell's centre (work's last column) and the surface state
    (J_s, mu_s)."""
    n = work.shape[1]
    rc_N = work[Work.RC, n - 1]
    lnr_N = work[Work.LNR, n - 1]
    m_N = work[Work.M, n - 1]
    g_N = work[Work.G, n - 1]
    k_N = work[Work.K, n - 1]
    lam_r = Js / (a * a)
    g_s = (lam_r * lam_r - a * a) / Js
    dmu = mu_s - m_N + (g_N + g_s) * (math.log(a) - lnr_N)
    kf = 0.5 * (k_N + permeability_J(Js, beta))
    return -a * a * kf * dmu / (a - rc_N)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def face_r2(v, out, ibuf):
    """r_f^2 = (3 v)^(2/3) at every face (vectorised exp/log; out may not be ibuf's memory)."""
    n = v.shape[0]
    for i in range(n):
        out[i] = 3.0 * v[i]
    vlog(out, ibuf)
    for i in range(n):
        out[i] = 2.0 * THIRD * out[i]
    vexp(out, ibuf)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def interior_fluxes(v, rc, lnr, m, g, k, Q, ibuf):
    """Q[i] through face i between cells i and i+1 (i = 0..N-2)   (eq:equilibrium, eq:darcy).
    ibuf: int64 scratch of length N (Q[N-1] is left for the surface flux)."""
    n = v.shape[0]
    face_r2(v, Q, ibuf)
    for i in range(n - 1):
        dmu = m[i + 1] - m[i] + (g[i] + g[i + 1]) * (lnr[i + 1] - lnr[i])
        kf = 0.5 * (k[i] + k[i + 1])
        Q[i] = -Q[i] * kf * dmu / (rc[i + 1] - rc[i])


# surface modes of rhs_mode
FREE = 0  # the surface sees mu_star
CAPPED = 1  # the outflow is held at a^2 F_d* (the surface sees mu_d(t) > mu_star)
AUTO = 2  # whichever gives the smaller outflow: min(Q(mu_star), a^2 F_d*)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def rhs_mode(v, pb, mode, work, surf, dvdt):
    """dv/dt = -Q with the surface in a given mode   (eq:phi_law; appendix Evaporation-limited drying).

    The surface sees max(mu_star, mu_d(t)), i.e. the outflow is min(Q(mu_star), a^2 F_d*).  The
    driver integrates each mode with its own smooth right-hand side and switches at located
    events (FREE/CAPPED), which avoids chattering at the kink; AUTO takes the min pointwise.
    pb: kernels.params.Problem (the grid, MATERIAL and AMBIENT records).  surf (kernels.state.Surf):
    F_FREE = Q(mu_star)/a^2, CAPPED (0/1), JS = J_s of the free state (also the Newton guess),
    A = a, SCRATCH.  work: (state.N_WORK_ROWS, N) cell-state scratch.  Returns 0, or 1 if some
    J <= 1.
    """
    n = v.shape[0]
    _, rc, lnr, m, g, k, _, Q = work_rows(work)
    if cell_states(v, pb, work) != 0:
        return 1
    interior_fluxes(v, rc, lnr, m, g, k, Q, dvdt.view(np.int64))  # dvdt: scratch until the end
    a = (3.0 * v[n - 1]) ** THIRD
    tmp = surf[Surf.SCRATCH : Surf.SCRATCH + 1]
    Qs = surface_flux(pb.amb.mu_star, a, work, pb.mat, surf[Surf.JS], tmp)
    surf[Surf.JS] = tmp[0]
    surf[Surf.F_FREE] = Qs / (a * a)
    surf[Surf.A] = a
    cap = a * a * pb.amb.fd_star
    if mode == CAPPED or (mode == AUTO and Qs > cap):
        Qs = cap
        surf[Surf.CAPPED] = 1.0
    else:
        surf[Surf.CAPPED] = 0.0
    Q[n - 1] = Qs
    for i in range(n):
        dvdt[i] = -Q[i]
    return 0


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def rhs(v, pb, work, surf, dvdt):
    """dv/dt with the evaporation limit applied pointwise, F_d = min(F_free, F_d*)   (rhs_mode AUTO)."""
    return rhs_mode(v, pb, np.int64(AUTO), work, surf, dvdt)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def capped_surface_mu(a, amb, work, mat, Js_guess, out):
    """mu_d > mu_star at which the outflow equals a^2 F_d*   (appendix Evaporation-limited drying).

    The nested form (a surface solve for J_s inside each iterate in mu); the observers use
    capped_surface_state, the same root found in J_s directly, and tests compare the two.

    Called only when the free outflow exceeds the limit (else it returns mu_star).  The flux
    falls as mu_s rises (drying slows as the surface is wetter): kernels.roots' falling-root
    search in mu from mu_star.  work: the cell states of the state.  Writes out[0] = J_s and
    returns mu_d.
    """
    mu_star = amb.mu_star
    target = a * a * amb.fd_star
    m_N = work[Work.M, work.shape[1] - 1]
    out[0] = Js_guess  # each surface solve starts from the last one's J_s
    s = falling_root_start(mu_star, max(1.0, abs(m_N - mu_star)), np.bool_(True))
    while s.phase != DONE:
        q = surface_flux(s.x, a, work, mat, out[0], out)
        s = falling_root_next(s, q - target, np.int64(60), 1e-13 * target, 200)
    return s.x


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def flux_at_surface_z(z, a, work, mat, out):
    """Outflow through r = a for the surface state J_s = 1 + e^z, whose chemical potential is then
    explicit, mu_s = s_r(J_s, a) - Pi(J_s)   (eq:sigrstar, eq:mustar; as surface_flux).
    Writes out[0] = J_s, out[1] = mu_s and returns Q."""
    x = math.exp(z)
    Js = 1.0 + x
    mu_s = surface_residual_x(x, a, 0.0, mat.w, mat.alpha, mat.chi)
    out[0] = Js
    out[1] = mu_s
    return _outflow(Js, mu_s, a, work, mat.beta)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def capped_surface_state(a, fd_star, work, mat, Js_free, out):
    """The evaporation-limited surface state: J_s > J_s(mu_star) with outflow a^2 F_d*, and its
    mu_d = s_r - Pi > mu_star   (appendix Evaporation-limited drying).

    One scalar root in z = ln(J_s - 1), kernels.roots' falling-root search (Illinois on a bracket
    grown upward from the free state: the outflow falls as the surface gets wetter): mu_s is
    explicit in J_s, so there is no inner surface solve (capped_surface_mu, the nested form in
    mu, costs ~4 rhs calls at 48 cells).  Called only when the free outflow exceeds the limit
    (else it returns the free state's mu_s).  Writes out[0] = J_s, returns mu_d.
    """
    target = a * a * fd_star
    s = falling_root_start(math.log(Js_free - 1.0), 0.25, np.bool_(False))
    while s.phase != DONE:
        q = flux_at_surface_z(s.x, a, work, mat, out)
        s = falling_root_next(s, q - target, np.int64(80), 1e-13 * target, 200)
    return out[1]
