"""The paper's own scheme: Eulerian finite volumes on a uniformly stretched grid (appendix
"Numerical integration", eq:drdefs, eq:philawFV), as a second, independent discretisation.

Unknowns: y[0..N-1] = phi_i, the mean porosity of cell i, and y[N] = a.  The N cells have equal
width dr = a/N of the CURRENT radius, so every face moves with r_f/a da/dt (eq:drdefs).
Per steradian (eq:philawFV divided by 4 pi), with V_i = (r_{i+1}^3 - r_i^3)/3:

    V_i (dphi_i/dt + 3 phi_i/a da/dt) = B_{i+1} - B_i,
    B_f = r_f^3 phi_f/a da/dt + r_f^2 (1 - phi_f) k(phi_f) dmu/dr|_f,
    B_0 = 0 (centre),  B_N = a^2 da/dt (surface).

Index diagram (faces f = 0..N at r_f = a f/N, centres r_c,i = a (i + 1/2)/N):

    centre |-- cell 0 --|-- cell 1 --| ... |-- cell N-1 --| r = a
         f=0          f=1          f=2  f=N-1            f=N
                 B_1 uses cells 0,1            B_N = a^2 da/dt (surface state)

Choices the paper does not spell out (each marked where it is made):
- u_s (eq:phi_to_u) at cell centres from the cumulative integral of the piecewise-constant phi;
  r^3 - 3 int_0^r r'^2 phi dr' is evaluated as 3 int_0^r r'^2 (1 - phi) dr' (the same quantity,
  without the cancellation).  lam_t = r/(r - u_s), J = 1/(1 - phi), lam_r = J/lam_t^2 (this is
  1 - du_s/dr exactly for the cumulative integral).
- dmu/dr at interior faces (eq:equilibrium): [(s_r - Pi)_{i+1} - (s_r - Pi)_i]/dr
  + (g_i + g_{i+1})/r_f with g = s_r - s_t; (1 - phi) k averaged arithmetically.
- Grid-motion flux r_f^3 phi_f/a da/dt with the DONOR-CELL (upwind) phi: the inner cell when the
  faces move inward (drying), the outer one when they move outward.  Central averaging drives
  phi > 1 within ~130 free-drying steps.
- Surface: the surface state J_s solves s_r(J_s, a) - Pi(J_s) = mu_s (kernels.laws.surface_J),
  so (s_r - Pi)_s = mu_s; the outer half of the surface cell uses it:
  dmu/dr|_a = (mu_s - m_{N-1})/(a - r_c,N-1) + (g_{N-1} + g_s)/((a + r_c,N-1)/2), and the
  permeability there is k(phi_s) of the surface state (the bracket of eq:philawFV is evaluated
  AT r = a).  Free outflow Q = -a^2 k(phi_s) dmu/dr|_a (fluid volume flux relative to the
  surface, which moves with the solid), da/dt = -Q_s/a^2 so d(a^3/3)/dt = -Q_s, and
  Q_s = min(Q(mu_star), a^2 F_d*) (evaporation-limited drying).

Solid volume: the semi-discrete scheme conserves sum_i V_i (1 - phi_i) exactly (the fluxes
telescope to B_N = a^2 da/dt = d(a^3/3)/dt), but it is not a linear function of (phi, a), so a
Runge-Kutta step conserves it only to the time-integration error (measured in the tests).

Time integration: RKC2 (the recursion of kernels/rkc.py, repeated here for this RHS: rkc.py's
core is written for kernels.fv.rhs_mode), with the spectral radius from a warm-started nonlinear
power iteration on finite-difference Jacobian-vector products (the mechanics is non-local: the
Jacobian is full, not tridiagonal).  Surface modes FREE and CAPPED with located switches, as in
kernels/solve.py.

The Python wrapper ``solve_paper_grid`` is at the end (non-njit section).
"""
import math
import time

import numpy as np
from numba import njit

from .laws import a_eq as _a_eq
from .laws import osmotic_pressure, permeability, surface_J
from .rkc import EPS_DAMP, S_MAX, _cheb, rkc2_h_max, rkc2_stages
from .roots import illinois_update

FREE = 0
CAPPED = 1
AUTO = 2

# surf slots
S_FFREE = 0   # free outflow per unit area Q(mu_star)/a^2
S_CAPPED = 1  # 1 if the cap was applied
S_JS = 2      # J_s of the free surface state (also the Newton guess)
S_A = 3
S_ADOT = 4
S_TMP = 5
NSURF = 8

