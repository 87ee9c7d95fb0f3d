"""Tridiagonal Jacobian of kernels.fv.rhs_mode: by finite differences with three colours (3 RHS
calls, ``fd_jacobian``) or exactly by the chain rule from the cell states of one RHS call
(``analytic_jacobian``)."""

import math

import numpy as np
from numba import njit

from .fv import AUTO, CAPPED, face_r2, rhs_mode, work_rows
from .laws import osmotic_stiffness, permeability_J, permeability_J_slope, surface_J_slope
from .state import Surf, Work


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def fd_jacobian(v, f0, pb, mode, work, surf, fd_work, jac):
    """jac (kernels.params.Tridiag) = d(dv/dt)/dv at v (f0 = rhs(v), whose call left the cell J
    in work[Work.J]); fd_work: (3, N) scratch (the steps, the perturbed state and its rhs).

    Column j perturbs v[j] by 1e-7 of the smaller fluid volume of its two cells, which keeps
    both cells' J > 1.  Columns j, j+3, j+6, ... share one RHS call.  Returns 0 or rhs status.
    """
    n = v.shape[0]
    dvref = pb.geo.dvref
    lo, di, up = jac
    delta = fd_work[0]
    vp = fd_work[1]
    fp = fd_work[2]
    J = work[Work.J]
    for j in range(n):
        fl_lo = (J[j] - 1.0) * dvref[j]
        fl_hi = (J[j + 1] - 1.0) * dvref[j + 1] if j < n - 1 else fl_lo
        delta[j] = 1e-7 * min(fl_lo, fl_hi)
    for i in range(n):
        lo[i] = 0.0
        di[i] = 0.0
        up[i] = 0.0
    guess = surf[Surf.JS]
    for colour in range(3):
        for j in range(n):
            vp[j] = v[j]
        for j in range(colour, n, 3):
            vp[j] = v[j] + delta[j]
        surf[Surf.JS] = guess
        st = rhs_mode(vp, pb, mode, work, surf, fp)
        if st != 0:
            surf[Surf.JS] = guess
            return st
        for j in range(colour, n, 3):
            inv = 1.0 / delta[j]
            di[j] = (fp[j] - f0[j]) * inv
            if j > 0:
                up[j - 1] = (fp[j - 1] - f0[j - 1]) * inv
            if j < n - 1:
                lo[j + 1] = (fp[j + 1] - f0[j + 1]) * inv
    surf[Surf.JS] = guess
    return 0


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def _cell_partials(J, r_c, k, Rc, w, alpha, chi, beta):
    """d/dJ and d/dr_c of m = s_r - Pi, g = s_r - s_t and k(J) of one cell   (eq:sigprime, eq:PiMix_nondim).

    lam_t = r_c/Rc, lam_r = J/lam_t^2: s_r = J Rc^4/r_c^4 - 1/J, s_t = (lam_t^2 - 1)/J;
    k = permeability_J(J) is the cell's.  Returns (m_J, m_r, g_J, g_r, k_J).
    """
    lt2 = (r_c / Rc) * (r_c / Rc)
    lam_r = J / lt2
    lr2 = lam_r * lam_r
    iJ = 1.0 / J
    sr_J = (lr2 + 1.0) * iJ * iJ
    sr_r = -4.0 * lr2 * iJ / r_c
    st_J = -(lt2 - 1.0) * iJ * iJ
    st_r = 2.0 * lt2 * iJ / r_c
    return (
        sr_J + osmotic_stiffness(J, w, alpha, chi),
        sr_r,
        sr_J - st_J,
        sr_r - st_r,
        permeability_J_slope(J, k, beta),
    )


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def _cell_face_partials(Ji, r_c, k_i, Rc_i, dvref_i, w, alpha, chi, beta):
    """d(m, g, k) of one cell w.r.t. its lower and upper face volumes: (mL, mR, gL, gR, kL, kR),
    with dJ/dv = -+1/dvref and dr_c/dv = 1/(2 r_c^2) for both faces   (eq:J_to_u)."""
    mJ, mr, gJ, gr, kJ = _cell_partials(Ji, r_c, k_i, Rc_i, w, alpha, chi, beta)
    iv = 1.0 / dvref_i
    q = 0.5 / (r_c * r_c)
    return -mJ * iv + mr * q, mJ * iv + mr * q, -gJ * iv + gr * q, gJ * iv + gr * q, -kJ * iv, kJ * iv


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def analytic_jacobian(v, pb, mode, work, surf, jac):
    """jac (kernels.params.Tridiag: lo, di, up) = d(dv/dt)/dv at v by the chain rule through
    rhs_mode   (eq:darcy, eq:mustar).

    Precondition: rhs_mode(v, pb, mode, work, surf, f0) was the last call, so the work rows hold
    J, rc, lnr, m, g, k, st, Q and surf[Surf.JS], surf[Surf.A] the free surface J_s and a; work and surf
    are only read.
    Cell i moves with v[i-1], v[i]: dJ/dv = -+1/dvref, dr_c/dv = 1/(2 r_c^2).
    Face i < N-1: Q = -C dmu, C = r_f^2 k_f/(r_c[i+1] - r_c[i]), so dQ = Q dlnC - C d(dmu).
    Surface, FREE: as surface_flux, with da/dv = 1/a^2 and dJ_s/da from surface_J_slope;
    CAPPED (AUTO while surf[Surf.CAPPED] = 1): Q = a^2 F_d*, dQ/dv[N-1] = 2 F_d*/a.
    lo[i] = df_i/dv_{i-1}, di[i] = df_i/dv_i, up[i] = df_i/dv_{i+1} (lo[0] = up[N-1] = 0).
    Returns 0, or 1 if some J is not > 1.
    """
    n = v.shape[0]
    lo, di, up = jac
    dvref, Rc = pb.geo
    w, alpha, chi, beta = pb.mat.w, pb.mat.alpha, pb.mat.chi, pb.mat.beta
    J, rc, lnr, m, g, k, _, _ = work_rows(work)
    # cell A = i (its derivatives w.r.t. its lower face v[i-1] (L) and upper face v[i] (R))
    JA = J[0]
    if not (JA > 1.0 and JA < 1e300):
        return 1
    rA = rc[0]
    mAL, mAR, gAL, gAR, kAL, kAR = _cell_face_partials(JA, rA, k[0], Rc[0], dvref[0], w, alpha, chi, beta)
    qA = 0.5 / (rA * rA)  # dr_c/dv of cell A (either face)
    lo[0] = 0.0
    face_r2(v, up, di.view(np.int64))  # r_f^2 into up (each up[i] is read before it is written)
    for i in range(n - 1):
        b = i + 1
        JB = J[b]
        if not (JB > 1.0 and JB < 1e300):
            return 1
        rB = rc[b]
        mBL, mBR, gBL, gBR, kBL, kBR = _cell_face_partials(JB, rB, k[b], Rc[b], dvref[b], w, alpha, chi, beta)
        qB = 0.5 / (rB * rB)
        # the face flux of interior_fluxes and its derivatives
        G = g[i] + g[b]
        L = lnr[b] - lnr[i]
        dmu = m[b] - m[i] + G * L
        rf2 = up[i]  # as in fv.interior_fluxes
        kf = 0.5 * (k[i] + k[b])
        iD = 1.0 / (rB - rA)
        C = rf2 * kf * iD
        Q = -C * dmu
        ikf = 0.5 / kf
        lA = qA / rA  # d ln r_c / dv of cell A (either face)
        lB = qB / rB
        if i > 0:
            lo[i] = C * (-mAL + gAL * L - G * lA) - Q * (kAL * ikf + qA * iD)
        di[i] = C * (mBL - mAR + (gAR + gBL) * L + G * (lB - lA)) - Q * (
            2.0 / (3.0 * v[i]) + (kAR + kBL) * ikf - (qB - qA) * iD
        )
        up[i] = C * (mBR + gBR * L + G * lB) - Q * (kBR * ikf - qB * iD)
        rA = rB
        qA = qB
        mAL = mBL
        mAR = mBR
        gAL = gBL
        gAR = gBR
        kAL = kBL
        kAR = kBR
    # the surface face (cell A = N-1)
    i = n - 1
    up[i] = 0.0
    a = surf[Surf.A]
    if mode == CAPPED or (mode == AUTO and surf[Surf.CAPPED] > 0.5):
        if i > 0:
            lo[i] = 0.0
        di[i] = -2.0 * pb.amb.fd_star / a
        return 0
    Js = surf[Surf.JS]
    p = 1.0 / (a * a)  # da/dv[N-1]
    dJs = surface_J_slope(Js, a, w, alpha, chi) * p  # dJ_s/dv[N-1] at fixed mu_star
    a4 = a * a * a * a
    gs = Js / a4 - a * a / Js
    dgs = (1.0 / a4 + a * a / (Js * Js)) * dJs - (4.0 * Js / (a4 * a) + 2.0 * a / Js) * p
    G = g[i] + gs
    L = math.log(a) - lnr[i]
    dmu = pb.amb.mu_star - m[i] + G * L
    ks = permeability_J(Js, beta)
    kf = 0.5 * (k[i] + ks)
    iD = 1.0 / (a - rA)
    C = a * a * kf * iD
    Q = -C * dmu
    ikf = 0.5 / kf
    lA = qA / rA
    if i > 0:
        lo[i] = C * (-mAL + gAL * L - G * lA) - Q * (kAL * ikf + qA * iD)
    di[i] = C * (-mAR + (gAR + dgs) * L + G * (p / a - lA)) - Q * (
        2.0 * p / a + (kAR + permeability_J_slope(Js, ks, beta) * dJs) * ikf - (p - qA) * iD
    )
    return 0
