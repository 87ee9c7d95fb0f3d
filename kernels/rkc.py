"""Second-order Runge-Kutta-Chebyshev step (RKC2), over caller-allocated arrays.

Written from the published formulas: van der Houwen & Sommeijer (ZAMM 60, 1980), Verwer,
Hundsdorfer & Sommeijer (Numer. Math. 57, 1990) and Sommeijer, Shampine & Verwer, "RKC: an
explicit solver for parabolic PDEs" (J. Comput. Appl. Math. 88, 1998), eqs. (2.4)-(2.6).

With w0 = 1 + eps/s^2 (damping eps = 2/13), w1 = T_s'(w0)/T_s''(w0),
b_j = T_j''(w0)/T_j'(w0)^2 (j >= 2), b_0 = b_1 = b_2, a_j = 1 - b_j T_j(w0):

    Y_0 = y_n
    Y_1 = Y_0 + mt_1 h F_0,                                   mt_1 = b_1 w1
    Y_j = (1 - mu_j - nu_j) Y_0 + mu_j Y_{j-1} + nu_j Y_{j-2}
          + mt_j h F(Y_{j-1}) + gt_j h F_0                    (j = 2..s)
    y_{n+1} = Y_s
    mu_j = 2 w0 b_j/b_{j-1},  nu_j = -b_j/b_{j-2},  mt_j = 2 w1 b_j/b_{j-1},  gt_j = -a_{j-1} mt_j

The stability polynomial is P_s(z) = a_s + b_s T_s(w0 + w1 z); it stays within [-1, 1]
(|P_s| <= 1 - eps/3 roughly, away from z = 0) on the real interval [-beta(s), 0] with
beta(s) = (1 + w0) T_s''(w0)/T_s'(w0) ~ 0.653 s^2 (``rkc2_beta``).

Error estimate (SSV98 eq. (2.9), as in rkc.f): est = 0.8 (y_n - y_{n+1}) + 0.4 h (F_n + F_{n+1}),
i.e. (h^3/15) y''' + O(h^4).  It needs F_{n+1} = F(y_{n+1}); ``rkc2_step`` computes it (the
s-th stage's RHS evaluation of a new step would need it anyway) and returns it in ``fnew``, so a
driver reuses it as F_0 of the next step: s + 1 RHS calls per attempted step, s per accepted step
net of that reuse.  The estimate is O(h^3) per step: control h with exponent 1/3.

One recursion kernel (``_rkc2_core``) serves the model RHS (``kernels.fv.rhs_mode``, problem 0) and a
linear tridiagonal test operator F(y) = A y (problem 1, ``rkc2_step_tridiag``) for the tests.  Its
pieces (``rkc2_start``, ``rkc2_stage``, ``rkc2_first``, ``rkc2_combine``, ``rkc2_error``) are public:
the paper's scheme (kernels/eulerian/steps.py) runs the same recursion over its own RHS.
"""

import math

import numpy as np
from numba import njit

from .fv import rhs_mode
from .params import Tridiag
from .state import Vec
from .tridiag import tridiag_matvec

EPS_DAMP = 2.0 / 13.0
S_MAX = 1000

P_MODEL = 0
P_TRIDIAG = 1


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True)
def chebyshev(s, w0):
    """T_s(w0), T_s'(w0), T_s''(w0) by the three-term recurrences."""
    t0, t1 = 1.0, w0
    d0, d1 = 0.0, 1.0
    e0, e1 = 0.0, 0.0
    if s == 0:
        return t0, d0, e0
    for _ in range(2, s + 1):
        t2 = 2.0 * w0 * t1 - t0
        d2 = 2.0 * t1 + 2.0 * w0 * d1 - d0
        e2 = 4.0 * d1 + 2.0 * w0 * e1 - e0
        t0, t1 = t1, t2
        d0, d1 = d1, d2
        e0, e1 = e1, e2
    return t1, d1, e1


