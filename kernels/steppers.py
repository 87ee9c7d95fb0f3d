"""One time step of each integrator, over caller-allocated arrays.

* ``ros2_step``: the second-order L-stable Rosenbrock method ROS2 (Verwer, Spee, Blom &
  Hundsdorfer, SIAM J. Sci. Comput. 20, 1999), gamma = 1 + 1/sqrt(2), with a first-order
  embedded solution for the error estimate.  Order 2 holds for any approximation of the
  Jacobian (W-method property).
* ``ros34pw2_step``: ROS34PW2 (Rang & Angermann, BIT 45, 2005): four stages, order 3 with an
  embedded order-2 solution, stiffly accurate, L-stable, and a W-method (order 3 with any
  Jacobian approximation, by the method's construction).  Form (Hairer-Wanner):
  (I - g h A) k_i = h f(y + sum_j a_ij k_j) + h A sum_j g_ij k_j;  y+ = y + sum_i b_i k_i.
* ``heun_step``: explicit Heun (RK2) with embedded Euler: the baseline, run at its stability
  limit h <= 2/rho (rho: Gershgorin bound of the tridiagonal Jacobian).

kernels.solve passes the exact tridiagonal Jacobian (kernels.jacobian.analytic_jacobian, fresh
every step), so the W-method property is not relied on; it is what would allow a frozen or
approximate one (reusing it is slower on most scenes: docs/kernels.md).  The time order of
both Rosenbrock methods is checked through the solver: tests/kernels/test_solver.py
``test_time_step_refinement_converges_and_error_follows_the_tolerance``.

Returns: 0, S_DOMAIN (a stage left the model's domain) or S_LINEAR (singular matrix), the codes
of kernels/status.py.

The steps (and kernels.rkc's ``rkc2_step``) are ``inline="always"``: numba types them inside
their one caller, kernels.stepcontrol.trial, instead of compiling each as a library of its own
that would optimise and emit the right-hand side's whole call tree once more (docs/kernels.md,
"Wrappers and library boundaries").
"""

import math

from numba import njit

from .fv import rhs_mode
from .state import Vec
from .status import S_DOMAIN, S_LINEAR
from .tridiag import factor_shifted, thomas_solve, tridiag_matvec

GAMMA_ROS2 = 1.0 + 1.0 / math.sqrt(2.0)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def ros2_step(v, f0, h, mode, jac, pb, sc, vnew):
    """ROS2: (I - g h A) k1 = f(y); (I - g h A) k2 = f(y + h k1) - 2 k1; y+ = y + h(3 k1 + k2)/2.

    errv = y+ - (y + h k1) into sc.vec[Vec.ERR].  jac: kernels.params.Tridiag (A); pb: the
    Problem; sc: the Scratch (its vec rows MLO..D, K1, K2, Y2 are the stages' scratch).  Returns
    0, S_DOMAIN (a stage outside the domain) or S_LINEAR (singular matrix).
    """
    n = v.shape[0]
    lo, di, up = jac
    vec = sc.vec
    mlo, mdi, mup, c, d = vec[Vec.MLO], vec[Vec.MDI], vec[Vec.MUP], vec[Vec.C], vec[Vec.D]
    k1, k2, y2, errv = vec[Vec.K1], vec[Vec.K2], vec[Vec.Y2], vec[Vec.ERR]
    if factor_shifted(lo, di, up, GAMMA_ROS2 * h, mlo, mdi, mup, c, d) != 0:
        return S_LINEAR
    thomas_solve(mlo, c, d, f0, k1)
    for i in range(n):
        y2[i] = v[i] + h * k1[i]
    if rhs_mode(y2, pb, mode, sc.work, sc.surf, k2) != 0:
        return S_DOMAIN
    for i in range(n):
        k2[i] -= 2.0 * k1[i]
    thomas_solve(mlo, c, d, k2, k2)
    for i in range(n):
        vnew[i] = v[i] + h * (1.5 * k1[i] + 0.5 * k2[i])
        errv[i] = 0.5 * h * (k1[i] + k2[i])
    return 0


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def heun_step(v, f0, h, mode, pb, sc, vnew):
    """Heun: y+ = y + h (f(y) + f(y + h f(y)))/2; errv = y+ - (y + h f(y)) into sc.vec[Vec.ERR]
    (scratch: the rows Y2, K2).  Returns 0 or S_DOMAIN."""
    n = v.shape[0]
    y2, f2, errv = sc.vec[Vec.Y2], sc.vec[Vec.K2], sc.vec[Vec.ERR]
    for i in range(n):
        y2[i] = v[i] + h * f0[i]
    if rhs_mode(y2, pb, mode, sc.work, sc.surf, f2) != 0:
        return S_DOMAIN
    for i in range(n):
        vnew[i] = v[i] + 0.5 * h * (f0[i] + f2[i])
        errv[i] = 0.5 * h * (f2[i] - f0[i])
    return 0


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def error_norm(errv, vnew, dvref, tol, dJ, da):
    """RMS over cells of |error of J| / (tol min(J - 1, dJ)), or the error of the radius a
    against 0.1 tol min(a, da), whichever is larger.

    J-differences of the face volumes: the error that matters for the stresses and for phi,
    measured against the fluid content J - 1 or, when smaller, against the scene's whole change
    dJ = |J0 - J_eq| (small deformations would otherwise be resolved to only ~1 % of their change).
    RMS, not max: with the max norm the front crossing each thin skin cell set the step, which
    cost 2.8x the steps at F_d* = 1e6 for the same observables (docs/numerics.md); the radius
    carries the times t50..t99, so its error is held 10x tighter (swelling t99 to 1e-3).
    Returns inf if the new state leaves the domain (some J <= 1).
    """
    n = vnew.shape[0]
    e_prev = 0.0
    v_prev = 0.0
    mx = 0.0
    for i in range(n):
        Jn = (vnew[i] - v_prev) / dvref[i]
        if not (Jn > 1.0):
            return math.inf
        eJ = abs(errv[i] - e_prev) / dvref[i]
        r = eJ / (tol * min(Jn - 1.0, dJ))
        mx += r * r
        e_prev = errv[i]
        v_prev = vnew[i]
    mx = math.sqrt(mx / n)
    a = (3.0 * vnew[n - 1]) ** (1.0 / 3.0)
    ea = abs(errv[n - 1]) / (a * a) / (0.1 * tol * min(a, da))  # error of a = (3 v)^(1/3): dv / a^2
    if ea > mx:
        mx = ea
    if mx != mx:
        return math.inf
    return mx