# work rows
W_J, W_RC, W_M, W_G, W_KK, W_ST, W_B = 0, 1, 2, 3, 4, 5, 6
NWORK = 7


@njit(cache=True, error_model="numpy")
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
        Rc = (3.0 * Sc) ** (1.0 / 3.0)          # r - u_s at the centre (eq:phi_to_u)
        lam_t = rc / Rc
        J = 1.0 / (1.0 - p)
        lam_r = J / (lam_t * lam_t)
        sr = (lam_r * lam_r - 1.0) / J
        stt = (lam_t * lam_t - 1.0) / J
        work[W_J, i] = J
        work[W_RC, i] = rc
        work[W_M, i] = sr - osmotic_pressure(J, w, alpha, chi)
        work[W_G, i] = sr - stt
        work[W_KK, i] = (1.0 - p) * permeability(p, beta)
        work[W_ST, i] = stt
        S += (1.0 - p) * (rhi * rhi * rhi - rlo * rlo * rlo) / 3.0
    return 0


@njit(cache=True, error_model="numpy")
def surface_flux(mu_s, a, m_in, g_in, rc_in, w, alpha, chi, beta, Js_guess, out):
    """Outward fluid flux Q (per steradian) through r = a for surface potential mu_s.

    The outer half of the surface cell: from its centre rc_in to the surface state J_s
    (kernels.laws.surface_J, eq:sigrstar + eq:mustar), k at the surface state.  out[0] = J_s.
    """
    Js = surface_J(a, mu_s, w, alpha, chi, Js_guess)
    lam_r = Js / (a * a)
    g_s = (lam_r * lam_r - a * a) / Js
    dmudr = (mu_s - m_in) / (a - rc_in) + (g_in + g_s) / (0.5 * (a + rc_in))
    ks = permeability(1.0 - 1.0 / Js, beta)
    out[0] = Js
    return -a * a * ks * dmudr


@njit(cache=True, error_model="numpy")
def rhs(y, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf, dydt):
    """dy/dt of the paper's scheme (module docstring) in surface mode FREE, CAPPED or AUTO.

    surf: [F_free, capped, J_s (free), a, da/dt, ...].  Returns 0, or 1 outside the domain.
    """
    n = y.shape[0] - 1
    a = y[n]
    if not (a > 0.0 and a < 1e100):
        return 1
    phi = y[:n]
    if cell_states(phi, a, xf, xc, w, alpha, chi, beta, work) != 0:
        return 1
    m = work[W_M]
    g = work[W_G]
    kk = work[W_KK]
    rcs = work[W_RC]
    B = work[W_B]
    tmp = surf[S_TMP:S_TMP + 1]
    Qf = surface_flux(mu_star, a, m[n - 1], g[n - 1], rcs[n - 1], w, alpha, chi, beta, surf[S_JS], tmp)
    if not (tmp[0] > 1.0 and Qf == Qf):
        return 1
    surf[S_JS] = tmp[0]
    surf[S_FFREE] = Qf / (a * a)
    surf[S_A] = a
    cap = a * a * fd_star
    Qs = Qf
    surf[S_CAPPED] = 0.0
    if mode == CAPPED or (mode == AUTO and Qf > cap):
        Qs = cap
        surf[S_CAPPED] = 1.0
    adot = -Qs / (a * a)
    surf[S_ADOT] = adot
    dr = a / n
    # interior faces f = 1..n-1 between cells f-1 and f; B[f-1] holds B_f
    for f in range(1, n):
        rf = a * xf[f]
        dmudr = (m[f] - m[f - 1]) / dr + (g[f - 1] + g[f]) / rf
        pu = phi[f - 1] if adot < 0.0 else phi[f]   # donor cell of the grid-motion flux
        B[f - 1] = rf * rf * rf * pu / a * adot + rf * rf * 0.5 * (kk[f - 1] + kk[f]) * dmudr
    B[n - 1] = a * a * adot
    a3 = a * a * a
    for i in range(n):
        Bin = B[i - 1] if i > 0 else 0.0
        dydt[i] = -3.0 * phi[i] / a * adot + (B[i] - Bin) / (a3 * vol[i])
    dydt[n] = adot
    return 0