# ---- the recursion's pieces, shared by every RKC2 step (this module's, over kernels.fv, and the
# paper's scheme's, kernels/eulerian/steps.py, over its own RHS): a step is
#     w0, w1, mt1, cs = rkc2_start(s)
#     rkc2_first(y, f0, mt1, h, Y_0, Y_1)
#     for j in 2..s:  F(Y_{j-1});  mu, nu, mt, gt, cs = rkc2_stage(j, w0, w1, cs);
#                     rkc2_combine((mu, nu, mt, gt), h, y, Y_{j-1}, Y_{j-2}, F(Y_{j-1}), f0, Y_j)
#     F(Y_s);  rkc2_error(y, Y_s, f0, F(Y_s), h, errv)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True)
def rkc2_start(s):
    """(w0, w1, mt_1, cs) of an s-stage step (s >= 2): cs = (T_0, T_1, T_0', T_1', T_0'', T_1'',
    b_0, b_1, a_1) at w0, the recursion's state before stage 2 (b_0 = b_1 = b_2)."""
    w0 = 1.0 + EPS_DAMP / (s * s)
    _, ds, es = chebyshev(s, w0)
    w1 = ds / es
    d2 = 4.0 * w0
    b2 = 4.0 / (d2 * d2)  # T_2''/T_2'^2
    return w0, w1, b2 * w1, (1.0, w0, 0.0, 1.0, 0.0, 0.0, b2, b2, 1.0 - b2 * w0)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True)
def rkc2_stage(j, w0, w1, cs):
    """(mu_j, nu_j, mt_j, gt_j) of stage j >= 2 (module docstring) and the state shifted to j."""
    t_jm2, t_jm1, d_jm2, d_jm1, e_jm2, e_jm1, b_jm2, b_jm1, a_jm1 = cs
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
    return mu, nu, mt, gt, (t_jm1, t_j, d_jm1, d_j, e_jm1, e_j, b_jm1, b_j, 1.0 - b_j * t_j)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True)
def rkc2_first(y, f0, mt1, h, y0, y1):
    """Y_0 = y into y0 and Y_1 = y + mt_1 h F_0 into y1."""
    for i in range(y.shape[0]):
        y0[i] = y[i]
        y1[i] = y[i] + mt1 * h * f0[i]


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True)
def rkc2_combine(coef, h, y, yjm1, yjm2, fy, f0, out):
    """Y_j = (1 - mu - nu) y + mu Y_{j-1} + nu Y_{j-2} + mt h F(Y_{j-1}) + gt h F_0 into out;
    coef = (mu, nu, mt, gt) of stage j (rkc2_stage)."""
    mu, nu, mt, gt = coef
    c0 = 1.0 - mu - nu
    for i in range(y.shape[0]):
        out[i] = c0 * y[i] + mu * yjm1[i] + nu * yjm2[i] + h * (mt * fy[i] + gt * f0[i])


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True)
def rkc2_error(y, ynew, f0, fnew, h, errv):
    """The SSV98 estimate 0.8 (y_n - y_{n+1}) + 0.4 h (F_n + F_{n+1}) into errv."""
    for i in range(y.shape[0]):
        errv[i] = 0.8 * (y[i] - ynew[i]) + 0.4 * h * (f0[i] + fnew[i])


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True)
def rkc2_beta(s):
    """Real stability boundary beta(s) = (1 + w0) T_s''(w0)/T_s'(w0) of RKC2 with eps = 2/13."""
    w0 = 1.0 + EPS_DAMP / (s * s)
    _, d, e = chebyshev(s, w0)
    return (1.0 + w0) * e / d


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True)
def rkc2_stages(h, rho, s_max):
    """Stages s >= 2 with (s^2 - 1)/1.54 >= h rho (rkc.f's rule; beta(s) exceeds (s^2-1)/1.54).

    Returns s (capped at s_max); a caller whose h rho exceeds the cap's bound must shorten h to
    ``rkc2_h_max(rho, s_max)``.
    """
    x = 1.54 * h * rho + 1.0
    if not (x < 4.0 * s_max * s_max):  # also catches inf/NaN
        return s_max
    s = 1 + int(math.sqrt(x))
    if s < 2:
        s = 2
    if s > s_max:
        s = s_max
    return s


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True)
def rkc2_h_max(rho, s):
    """Largest h that ``rkc2_stages`` accepts for s stages: (s^2 - 1)/(1.54 rho)."""
    return (s * s - 1.0) / (1.54 * rho)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, inline="always")