# ROS34PW2 coefficients (Rang & Angermann 2005, Table 4.2), Hairer-Wanner (alpha, gamma) form
R34_G = 4.3586652150845900e-1
R34_A21 = 8.7173304301691801e-1
R34_A31 = 8.4457060015369423e-1
R34_A32 = -1.1299064236484185e-1
# a41 = a42 = 0, a43 = 1
R34_G21 = -8.7173304301691801e-1
R34_G31 = -9.0338057013044082e-1
R34_G32 = 5.4180672388095326e-2
R34_G41 = 2.4212380706095346e-1
R34_G42 = -1.2232505839045147
R34_G43 = 5.4526025533510214e-1
R34_B1 = 2.4212380706095346e-1
R34_B2 = -1.2232505839045147
R34_B3 = 1.5452602553351020
R34_B4 = 4.3586652150845900e-1
R34_BH1 = 3.7810903145819369e-1
R34_BH2 = -9.6042292212423178e-2
R34_BH3 = 0.5
R34_BH4 = 2.1793326075422950e-1


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def ros34pw2_step(v, f0, h, mode, jac, pb, sc, vnew):
    """One ROS34PW2 step; errv = y+ - y^ (order-2 embedded) into sc.vec[Vec.ERR].  Returns 0,
    S_DOMAIN (a stage outside the domain) or S_LINEAR (singular matrix).  jac, pb, sc as ros2_step
    (scratch rows MLO..D, K1..K4, Y2, TMP)."""
    n = v.shape[0]
    lo, di, up = jac
    vec = sc.vec
    work = sc.work
    surf = sc.surf
    mlo, mdi, mup, c, d = vec[Vec.MLO], vec[Vec.MDI], vec[Vec.MUP], vec[Vec.C], vec[Vec.D]
    k1, k2, k3, k4 = vec[Vec.K1], vec[Vec.K2], vec[Vec.K3], vec[Vec.K4]
    y2, tmp, errv = vec[Vec.Y2], vec[Vec.TMP], vec[Vec.ERR]
    if factor_shifted(lo, di, up, R34_G * h, mlo, mdi, mup, c, d) != 0:
        return S_LINEAR
    # stage 1
    for i in range(n):
        k1[i] = h * f0[i]
    thomas_solve(mlo, c, d, k1, k1)
    # stage 2
    for i in range(n):
        y2[i] = v[i] + R34_A21 * k1[i]
    if rhs_mode(y2, pb, mode, work, surf, k2) != 0:
        return S_DOMAIN
    for i in range(n):
        y2[i] = R34_G21 * k1[i]
    tridiag_matvec(lo, di, up, y2, tmp)
    for i in range(n):
        k2[i] = h * (k2[i] + tmp[i])
    thomas_solve(mlo, c, d, k2, k2)
    # stage 3
    for i in range(n):
        y2[i] = v[i] + R34_A31 * k1[i] + R34_A32 * k2[i]
    if rhs_mode(y2, pb, mode, work, surf, k3) != 0:
        return S_DOMAIN
    for i in range(n):
        y2[i] = R34_G31 * k1[i] + R34_G32 * k2[i]
    tridiag_matvec(lo, di, up, y2, tmp)
    for i in range(n):
        k3[i] = h * (k3[i] + tmp[i])
    thomas_solve(mlo, c, d, k3, k3)
    # stage 4
    for i in range(n):
        y2[i] = v[i] + k3[i]
    if rhs_mode(y2, pb, mode, work, surf, k4) != 0:
        return S_DOMAIN
    for i in range(n):
        y2[i] = R34_G41 * k1[i] + R34_G42 * k2[i] + R34_G43 * k3[i]
    tridiag_matvec(lo, di, up, y2, tmp)
    for i in range(n):
        k4[i] = h * (k4[i] + tmp[i])
    thomas_solve(mlo, c, d, k4, k4)
    for i in range(n):
        vnew[i] = v[i] + R34_B1 * k1[i] + R34_B2 * k2[i] + R34_B3 * k3[i] + R34_B4 * k4[i]
        errv[i] = (
            (R34_B1 - R34_BH1) * k1[i]
            + (R34_B2 - R34_BH2) * k2[i]
            + (R34_B3 - R34_BH3) * k3[i]
            + (R34_B4 - R34_BH4) * k4[i]
        )
    return 0
