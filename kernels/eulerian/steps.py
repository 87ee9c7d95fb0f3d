"""Time stepping of the paper's Eulerian scheme (kernels/eulerian): RKC2 over its RHS, the spectral
radius by power iteration, the error norm."""

import math

from numba import njit

from ..rkc import rkc2_combine, rkc2_error, rkc2_first, rkc2_stage, rkc2_start
from ..state import slots
from .model import Surf, rhs

# scratch rows of the loop's vecs (one row of N + 1 each)
Vec = slots(
    "EulerVec",
    """
    F0    rhs at the accepted state
    YJM1  RKC2 stage Y_(j-1)
    YJM2  RKC2 stage Y_(j-2)
    FY    rhs at Y_(j-1)
    YNEW  the trial state
    FNEW  rhs at the trial state
    ERR   error estimate of the trial
    EIG   power-iteration direction (warm start of the next estimate)
    YT    perturbed state of the power iteration
    FT    rhs there
    """,
)
NVEC = len(Vec)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def rkc2_step(y, f0, h, s, mode, pb, work, surf, vecs):
    """One RKC2 step: the recursion and error estimate of kernels/rkc.py (SSV98 eqs. 2.4-2.6, 2.9)
    over this scheme's rhs.

    f0 = rhs(y) given; returns 0, or 1 if a stage left the domain.  Into the rows of vecs (Vec):
    YNEW, FNEW = rhs(ynew) (so work and surf describe ynew), ERR = 0.8 (y - ynew) + 0.4 h
    (f0 + fnew); YJM1, YJM2, FY are the stages' scratch.
    """
    n = y.shape[0]
    yjm1, yjm2, fy = vecs[Vec.YJM1], vecs[Vec.YJM2], vecs[Vec.FY]
    ynew, fnew, errv = vecs[Vec.YNEW], vecs[Vec.FNEW], vecs[Vec.ERR]
    if s < 2:
        s = 2
    w0, w1, mt1, cs = rkc2_start(s)
    rkc2_first(y, f0, mt1, h, yjm2, yjm1)
    for j in range(2, s + 1):
        if rhs(yjm1, mode, pb, work, surf, fy) != 0:
            return 1
        mu, nu, mt, gt, cs = rkc2_stage(j, w0, w1, cs)
        rkc2_combine((mu, nu, mt, gt), h, y, yjm1, yjm2, fy, f0, ynew)
        for i in range(n):
            yjm2[i] = yjm1[i]
            yjm1[i] = ynew[i]
    if rhs(ynew, mode, pb, work, surf, fnew) != 0:
        return 1
    rkc2_error(y, ynew, f0, fnew, h, errv)
    return 0


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def spectral_radius(y, fy, mode, pb, work, surf, vecs, iters):
    """Nonlinear power iteration on J d ~ (F(y + eps d) - F(y))/eps, warm-started from vec.

    |d|_2 = 1 and the perturbation has max-norm 1e-7 (phi stays in (0, 1): every phi is >= ~0.1
    from the ends in this model).  surf is restored (work is left as at a perturbed state).
    Returns 1.2 x the estimate (rkc.f's safety factor) or -1 if the RHS failed; vec = the latest
    direction.  Non-local mechanics: no tridiagonal structure is assumed.  vec, ytmp, ftmp: the
    rows EIG, YT, FT of vecs.
    """
    n = y.shape[0]
    vec, ytmp, ftmp = vecs[Vec.EIG], vecs[Vec.YT], vecs[Vec.FT]
    js0 = surf[Surf.JS]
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
        if rhs(ytmp, mode, pb, work, surf, ftmp) != 0:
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
    surf[Surf.JS] = js0
    if not ok:
        return -1.0
    return 1.2 * sigma


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def err_norm(y, errv, rtol, a_scale):
    """Max over cells of |error of phi| / (rtol max(phi (1 - phi), 1e-6)), or of the error of a
    against rtol a_scale, whichever is larger (NaN counts as too large)."""
    n = y.shape[0] - 1
    e = 0.0
    for i in range(n):
        p = y[i]
        sc = rtol * max(p * (1.0 - p), 1e-6)  # error of J - 1 relative to J - 1
        q = abs(errv[i]) / sc
        if q > e or q != q:
            e = q
    q = abs(errv[n]) / (rtol * a_scale)
    if q > e or q != q:
        e = q
    return e