@njit(cache=True, error_model="numpy")
def solid_volume(y, vol):
    """sum_i V_i (1 - phi_i) per steradian (1/3 for the unit dry sphere)."""
    n = y.shape[0] - 1
    a = y[n]
    s = 0.0
    for i in range(n):
        s += vol[i] * (1.0 - y[i])
    return a * a * a * s


@njit(cache=True, error_model="numpy")
def capped_surface_J(y, fd_star, mu_star, xf, xc, w, alpha, chi, beta, work, Js_guess, out):
    """J_s of the evaporation-limited surface: mu_d in [mu_star, m_in] with Q(mu_d) = a^2 F_d*.

    Needs work from an rhs call at y.  Illinois regula falsi on the bracket (Q(mu_star) > cap,
    Q(m_in + ...) <= cap found by expansion).  Returns mu_d; out[0] = J_s.

    Q(mu_s) is NOT monotone on this grid: k(phi_s) grows as the surface wets.  Measured at t = 0,
    300 cells: Q/a^2 = 1.189e5 at mu_star = -5e3, a maximum 1.249e5 near mu_s = -3e3, then falling.
    So for F_d* just below the grid's F_d(0+) the root mu_d lies beyond the maximum, far from
    mu_star: the surface stress at t = 0+ jumps (21.4 at 0.999 F_d(0+), 28.74 above it).
    """
    n = y.shape[0] - 1
    a = y[n]
    m_in = work[W_M, n - 1]
    g_in = work[W_G, n - 1]
    rc_in = work[W_RC, n - 1]
    target = a * a * fd_star
    lo = mu_star
    flo = surface_flux(lo, a, m_in, g_in, rc_in, w, alpha, chi, beta, Js_guess, out) - target
    if flo <= 0.0:
        return lo
    step = max(1.0, abs(m_in - mu_star))
    hi = mu_star + step
    fhi = surface_flux(hi, a, m_in, g_in, rc_in, w, alpha, chi, beta, out[0], out) - target
    it = 0
    while fhi > 0.0 and it < 60:
        lo = hi
        flo = fhi
        step *= 2.0
        hi = mu_star + step
        fhi = surface_flux(hi, a, m_in, g_in, rc_in, w, alpha, chi, beta, out[0], out) - target
        it += 1
    side = 0
    x = hi
    for _ in range(200):
        x = (lo * fhi - hi * flo) / (fhi - flo)
        fx = surface_flux(x, a, m_in, g_in, rc_in, w, alpha, chi, beta, out[0], out) - target
        if abs(fx) <= 1e-12 * target or abs(hi - lo) <= 1e-15 * (abs(lo) + abs(hi)):
            break
        lo, hi, flo, fhi, side = illinois_update(x, fx, lo, hi, flo, fhi, side)
    return x


@njit(cache=True, error_model="numpy")
def rkc2_step(y, f0, h, s, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf,
              yjm1, yjm2, fy, ynew, fnew, errv):
    """One RKC2 step (recursion and error estimate as in kernels/rkc.py, SSV98 eqs. 2.4-2.6, 2.9).

    f0 = rhs(y) given; returns 0, or 1 if a stage left the domain.  ynew, fnew = rhs(ynew) (so work
    and surf describe ynew), errv = 0.8 (y - ynew) + 0.4 h (f0 + fnew).
    """
    n = y.shape[0]
    if s < 2:
        s = 2
    w0 = 1.0 + EPS_DAMP / (s * s)
    _, ds, es = _cheb(s, w0)
    w1 = ds / es
    t_jm2, t_jm1 = 1.0, w0
    d_jm2, d_jm1 = 0.0, 1.0
    e_jm2, e_jm1 = 0.0, 0.0
    b2 = 4.0 / (16.0 * w0 * w0)
    b_jm2 = b2
    b_jm1 = b2
    a_jm1 = 1.0 - b_jm1 * t_jm1
    mt1 = b_jm1 * w1
    for i in range(n):
        yjm2[i] = y[i]
        yjm1[i] = y[i] + mt1 * h * f0[i]
    for j in range(2, s + 1):
        if j == 2:
            t_j, d_j, e_j = 2.0 * w0 * w0 - 1.0, 4.0 * w0, 4.0
        else:
            t_j = 2.0 * w0 * t_jm1 - t_jm2
            d_j = 2.0 * t_jm1 + 2.0 * w0 * d_jm1 - d_jm2
            e_j = 4.0 * d_jm1 + 2.0 * w0 * e_jm1 - e_jm2
        b_j = e_j / (d_j * d_j)
        mu = 2.0 * w0 * b_j / b_jm1
        nu = -b_j / b_jm2
        mt = 2.0 * w1 * b_j / b_jm1
        gt = -a_jm1 * mt
        if rhs(yjm1, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf, fy) != 0:
            return 1
        c0 = 1.0 - mu - nu
        for i in range(n):
            ynew[i] = c0 * y[i] + mu * yjm1[i] + nu * yjm2[i] + h * (mt * fy[i] + gt * f0[i])
        for i in range(n):
            yjm2[i] = yjm1[i]
            yjm1[i] = ynew[i]
        t_jm2, t_jm1 = t_jm1, t_j
        d_jm2, d_jm1 = d_jm1, d_j
        e_jm2, e_jm1 = e_jm1, e_j
        b_jm2, b_jm1 = b_jm1, b_j
        a_jm1 = 1.0 - b_j * t_j
    if rhs(ynew, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf, fnew) != 0:
        return 1
    for i in range(n):
        errv[i] = 0.8 * (y[i] - ynew[i]) + 0.4 * h * (f0[i] + fnew[i])
    return 0