def _f(problem, y, jac, pb, mode, work, surf, out):
    """F(y) for the chosen problem; returns the RHS status (0 ok)."""
    if problem == P_MODEL:
        return rhs_mode(y, pb, mode, work, surf, out)
    tridiag_matvec(jac.lo, jac.di, jac.up, y, out)
    return 0


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, inline="always")
def _rkc2_core(problem, v, f0, h, s, mode, jac, pb, sc, new):
    """The Chebyshev recursion (module docstring) with s >= 2 stages; see ``rkc2_step``."""
    n = v.shape[0]
    work = sc.work
    surf = sc.surf
    yjm1 = sc.vec[Vec.K1]
    yjm2 = sc.vec[Vec.K2]
    fy = sc.vec[Vec.Y2]
    errv = sc.vec[Vec.ERR]
    vnew = new[0]
    fnew = new[1]
    if s < 2:
        s = 2
    w0, w1, mt1, cs = rkc2_start(s)
    # stage 1: yjm1 = Y_1, yjm2 = Y_0
    rkc2_first(v, f0, mt1, h, yjm2, yjm1)
    # rotate three buffers (yjm2, yjm1, ycur) without copying; ycur starts as vnew
    ycur = vnew
    which = 1  # buffer holding yjm1: 0 = the caller's yjm2, 1 = yjm1, 2 = vnew
    for j in range(2, s + 1):
        st = _f(problem, yjm1, jac, pb, mode, work, surf, fy)
        if st != 0:
            return 1
        mu, nu, mt, gt, cs = rkc2_stage(j, w0, w1, cs)
        rkc2_combine((mu, nu, mt, gt), h, v, yjm1, yjm2, fy, f0, ycur)
        # shift j -> j + 1
        tmp = yjm2
        yjm2 = yjm1
        yjm1 = ycur
        ycur = tmp
        which = (which + 1) % 3
    # Y_s is in yjm1 (which is vnew, yjm1 or yjm2 depending on the parity of s)
    if which != 2:
        for i in range(n):
            vnew[i] = yjm1[i]
    st = _f(problem, vnew, jac, pb, mode, work, surf, fnew)
    if st != 0:
        return 1
    rkc2_error(v, vnew, f0, fnew, h, errv)
    return 0


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, inline="always")
def rkc2_step(v, f0, h, s, mode, pb, sc, new):
    """One RKC2 step of dv/dt = kernels.fv.rhs_mode(v, pb, mode, ...) with s stages (s >= 2; from ``rkc2_stages``).

    f0 = rhs_mode(v) in the same mode (given).  mode: kernels.fv FREE, CAPPED or AUTO.  pb: the
    kernels.params.Problem; sc: the Scratch (work, surf; vec rows K1, K2, Y2 the stages'
    scratch).  Outputs: new[0] = y_{n+1}, new[1] = rhs_mode(y_{n+1}) (so work/surf hold that
    state on return), sc.vec[Vec.ERR] = the SSV98 estimate 0.8 (v - vnew) + 0.4 h (f0 + fnew).
    RHS calls: s (s - 1 stages + fnew).  Returns 0, or 1 if a stage or vnew leaves the model's
    domain (rhs returned nonzero).
    """
    return _rkc2_core(P_MODEL, v, f0, h, s, mode, Tridiag(f0, f0, f0), pb, sc, new)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True)
def rkc2_step_tridiag(v, f0, h, s, jac, pb, sc, new):
    """The same recursion for F(y) = A y with A = jac tridiagonal (kernels.params.Tridiag).

    For tests (linear diffusion with a known solution).  pb (any Problem of the model's
    types), sc.work and sc.surf are unused placeholders that keep one compiled recursion for
    both problems.
    """
    return _rkc2_core(P_TRIDIAG, v, f0, h, s, np.int64(0), jac, pb, sc, new)
