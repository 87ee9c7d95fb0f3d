"""Step control of kernels.solve: trial steps of each method from an accepted state until one is
accepted, the step factors after a rejection or an acceptance, and the explicit methods' cap.

Adaptive steps from an embedded error estimate, controlled as in SciPy's and Hairer & Wanner's
codes (named factors below); the explicit methods are also capped at their stability limit.
"""

import math

from numba import njit

from .fv import rhs_mode
from .rkc import S_MAX as RKC_S_MAX
from .rkc import rkc2_h_max, rkc2_stages, rkc2_step
from .state import Surf, Vec
from .status import S_DOMAIN, S_LINEAR
from .steppers import error_norm, heun_step, ros2_step, ros34pw2_step
from .tridiag import gershgorin_radius

# methods
M_ROS2 = 0
M_HEUN = 1
M_ROS34 = 2
M_RKC2 = 3

# Step control, with expo = 1/(order of the error estimate + 1) (Hairer & Wanner II, IV.8; the PI
# memory: Gustafsson, ACM TOMS 20, 1994):
#   rejected trial:  h <- h max(MIN_FACTOR, SAFETY err**-expo), or DOMAIN_FACTOR h when the trial
#                    left the model's domain (error norm inf);
#   accepted step:   h <- h min(MAX_FACTOR, max(MIN_FACTOR, SAFETY err**(-PI_ALPHA expo)
#                    (err_prev/err)**(PI_BETA expo))), no growth right after a rejection,
#                    err_prev floored at ERR_PREV_FLOOR.
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 4.0
PI_ALPHA = 0.7
PI_BETA = 0.4
DOMAIN_FACTOR = 0.25
ERR_PREV_FLOOR = 1e-4
H_MIN_ABS = 1e-300  # step-size underflow: h below H_MIN_ABS or below H_MIN_REL t
H_MIN_REL = 1e-14
HEUN_SAFETY = 0.9  # explicit Heun: h <= HEUN_SAFETY 2/rho, rho the Gershgorin bound
RKC_RHO_MARGIN = 1.2  # RKC2: rho = RKC_RHO_MARGIN x the Gershgorin bound (rkc.f's 20 % margin)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def too_small(h, t):
    """Step-size underflow."""
    return h < H_MIN_ABS or h < H_MIN_REL * t


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def reject_factor(err, expo):
    """The step factor after a rejected trial (error norm err > 1; inf: it left the domain)."""
    if err == math.inf:
        return DOMAIN_FACTOR
    return max(MIN_FACTOR, SAFETY * err**-expo)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def accept_factor(err, err_prev, expo, rejected):
    """The step factor after an accepted step (err <= 1): the PI controller, no growth right
    after a rejection (``rejected``: this step was preceded by one)."""
    fac = MAX_FACTOR if err == 0.0 else SAFETY * err ** (-PI_ALPHA * expo) * (err_prev / err) ** (PI_BETA * expo)
    fac = min(MAX_FACTOR, max(MIN_FACTOR, fac))
    if rejected and fac > 1.0:
        fac = 1.0
    return fac


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def cap_step(method, h, t, t_max, jac):
    """h capped at the explicit methods' stability limit (Jacobian jac) and at t_max - t."""
    if method == M_HEUN:
        h_stab = HEUN_SAFETY * 2.0 / gershgorin_radius(jac.lo, jac.di, jac.up)
        if h > h_stab:
            h = h_stab
    elif method == M_RKC2:
        h_stab = rkc2_h_max(RKC_RHO_MARGIN * gershgorin_radius(jac.lo, jac.di, jac.up), RKC_S_MAX)
        if h > h_stab:
            h = h_stab
    if t + h > t_max:
        h = t_max - t
    return h


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def trial(rn, mode, h, v, f0, surf_guess, new):
    """One trial step of length h from (v, f0) in a fixed surface mode; on success new[0] is the
    state, new[1] = rhs(new[0]) and work/surf describe it.  Returns (status, error norm, rhs
    calls); error inf on failure."""
    pb = rn.pb
    sc = rn.sc
    surf = sc.surf
    vnew = new[0]
    fnew = new[1]
    tol = rn.ctl.tol
    dvref = pb.geo.dvref
    surf[Surf.JS] = surf_guess
    if rn.method == M_ROS34:
        st = ros34pw2_step(v, f0, h, mode, rn.jac, pb, sc, vnew)
    elif rn.method == M_RKC2:
        # rho, for RKC2, from the Jacobian: the Gershgorin bound with RKC_RHO_MARGIN
        rho = RKC_RHO_MARGIN * gershgorin_radius(rn.jac.lo, rn.jac.di, rn.jac.up)
        ns = rkc2_stages(h, rho, RKC_S_MAX)
        st = rkc2_step(v, f0, h, ns, mode, pb, sc, new)
        if st != 0:
            return S_DOMAIN, math.inf, ns
        err = error_norm(sc.vec[Vec.ERR], vnew, dvref, tol, surf[Surf.DJ], surf[Surf.DA])
        return 0, err, ns
    elif rn.method == M_ROS2:
        st = ros2_step(v, f0, h, mode, rn.jac, pb, sc, vnew)
    else:
        st = heun_step(v, f0, h, mode, pb, sc, vnew)
    if st == S_LINEAR:
        return S_LINEAR, math.inf, 1
    if st != 0:
        return S_DOMAIN, math.inf, 1
    err = error_norm(sc.vec[Vec.ERR], vnew, dvref, tol, surf[Surf.DJ], surf[Surf.DA])
    if not (err <= 1.0):
        return 0, err, 1
    surf[Surf.JS] = surf_guess
    if rhs_mode(vnew, pb, mode, sc.work, surf, fnew) != 0:
        return S_DOMAIN, math.inf, 2
    return 0, err, 2


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def attempt(rn, mode, h, t, expo, v, surf_guess):
    """Trial steps from the accepted state (t, v; its rhs in the row F0) until one is accepted
    (error norm <= 1; the rows VNEW, FNEW then hold it), the linear solve fails or the step
    underflows; after each rejection h shrinks by reject_factor.
    Returns (status of the last trial, its error norm, its step, rhs calls, rejections)."""
    vec = rn.sc.vec
    f0 = vec[Vec.F0]
    new = vec[Vec.VNEW : Vec.FNEW + 1]
    t_max = rn.ctl.t_max
    nrhs = 0
    rejects = 0
    while True:
        h = cap_step(rn.method, h, t, t_max, rn.jac)
        st, err, nc = trial(rn, mode, h, v, f0, surf_guess, new)
        nrhs += nc
        if st == S_LINEAR or (err <= 1.0) or too_small(h, t):
            break
        rejects += 1
        if err == math.inf:
            rn.o.rejected_domain += 1.0
        h *= reject_factor(err, expo)
    return st, err, h, nrhs, rejects