@njit(cache=True, error_model="numpy")
def spectral_radius(y, fy, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf,
                    vec, ytmp, ftmp, iters):
    """Nonlinear power iteration on J d ~ (F(y + eps d) - F(y))/eps, warm-started from vec.

    |d|_2 = 1 and the perturbation has max-norm 1e-7 (phi stays in (0, 1): every phi is >= ~0.1
    from the ends in this model).  surf is restored (work is left as at a perturbed state).
    Returns 1.2 x the estimate (rkc.f's safety factor) or -1 if the RHS failed; vec = the latest
    direction.  Non-local mechanics: no tridiagonal structure is assumed.
    """
    n = y.shape[0]
    js0 = surf[S_JS]
    nd = 0.0
    for i in range(n):
        nd += vec[i] * vec[i]
    if not (nd > 0.0 and nd < 1e300):
        for i in range(n):
            vec[i] = 1.0 if i % 2 == 0 else -1.0
    sigma = 0.0
    ok = False
    for it in range(iters):
        nd = 0.0
        for i in range(n):
            nd += vec[i] * vec[i]
        nd = math.sqrt(nd)
        if not (nd > 0.0 and nd < 1e300):
            break
        vmax = 0.0
        for i in range(n):
            vec[i] /= nd
            vmax = max(vmax, abs(vec[i]))
        eps = 1e-7 / vmax
        for i in range(n):
            ytmp[i] = y[i] + eps * vec[i]
        if rhs(ytmp, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf, ftmp) != 0:
            break
        nrm = 0.0
        for i in range(n):
            vec[i] = (ftmp[i] - fy[i]) / eps
            nrm += vec[i] * vec[i]
        sigma_new = math.sqrt(nrm)
        ok = True
        if it > 0 and abs(sigma_new - sigma) <= 0.01 * sigma_new:
            sigma = sigma_new
            break
        sigma = sigma_new
    surf[S_JS] = js0
    if not ok:
        return -1.0
    return 1.2 * sigma


# observables (obs slots)
O_MAX_ST, O_MAX_ST_CELLS, O_MAX_ST_SURF = 0, 1, 2
O_T_MAX, O_T_MAX_CELLS, O_T_MAX_SURF, O_R_MAX_CELLS = 3, 4, 5, 6
O_T_CROSS, O_FD0, O_FD_FREE0, O_FD_MAX, O_T_FD_MAX = 7, 8, 9, 10, 11
O_T50, O_T90, O_T99, O_A_FINAL, O_T_FINAL = 12, 13, 14, 15, 16
O_STEPS, O_REJECT, O_RHS, O_EVENTS = 17, 18, 19, 20
O_PHI_MIN, O_PHI_MAX, O_SOLID_DRIFT, O_SOLID_FINAL, O_RHO_MAX, O_CAPPED0, O_RHO_EVALS = 21, 22, 23, 24, 25, 26, 27
NOBS = 28

# status codes
ST_OK, ST_DOMAIN, ST_MAX_STEPS, ST_UNDERFLOW, ST_INIT, ST_STALLED = 0, 1, 2, 3, 4, 5

# scratch rows of vecs
V_F0, V_YJM1, V_YJM2, V_FY, V_YNEW, V_FNEW, V_ERR, V_EIG, V_YT, V_FT, V_YSAVE = 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10
NVEC = 11

SETTLE = 1e-4       # settled when |a - a_eq| <= SETTLE |a0 - a_eq|
EVENT_TOL = 1e-6    # a located switch has |F_free - target| <= EVENT_TOL F_d*
RHO_EVERY = 25      # accepted steps between spectral-radius updates


@njit(cache=True, error_model="numpy")
def _observe(y, t, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf, tmp, obs, solid0):
    """Fold the accepted state y (work/surf from an rhs call at y) into obs."""
    n = y.shape[0] - 1
    a = y[n]
    st = work[W_ST]
    best = -math.inf
    ib = 0
    for i in range(n):
        if st[i] > best:
            best = st[i]
            ib = i
    if best > obs[O_MAX_ST_CELLS]:
        obs[O_MAX_ST_CELLS] = best
        obs[O_T_MAX_CELLS] = t
        obs[O_R_MAX_CELLS] = work[W_RC, ib]
    if mode == CAPPED:
        capped_surface_J(y, fd_star, mu_star, xf, xc, w, alpha, chi, beta, work, surf[S_JS], tmp)
        Js = tmp[0]
    else:
        Js = surf[S_JS]
    ss = (a * a - 1.0) / Js
    if ss > obs[O_MAX_ST_SURF]:
        obs[O_MAX_ST_SURF] = ss
        obs[O_T_MAX_SURF] = t
    m = max(best, ss)
    if m > obs[O_MAX_ST]:
        obs[O_MAX_ST] = m
        obs[O_T_MAX] = t
    fd = -surf[S_ADOT]
    if fd > obs[O_FD_MAX]:
        obs[O_FD_MAX] = fd
        obs[O_T_FD_MAX] = t
    for i in range(n):
        if y[i] < obs[O_PHI_MIN]:
            obs[O_PHI_MIN] = y[i]
        if y[i] > obs[O_PHI_MAX]:
            obs[O_PHI_MAX] = y[i]
    sv = solid_volume(y, vol)
    d = abs(sv - solid0) / solid0
    if d > obs[O_SOLID_DRIFT]:
        obs[O_SOLID_DRIFT] = d
    obs[O_SOLID_FINAL] = sv


@njit(cache=True, error_model="numpy")
def _err_norm(y, errv, rtol, a_scale):
    n = y.shape[0] - 1
    e = 0.0
    for i in range(n):
        p = y[i]
        sc = rtol * max(p * (1.0 - p), 1e-6)   # error of J - 1 relative to J - 1
        q = abs(errv[i]) / sc
        if q > e or q != q:
            e = q
    q = abs(errv[n]) / (rtol * a_scale)
    if q > e or q != q:
        e = q
    return e


@njit(cache=True, error_model="numpy")
def solve_loop(y, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, a0, aeq, rtol, h0, max_steps,
               obs, work, vecs, surf, tmp):
    """Integrate the paper's scheme from y (uniform equilibrium at t = 0) until settled.

    Whole loop in nopython.  Surface modes FREE/CAPPED with located switches: CAPPED -> FREE
    (the release; t_c) when F_free falls to F_d*; FREE -> CAPPED when F_free rises to
    (1 + rtol) F_d* (the margin avoids chattering where F_free grazes F_d*).  Returns a status.
    """
    n1 = y.shape[0]
    n = n1 - 1
    f0 = vecs[V_F0]
    yjm1 = vecs[V_YJM1]
    yjm2 = vecs[V_YJM2]
    fy = vecs[V_FY]
    ynew = vecs[V_YNEW]
    fnew = vecs[V_FNEW]
    errv = vecs[V_ERR]
    eig = vecs[V_EIG]
    yt = vecs[V_YT]
    ft = vecs[V_FT]
    for k in range(NOBS):
        obs[k] = 0.0
    obs[O_MAX_ST] = -math.inf
    obs[O_MAX_ST_CELLS] = -math.inf
    obs[O_MAX_ST_SURF] = -math.inf
    obs[O_PHI_MIN] = math.inf
    obs[O_PHI_MAX] = -math.inf
    obs[O_FD_MAX] = -math.inf
    obs[O_T_CROSS] = math.nan
    obs[O_T50] = math.nan
    obs[O_T90] = math.nan
    obs[O_T99] = math.nan
    nrhs = 0
    has_cap = fd_star < math.inf
    surf[S_JS] = y[n] ** 3
    if rhs(y, AUTO, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf, f0) != 0:
        return ST_INIT
    nrhs += 1
    obs[O_FD_FREE0] = surf[S_FFREE]
    mode = CAPPED if surf[S_CAPPED] > 0.5 else FREE
    obs[O_CAPPED0] = 1.0 if mode == CAPPED else 0.0
    obs[O_FD0] = -surf[S_ADOT]
    solid0 = solid_volume(y, vol)
    t = 0.0
    _observe(y, t, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf, tmp, obs, solid0)
    c = surf[S_FFREE] - fd_star if has_cap else -math.inf
    dA = aeq - a0
    a_scale = abs(dA)
    for i in range(n1):
        eig[i] = 0.0
    rho = spectral_radius(y, f0, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf,
                          eig, yt, ft, 50)
    nrhs += 50
    obs[O_RHO_EVALS] += 1
    if rho <= 0.0:
        return ST_INIT
    obs[O_RHO_MAX] = rho
    h = h0
    since_rho = 0
    rejected_last = False
    need_rho = False
    steps = 0
    rejects = 0
    events = 0
    status = ST_MAX_STEPS
    while steps + rejects < max_steps:
        if need_rho or since_rho >= RHO_EVERY:
            r = spectral_radius(y, f0, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf,
                                eig, yt, ft, 20)
            nrhs += 20
            obs[O_RHO_EVALS] += 1
            if r > 0.0:
                rho = r
                if rho > obs[O_RHO_MAX]:
                    obs[O_RHO_MAX] = rho
            since_rho = 0
            need_rho = False
        s = rkc2_stages(h, rho, S_MAX)
        if s == S_MAX and h > rkc2_h_max(rho, S_MAX):
            h = rkc2_h_max(rho, S_MAX)
        st = rkc2_step(y, f0, h, s, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf,
                       yjm1, yjm2, fy, ynew, fnew, errv)
        nrhs += s
        err = _err_norm(y, errv, rtol, a_scale) if st == 0 else math.inf
        if not (err <= 1.0):
            rejects += 1
            h *= 0.25 if st != 0 or err != err or err > 1e6 else max(0.1, 0.8 * err ** (-1.0 / 3.0))
            rejected_last = True
            need_rho = True
            if h < 1e-300 or h < 1e-15 * max(t, 1e-300):
                status = ST_UNDERFLOW
                break
            continue
        fac = 0.8 * err ** (-1.0 / 3.0) if err > 0.0 else 5.0
        fac = min(1.0 if rejected_last else 5.0, max(0.1, fac))
        h_next = h * fac
        rejected_last = False
        # surface-mode switch?
        switched = False
        if has_cap:
            c1 = surf[S_FFREE] - fd_star
            target = 0.0 if mode == CAPPED else rtol * fd_star
            sg = -1.0 if mode == CAPPED else 1.0
            ctol = EVENT_TOL * fd_star
            if sg * (c1 - target) > -ctol:
                # Illinois on the step length: g(h) = sg (c(h) - target), g(0) < 0, g(h) >= -ctol
                hlo = 0.0
                glo = sg * (c - target)
                hhi = h
                ghi = sg * (c1 - target)
                side = 0
                hh = h
                ok = abs(ghi) <= ctol
                for _ in range(60):
                    if ok:
                        break
                    hh = (hlo * ghi - hhi * glo) / (ghi - glo)
                    if not (hh > hlo and hh < hhi):
                        hh = 0.5 * (hlo + hhi)
                    s2 = rkc2_stages(hh, rho, S_MAX)
                    st2 = rkc2_step(y, f0, hh, s2, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star,
                                    work, surf, yjm1, yjm2, fy, ynew, fnew, errv)
                    nrhs += s2
                    if st2 != 0:
                        hhi = hh
                        continue
                    gx = sg * (surf[S_FFREE] - fd_star - target)
                    if abs(gx) <= ctol:
                        ok = True
                        break
                    if gx > 0.0:
                        hhi = hh
                        ghi = gx
                        if side == 1:
                            glo *= 0.5
                        side = 1
                    else:
                        hlo = hh
                        glo = gx
                        if side == -1:
                            ghi *= 0.5
                        side = -1
                    if hhi - hlo <= 1e-14 * max(t, hhi):
                        break
                if not ok:
                    # the last trial is not within ctol: take the bracket end past the switch
                    s2 = rkc2_stages(hhi, rho, S_MAX)
                    st2 = rkc2_step(y, f0, hhi, s2, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star,
                                    work, surf, yjm1, yjm2, fy, ynew, fnew, errv)
                    nrhs += s2
                    hh = hhi
                    if st2 != 0:
                        status = ST_DOMAIN
                        break
                h = hh
                switched = True
        # accept ynew
        t_old = t
        a_old = y[n]
        t += h
        for i in range(n1):
            y[i] = ynew[i]
        steps += 1
        since_rho += 1
        if switched:
            events += 1
            if mode == CAPPED:
                mode = FREE
                obs[O_T_CROSS] = t
            else:
                mode = CAPPED
            need_rho = True
            # RHS of the new mode at the accepted state (F_0 of the next step)
            if rhs(y, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf, f0) != 0:
                status = ST_DOMAIN
                break
            nrhs += 1
            h_next = max(h_next, h)
        else:
            for i in range(n1):
                f0[i] = fnew[i]
        c = surf[S_FFREE] - fd_star if has_cap else -math.inf
        _observe(y, t, mode, xf, xc, vol, w, alpha, chi, beta, mu_star, fd_star, work, surf, tmp, obs, solid0)
        # progress times (linear between accepted states)
        a_new = y[n]
        for k, frac in ((O_T50, 0.5), (O_T90, 0.9), (O_T99, 0.99)):
            if obs[k] != obs[k]:
                target_a = a0 + frac * dA
                if (a_new - target_a) * dA >= 0.0:
                    obs[k] = t_old + (t - t_old) * (target_a - a_old) / (a_new - a_old)
        h = h_next
        # settled: a at a_eq and no longer moving (|da/dt| t small: not just passing through a_eq,
        # which a run whose solid volume drifted by more than ~SETTLE would do)
        still = abs(surf[S_ADOT]) * t <= 10.0 * SETTLE * a_scale
        if still and abs(a_new - aeq) <= SETTLE * a_scale:
            status = ST_OK
            break
        if still and obs[O_T99] == obs[O_T99] and t > 10.0 * obs[O_T99]:
            # at rest away from a_eq: the grid's equilibrium moved because solid volume drifted
            status = ST_STALLED
            break
    obs[O_A_FINAL] = y[n]
    obs[O_T_FINAL] = t
    obs[O_STEPS] = steps
    obs[O_REJECT] = rejects
    obs[O_RHS] = nrhs
    obs[O_EVENTS] = events
    return status


# ---------------------------------------------------------------------------------------------
# Python section (not compiled): geometry, initial state, readback.
# ---------------------------------------------------------------------------------------------

STATUS_WORDS = {ST_OK: "ok", ST_DOMAIN: "domain", ST_MAX_STEPS: "max_steps", ST_UNDERFLOW: "step_underflow",
                ST_INIT: "domain", ST_STALLED: "stalled"}
STATUS_MESSAGES = {
    ST_OK: "settled at equilibrium",
    ST_DOMAIN: "a state left the model's domain (phi outside (0, 1)) and no smaller step helped",
    ST_MAX_STEPS: "step budget exhausted before the scene settled",
    ST_UNDERFLOW: "step size underflow",
    ST_INIT: "the initial state is outside the model's domain",
    ST_STALLED: "came to rest away from a_eq: solid volume drifted (tighten rtol)",
}

# The time-integration tolerance is rtol * TIME_TOL_FACTOR.  Measured (free drying, 20/40/80
# cells): the solid-volume drift, pure time-integration error (the semi-discrete scheme
# conserves solid to round-off), is 7e-3/3e-3/1.5e-3 at a step tolerance of 1e-3, 3e-4/2e-4/1e-4
# at 1e-5; with 1e-3 the 20- and 40-cell runs come to rest away from a_eq (status stalled).
TIME_TOL_FACTOR = 0.01


def geometry(cells: int):
    """Unit-radius geometry of the uniformly stretched grid: faces, centres, cell volumes / a^3."""
    xf = np.linspace(0.0, 1.0, cells + 1)
    xc = 0.5 * (xf[1:] + xf[:-1])        # r_i = (i - 1/2) dr (appendix), not volume midpoints
    vol = (xf[1:] ** 3 - xf[:-1] ** 3) / 3.0
    return xf, xc, vol


def solve_paper_grid(scene, cells: int, rtol: float = 1e-3, max_steps: int = 2_000_000, h0: float = 1e-14) -> dict:
    """Solve ``scene`` (sweep.scene.Scene) with the paper's Eulerian scheme on ``cells`` cells.

    rtol: accuracy target of the time integration; the step tolerance is rtol * TIME_TOL_FACTOR.
    Only fd_star, mu0, mu, beta, omega_ratio, alpha, chi of the scene are read (not its cells,
    rtol, method or grid).

    Keys as run_scene's where they mean the same; max_s_theta is the larger of the cell-centred
    maximum (max_s_theta_cells) and the surface value (a^2 - 1)/J_s (max_s_theta_surface).
    fd_initial is F_d(0+) (= min(free, F_d*)), fd_free_initial the grid's free outflow at t = 0.
    """
    w, al, ch, beta = scene.omega_ratio, scene.alpha, scene.chi, scene.beta
    a0 = _a_eq(scene.mu0, w, al, ch)
    aeq = _a_eq(scene.mu, w, al, ch)
    xf, xc, vol = geometry(cells)
    y = np.empty(cells + 1)
    y[:cells] = 1.0 - 1.0 / a0 ** 3
    y[cells] = a0
    obs = np.zeros(NOBS)
    work = np.zeros((NWORK, cells))
    vecs = np.zeros((NVEC, cells + 1))
    surf = np.zeros(NSURF)
    tmp = np.zeros(2)
    fd = float(scene.fd_star)
    t0 = time.perf_counter()
    tol = rtol * TIME_TOL_FACTOR
    status = solve_loop(y, xf, xc, vol, w, al, ch, beta, scene.mu, fd, a0, aeq, tol, h0, int(max_steps),
                        obs, work, vecs, surf, tmp)
    wall = time.perf_counter() - t0
    nan2none = lambda x: None if not np.isfinite(x) else float(x)  # noqa: E731
    return {
        "a0": float(a0),
        "a_eq": float(aeq),
        "a_final": float(obs[O_A_FINAL]),
        "t_final": float(obs[O_T_FINAL]),
        "max_s_theta": float(obs[O_MAX_ST]),
        "t_max_s_theta": float(obs[O_T_MAX]),
        "max_s_theta_cells": float(obs[O_MAX_ST_CELLS]),
        "t_max_s_theta_cells": float(obs[O_T_MAX_CELLS]),
        "r_max_s_theta_cells": float(obs[O_R_MAX_CELLS]),
        "max_s_theta_surface": float(obs[O_MAX_ST_SURF]),
        "t_max_s_theta_surface": float(obs[O_T_MAX_SURF]),
        "max_at_surface": bool(obs[O_MAX_ST_SURF] >= obs[O_MAX_ST_CELLS]),
        "t_crossover": nan2none(obs[O_T_CROSS]),
        "capped_at_start": bool(obs[O_CAPPED0] > 0.5),
        "t50": nan2none(obs[O_T50]),
        "t90": nan2none(obs[O_T90]),
        "t99": nan2none(obs[O_T99]),
        "fd_initial": float(obs[O_FD0]),
        "fd_free_initial": float(obs[O_FD_FREE0]),
        "fd_max": float(obs[O_FD_MAX]),
        "t_fd_max": float(obs[O_T_FD_MAX]),
        "phi_min": float(obs[O_PHI_MIN]),
        "phi_max": float(obs[O_PHI_MAX]),
        "solid_drift": float(obs[O_SOLID_DRIFT]),
        "solid_final": float(obs[O_SOLID_FINAL]),
        "rho_max": float(obs[O_RHO_MAX]),
        "events": int(obs[O_EVENTS]),
        "steps": int(obs[O_STEPS]),
        "rejected": int(obs[O_REJECT]),
        "rhs_evals": int(obs[O_RHS]),
        "wall_s": wall,
        "method": "paper-euler",
        "integrator": "rkc2",
        "grid": "paper",
        "cells": int(cells),
        "rtol": float(rtol),
        "time_tol": float(tol),
        "status": STATUS_WORDS.get(int(status), "error"),
        "status_code": int(status),
        "message": STATUS_MESSAGES.get(int(status), f"status {status}"),
    }
