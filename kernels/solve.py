"""The whole time loop of one scene, compiled end to end (nopython mode).

Adaptive steps from an embedded error estimate; the explicit baseline is also capped at its
stability limit.  The crossover time (the evaporation limit ceasing to bind) is located as an
event: the step that crosses it is shortened by regula falsi so that a step ends on it.
Integer status codes; ``sweep`` turns them into messages.
"""
import math

import numpy as np
from numba import njit

from .fv import CAPPED, FREE, rhs_mode
from .jacobian import analytic_jacobian
from .observe import hermite, hermite_crossing, max_cell_stress, monotone_slopes, surface_state
from .rkc import S_MAX as RKC_S_MAX, rkc2_h_max, rkc2_stages, rkc2_step
from .steppers import error_norm, heun_step, ros2_step, ros34pw2_step
from .tridiag import gershgorin_radius

# methods
M_ROS2 = 0
M_HEUN = 1
M_ROS34 = 2
M_RKC2 = 3

# status codes
S_OK = 0
S_DOMAIN = 1      # a state left the model's domain (J <= 1) and no smaller step helped
S_MAXSTEPS = 2
S_TMAX = 3        # did not settle before t_max
S_HMIN = 4        # step size underflow
S_LINEAR = 5
S_METHOD = 6      # steppers=None (ROS34PW2 only) with another method: a caller's error

# observable slots in obs
O_A_FINAL, O_T_FINAL, O_MAX_ST, O_T_MAX, O_R_MAX, O_T_CROSS, O_T50, O_T90, O_T99 = 0, 1, 2, 3, 4, 5, 6, 7, 8
O_STEPS, O_RHS, O_REJECT, O_CAPPED, O_MAX_SURF, O_MAX_CELLS, O_JACS, O_FD0, O_FD_MAX, O_NTRACE = (
    9, 10, 11, 12, 13, 14, 15, 16, 17, 18)
O_MAX_AT_SURFACE = 19
O_EVENTS = 20
O_MIN_J = 21      # smallest cell J over every accepted state (must stay > 1)
O_REJ_DOMAIN = 22  # rejections because a stage or the new state left the domain (J <= 1)
O_ZOOMS = 23
O_T_CROSS_LAST = 24  # the last release (equals O_T_CROSS unless the limit re-engaged)
O_RECAPS = 25        # re-engagements of the limit after the first release
O_STOP = 26          # why the loop ended: 0 settled (or a failure status), 1 peak final (peak_drop > 0)
NOBS = 27

# trace columns
T_T, T_A, T_FD, T_PHI_S, T_MAX_ST, T_MU_S, T_CAPPED = 0, 1, 2, 3, 4, 5, 6
NTRACE_COLS = 7

NVEC = 27

# Position of ``steppers`` in solve_scene's signature (the compiled-build kind: none = ROS34PW2 only,
# int64 = every stepper): cache readers (sweep.cli, sweep.execute) look it up there, not at the
# last argument, which the optional snapshot arrays follow.
STEPPERS_ARG = 26

# The step control holds the error of the radius a per step below A_TOL_FACTOR tol min(a, |a0 - a_eq|)
# (steppers.error_norm); the same scale says when a is at a_eq "to the solver's tolerance".
A_TOL_FACTOR = 0.1


@njit(cache=True, error_model="numpy")
def _vertex(t0, t1, t2, y0, y1, y2):
    """Vertex (t, y) of the parabola through three points; (nan, nan) if not a proper maximum."""
    d01 = (y1 - y0) / (t1 - t0)
    d12 = (y2 - y1) / (t2 - t1)
    c2 = (d12 - d01) / (t2 - t0)
    if not (c2 < 0.0):
        return math.nan, math.nan
    c1 = d01 - c2 * (t0 + t1)
    tv = -c1 / (2.0 * c2)
    if not (t0 <= tv <= t2):
        return math.nan, math.nan
    yv = y1 + d01 * (tv - t1) + c2 * (tv - t0) * (tv - t1)
    return tv, yv


@njit(cache=True, error_model="numpy")
def _stress_at(a, capped, surf, mu_star, fd_star, work, w, alpha, chi, beta, tmp):
    """(max_r s_t including the surface, its radius, at-surface flag, s_t at the surface, J_s, mu_s)
    of the state that the last rhs call described (work/surf)."""
    Js, mu_s = surface_state(a, capped, surf[2], mu_star, fd_star, work, w, alpha, chi, beta, tmp)
    st_surf = (a * a - 1.0) / Js
    st_cell, ic = max_cell_stress(work)
    if st_cell > st_surf:
        return st_cell, work[1, ic], 0.0, st_surf, st_cell, Js, mu_s
    return st_surf, a, 1.0, st_surf, st_cell, Js, mu_s


@njit(cache=True, error_model="numpy")
def _observe(t, v, f, a, capped, event, surf, mu_star, fd_star, work, w, alpha, chi, beta, tmp, obs, trace):
    """Update running observables at an accepted state (work/surf from rhs at this state)."""
    n = v.shape[0]
    m, r, at_surface, st_surf, st_cell, Js, mu_s = _stress_at(a, capped, surf, mu_star, fd_star, work,
                                                              w, alpha, chi, beta, tmp)
    fd = -f[n - 1] / (a * a)
    if st_surf > obs[O_MAX_SURF]:
        obs[O_MAX_SURF] = st_surf
    if st_cell > obs[O_MAX_CELLS]:
        obs[O_MAX_CELLS] = st_cell
    if m > obs[O_MAX_ST]:
        obs[O_MAX_ST] = m
        obs[O_T_MAX] = t
        obs[O_R_MAX] = r
        obs[O_MAX_AT_SURFACE] = at_surface
    if fd > obs[O_FD_MAX]:
        obs[O_FD_MAX] = fd
    J = work[0]
    for i in range(n):
        if J[i] < obs[O_MIN_J]:
            obs[O_MIN_J] = J[i]
    k = int(obs[O_NTRACE])
    if k < trace.shape[0]:
        trace[k, T_T] = t
        trace[k, T_A] = a
        trace[k, T_FD] = fd
        trace[k, T_PHI_S] = 1.0 - 1.0 / Js
        trace[k, T_MAX_ST] = m
        trace[k, T_MU_S] = mu_s
        trace[k, T_CAPPED] = capped
        obs[O_NTRACE] = k + 1
    return m


@njit(cache=True, error_model="numpy")
def _sample(t_from, v_from, f_from, hz, method, mode, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, tol,
            work, surf, surf_guess, vec, tmp, obs, steppers):
    """Integrate one step of length hz from a stored accepted state and fold the stress there into
    the running maximum.  Returns the sampled max_r s_t (nan if the step failed) and rhs calls."""
    lo = vec[7]
    di = vec[8]
    up = vec[9]
    surf[2] = surf_guess
    if rhs_mode(v_from, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf, vec[17]) != 0:
        return math.nan, 1
    st = analytic_jacobian(v_from, f_from, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf,
                           lo, di, up)
    if st != 0:
        return math.nan, 1
    st, err, nc = _trial(method, mode, hz, v_from, f_from, lo, di, up, dvref, Rc, w, alpha, chi, beta,
                         mu_star, fd_star, tol, work, surf, surf_guess, vec, vec[18], vec[19], steppers)
    if st != 0 or not (err <= 1.0):
        return math.nan, 1 + nc
    a = surf[3]
    m, r, at_surface, st_surf, st_cell, Js, mu_s = _stress_at(a, float(mode), surf, mu_star, fd_star, work,
                                                              w, alpha, chi, beta, tmp)
    if m > obs[O_MAX_ST]:
        obs[O_MAX_ST] = m
        obs[O_T_MAX] = t_from + hz
        obs[O_R_MAX] = r
        obs[O_MAX_AT_SURFACE] = at_surface
    if st_surf > obs[O_MAX_SURF]:
        obs[O_MAX_SURF] = st_surf
    if st_cell > obs[O_MAX_CELLS]:
        obs[O_MAX_CELLS] = st_cell
    obs[O_ZOOMS] += 1.0
    return m, 1 + nc


@njit(cache=True, error_model="numpy")
def _snapshot(t, t_new, v, vnew, f, fnew, snap_t, snap_v, k):
    """Dense output for the requested field times in (t, t_new]: per face, the cubic Hermite of v
    from the values and right-hand sides at both ends of the accepted step (as a(t) is
    interpolated), slopes limited to a monotone interpolant (observe.monotone_slopes: why).
    The step sequence is the one a run without snapshots takes, bit for bit.  Returns the next k."""
    while k < snap_t.shape[0] and snap_t[k] <= t_new:
        for i in range(v.shape[0]):
            d0, d1 = monotone_slopes(t, t_new, v[i], vnew[i], f[i], fnew[i])
            snap_v[k, i] = hermite(t, t_new, v[i], vnew[i], d0, d1, snap_t[k])
        k += 1
    return k


# The stop rule of peak-only drying scenes (solve_scene with peak_drop > 0).  Not a theorem: a
# rule checked on every scene of tests/kernels/test_peak_stop.py (F_d* 1e2..1e7 and free drying,
# beta 1..2.5, chi 0/0.4, w 5e-5..5e-4, mu* -5e3/-2e4, several grids and tolerances), where the
# stopped run's max_s_theta and t_crossover equal the full run's bit for bit.
PEAK_FD_MARGIN = 0.1  # the outflow must be this far below the limit (no re-engagement in sight)


@njit(cache=True, error_model="numpy")
def _peak_final(mode, obs, fd, fd_star, m_cur, m_prev, peak_drop):
    """Drying: the first release has happened (or the limit never bound), the outflow is well
    below the limit, and max_r s_t is falling and peak_drop below its running maximum."""
    if mode != FREE:
        return False
    if obs[O_CAPPED] > 0.5 and not (obs[O_T_CROSS] == obs[O_T_CROSS]):
        return False
    if not (fd <= (1.0 - PEAK_FD_MARGIN) * fd_star):
        return False
    return m_cur <= m_prev and m_cur <= (1.0 - peak_drop) * obs[O_MAX_ST]


@njit(cache=True, error_model="numpy")
def _settled(v, dvref, a, a0, a_eq, settle):
    """|a - a_eq| and max |J - J_eq| within settle of their initial distances."""
    if abs(a - a_eq) > settle * abs(a0 - a_eq):
        return False
    Jeq = a_eq * a_eq * a_eq
    J0 = a0 * a0 * a0
    lim = settle * abs(J0 - Jeq)
    vlo = 0.0
    for i in range(v.shape[0]):
        J = (v[i] - vlo) / dvref[i]
        if abs(J - Jeq) > lim:
            return False
        vlo = v[i]
    return True


@njit(cache=True, error_model="numpy")
def _trial(method, mode, h, v, f0, lo, di, up, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, tol,
           work, surf, surf_guess, vec, vnew, fnew, steppers):
    # (rho, for RKC2, is recomputed from lo/di/up here: the Gershgorin bound, 20 % margin)
    """One trial step of length h in a fixed surface mode; on success fnew = rhs(vnew) and
    work/surf describe vnew.  Returns (status, error norm, rhs calls); error inf on failure."""
    k1 = vec[1]
    k2 = vec[2]
    y2 = vec[3]
    errv = vec[6]
    mlo = vec[10]
    mdi = vec[11]
    mup = vec[12]
    c = vec[13]
    d = vec[14]
    surf[2] = surf_guess
    if steppers is None:
        # ROS34PW2 only: with steppers = None (a type, so numba prunes the other branch when it
        # compiles) the other steppers are not compiled at all, ~7 s of a cold start
        st = ros34pw2_step(v, f0, h, lo, di, up, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work,
                           surf, mlo, mdi, mup, c, d, k1, k2, vec[20], vec[21], y2, vec[22], vnew, errv)
    elif method == M_ROS34:
        st = ros34pw2_step(v, f0, h, lo, di, up, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work,
                           surf, mlo, mdi, mup, c, d, k1, k2, vec[20], vec[21], y2, vec[22], vnew, errv)
    elif method == M_RKC2:
        rho = 1.2 * gershgorin_radius(lo, di, up)
        ns = rkc2_stages(h, rho, RKC_S_MAX)
        st = rkc2_step(v, f0, h, ns, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf,
                       k1, k2, y2, vnew, fnew, errv)
        if st != 0:
            return S_DOMAIN, math.inf, ns
        err = error_norm(errv, vnew, dvref, tol, surf[7], surf[6])
        return 0, err, ns
    elif method == M_ROS2:
        st = ros2_step(v, f0, h, lo, di, up, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work,
                       surf, mlo, mdi, mup, c, d, k1, k2, y2, vnew, errv)
    else:
        st = heun_step(v, f0, h, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf,
                       y2, k2, vnew, errv)
    if st == S_LINEAR:
        return S_LINEAR, math.inf, 1
    if st != 0:
        return S_DOMAIN, math.inf, 1
    err = error_norm(errv, vnew, dvref, tol, surf[7], surf[6])
    if not (err <= 1.0):
        return 0, err, 1
    surf[2] = surf_guess
    if rhs_mode(vnew, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf, fnew) != 0:
        return S_DOMAIN, math.inf, 2
    return 0, err, 2


@njit(cache=True, error_model="numpy")
def solve_scene(method, v, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, a0, a_eq,
                tol, h0, t_max, max_steps, settle, times, a_at, trace, obs, work, vec, surf, tmp,
                peak_drop=0.0, steppers=1, snap_t=None, snap_v=None):
    """Integrate one scene from the state v (overwritten with the final state) until it settles.

    The surface is in one of two modes, FREE (mu_star) or CAPPED (outflow a^2 F_d*), each with a
    smooth right-hand side; a switch is an event located by regula falsi on the step length
    (c = F_free - F_d* crossing zero), and t_crossover is the last CAPPED -> FREE event.
    times (sorted) -> a_at (a_eq for times after t_final of a settled run); trace (rows, 7) filled
    while rows last; obs (NOBS,) observables.
    work (8, N), vec (NVEC, N), surf (8,), tmp (2,) are scratch.  Returns a status code.
    peak_drop > 0 (drying only): stop as soon as the stress peak and t_crossover are final by the
    rule of _peak_final (obs[O_STOP] = 1); the time-course observables are then incomplete.
    steppers: any int (default) compiles every stepper and uses ``method``; None compiles the
    default ROS34PW2 only (a cold start ~7 s shorter) and refuses any other method (S_METHOD).
    snap_t (sorted), snap_v (len(snap_t), N): the state v at those times (dense output, _snapshot),
    the final state after t_final, NaN rows after a peak stop; None (default) compiles none of it.
    """
    if steppers is None and method != M_ROS34:
        return S_METHOD
    n = v.shape[0]
    f0 = vec[0]
    vnew = vec[4]
    fnew = vec[5]
    lo = vec[7]
    di = vec[8]
    up = vec[9]
    fp = vec[17]
    vbest = vec[18]
    fbest = vec[19]

    for i in range(NOBS):
        obs[i] = 0.0
    obs[O_MAX_ST] = -math.inf
    obs[O_MAX_SURF] = -math.inf
    obs[O_MAX_CELLS] = -math.inf
    obs[O_FD_MAX] = -math.inf
    obs[O_MIN_J] = math.inf
    obs[O_T_CROSS] = math.nan
    obs[O_T_CROSS_LAST] = math.nan
    obs[O_T50] = math.nan
    obs[O_T90] = math.nan
    obs[O_T99] = math.nan
    fracs = (0.5, 0.9, 0.99)
    nfr = 0  # fractions found so far
    it_times = 0
    while it_times < times.shape[0] and times[it_times] <= 0.0:
        a_at[it_times] = a0
        it_times += 1
    t_need = times[times.shape[0] - 1] if times.shape[0] > 0 else 0.0
    it_snap = 0
    if snap_t is not None:
        snap_v[:, :] = math.nan
        while it_snap < snap_t.shape[0] and snap_t[it_snap] <= 0.0:
            snap_v[it_snap, :] = v
            it_snap += 1
        if snap_t.shape[0] > 0:
            t_need = max(t_need, snap_t[snap_t.shape[0] - 1])
    # Requested times after the gel has settled are not integrated to.  Until issue #9 the run went
    # on to t_need: the state stayed at a_eq to round-off (|a - a_eq| ~ 2e-16: the uniform state
    # is an exact fixed point and the steps are L-stable), but the error estimate there is ~0, so
    # the steps grew 4x each up to ~t_need, and a(t) was the Hermite cubic across such a step,
    # whose end slopes are round-off of the rhs (|da/dt| ~ 1e-8 on 48 cells, growing with N) times
    # h ~ 1e5: a(3e5) off by 0.9 % at rtol 1e-3 (192 cells), 22 % at 1e-6 (1536 cells).  The error
    # norm's scales and the fixed point were fine; the interpolation across a huge step was not.
    # Now: settled (as without times) and |a - a_eq| within the step control's tolerance on a
    # (A_TOL_FACTOR tol min(a, da), steppers.error_norm), the run stops and later times get a_eq:
    # a approaches a_eq monotonically, so |a(t) - a_eq| <= |a(t_final) - a_eq| for t > t_final
    # (sweep.scene reports that bound in a_at_err).  Stopping rather than integrating on: a time
    # past t_max (1e6) is answered too, and it costs nothing.  Without times (t_need = 0) nothing
    # changes; with times the run ends where it would without, or a few steps later (free drying:
    # 3 more, to reach the tolerance on a; the settling criterion alone, 1e-5 of |a0 - a_eq| = 4.9e-5
    # in free drying, would be 46x rtol a_eq at rtol 1e-6).
    a_done = A_TOL_FACTOR * tol * min(a_eq, abs(a0 - a_eq))
    # a(t) lies between a0 and a_eq (a monotone approach); the accepted states can pass a_eq by a
    # fraction of the tolerance once the L-stable steps span relaxation times (ROS34PW2's stability
    # function is negative at large h lambda, so a - a_eq alternates sign: swelling, 96 cells,
    # +9.7e-7 at tol 2.5e-4, none at 1e-6), and a_at is clipped to that interval, which only moves
    # it toward the solution.  The accepted states themselves (trace, t50..t99) are not clipped.
    a_lo = min(a0, a_eq)
    a_hi = max(a0, a_eq)
    # The release (CAPPED -> FREE at c = F_free - F_d* = 0) is located exactly; re-engaging the limit
    # needs c > tol F_d*: F_free carries the integration error and on fine grids grazes F_d* right
    # after release, and without this margin the mode chatters (seen at F_d* = 1e5 on 400-800 cells:
    # step-size underflow at t_c).
    hyst = tol * fd_star
    surf[2] = 2.0
    surf[7] = abs(a0 * a0 * a0 - a_eq * a_eq * a_eq)  # scales of the scene's change for error_norm
    surf[6] = abs(a0 - a_eq)
    nrhs = 1
    if rhs_mode(v, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, FREE, work, surf, f0) != 0:
        return S_DOMAIN
    mode = FREE
    if surf[0] > fd_star:
        mode = CAPPED
        obs[O_CAPPED] = 1.0
        nrhs += 1
        rhs_mode(v, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf, f0)
    t = 0.0
    a = surf[3]
    c_old = surf[0] - fd_star
    m_cur = _observe(t, v, f0, a, float(mode), 1.0, surf, mu_star, fd_star, work, w, alpha, chi, beta, tmp,
                     obs, trace)
    # the last two accepted states (A older, B newer) for zooming in on a maximum between steps
    vA = vec[23]
    fA = vec[24]
    vB = vec[25]
    fB = vec[26]
    tA = 0.0
    mA = 0.0
    evA = 1.0
    tB = t
    mB = m_cur
    evB = 1.0
    nhist = 1
    for i in range(n):
        vB[i] = v[i]
        fB[i] = f0[i]
    obs[O_FD0] = -f0[n - 1] / (a * a)
    h = h0
    steps = 0
    rejects = 0
    njac = 0
    status = S_OK
    surf_guess = surf[2]
    expo = 1.0 / 3.0 if (method == M_ROS34 or method == M_RKC2) else 0.5  # 1/(estimate order + 1)
    err_prev = 1.0
    stale = False  # True when work/surf no longer describe (v, mode)
    while True:
        if steps >= max_steps:
            status = S_MAXSTEPS
            break
        if t >= t_max:
            status = S_TMAX
            break
        if h < 1e-300 or h < 1e-14 * t:
            status = S_HMIN
            break
        # ---- Jacobian at the accepted state, fresh every step (Rosenbrock: the stage matrix;
        # explicit methods: their stability limit); analytic, from the cell states that the last
        # rhs call at v left in work (refreshed when an event search or a zoom sample ran since).
        # Reusing it for 3 steps, which the W-method property of ROS34PW2/ROS2 allows, was measured
        # with the finite-difference Jacobian and removed: ~25 % faster at F_d* = 1e6, 30-60 %
        # slower at 1e4-1e5 (more steps and rejections).
        surf[2] = surf_guess
        if stale:
            if rhs_mode(v, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf, fp) != 0:
                status = S_DOMAIN
                break
            nrhs += 1
            stale = False
        st = analytic_jacobian(v, f0, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf,
                               lo, di, up)
        surf[2] = surf_guess
        njac += 1
        if st != 0:
            status = S_DOMAIN
            break
        rejected_here = False
        while True:
            if method == M_HEUN:
                h_stab = 0.9 * 2.0 / gershgorin_radius(lo, di, up)
                if h > h_stab:
                    h = h_stab
            elif method == M_RKC2:
                h_stab = rkc2_h_max(1.2 * gershgorin_radius(lo, di, up), RKC_S_MAX)
                if h > h_stab:
                    h = h_stab
            if t + h > t_max:
                h = t_max - t
            st, err, nc = _trial(method, mode, h, v, f0, lo, di, up, dvref, Rc, w, alpha, chi, beta, mu_star,
                                 fd_star, tol, work, surf, surf_guess, vec, vnew, fnew, steppers)
            nrhs += nc
            if st == S_LINEAR or (err <= 1.0) or h < 1e-300 or h < 1e-14 * t:
                break
            rejects += 1
            rejected_here = True
            if err == math.inf:
                obs[O_REJ_DOMAIN] += 1.0
            h *= 0.25 if err == math.inf else max(0.2, 0.9 * err ** -expo)
        if st == S_LINEAR:
            status = S_LINEAR
            break
        if not (err <= 1.0):
            status = S_HMIN
            break
        h_used = h
        c_new = surf[0] - fd_star
        # ---- event: the surface mode switches inside this step
        new_mode = mode
        event = 0.0
        if mode == CAPPED and c_new < 0.0:
            new_mode = FREE
        elif mode == FREE and c_new > hyst:
            new_mode = CAPPED
        if new_mode == FREE and mode == CAPPED:
            # the release defines t_crossover: land a step on it
            hlo = 0.0
            hhi = h
            clo = c_old
            chi_ = c_new
            side = 0
            stale = True
            for _ in range(40):
                if abs(c_new) <= 1e-10 * fd_star or (hhi - hlo) <= 1e-10 * h or clo <= 0.0:
                    break
                he = (hlo * chi_ - hhi * clo) / (chi_ - clo)
                st, e2, nc = _trial(method, mode, he, v, f0, lo, di, up, dvref, Rc, w, alpha, chi, beta,
                                    mu_star, fd_star, tol, work, surf, surf_guess, vec, vbest, fbest, steppers)
                nrhs += nc
                if st != 0 or not (e2 <= 1.0):
                    st = 0  # keep the best bracketing step found so far
                    break
                ce = surf[0] - fd_star
                h_used = he
                for i in range(n):
                    vnew[i] = vbest[i]
                    fnew[i] = fbest[i]
                c_new = ce
                if (ce > 0.0) == (c_old > 0.0):
                    hlo = he
                    clo = ce
                    if side == 1:
                        chi_ *= 0.5
                    side = 1
                else:
                    hhi = he
                    chi_ = ce
                    if side == -1:
                        clo *= 0.5
                    side = -1
        if new_mode != mode:
            # a re-engagement of the limit switches at the end of the step (first order in time;
            # the overshoot of F_free is within the tolerance)
            mode = new_mode
            event = 1.0
            obs[O_EVENTS] += 1.0
            surf[2] = surf_guess
            rhs_mode(vnew, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf, fnew)
            nrhs += 1
            stale = False
            if mode == FREE:
                # t_crossover is the FIRST release: the change from transport-away-limited to
                # transport-within-limited drying.  Converged runs never re-engage (recaps = 0 in
                # every test and benchmark scene at default settings); loose-tolerance runs can,
                # on integration noise, and a 'last release' would then land arbitrarily late.
                if obs[O_T_CROSS] != obs[O_T_CROSS]:
                    obs[O_T_CROSS] = t + h_used
                obs[O_T_CROSS_LAST] = t + h_used
            else:
                obs[O_CAPPED] = 1.0
                if obs[O_T_CROSS] == obs[O_T_CROSS]:
                    obs[O_RECAPS] += 1.0
        # ---- accept
        a_new = surf[3]
        t_new = t + h_used
        # slopes limited to a monotone interpolant of the step (observe.monotone_slopes: why), for
        # a_at and the crossings t50..t99 alike (unchanged, bit for bit, where already monotone)
        da_old, da_new = monotone_slopes(t, t_new, a, a_new, f0[n - 1] / (a * a), fnew[n - 1] / (a_new * a_new))
        if snap_t is not None:
            it_snap = _snapshot(t, t_new, v, vnew, f0, fnew, snap_t, snap_v, it_snap)
        while it_times < times.shape[0] and times[it_times] <= t_new:
            a_at[it_times] = min(a_hi, max(a_lo, hermite(t, t_new, a, a_new, da_old, da_new, times[it_times])))
            it_times += 1
        while nfr < 3:
            target = a0 + fracs[nfr] * (a_eq - a0)
            if (a_new - target) * (a_eq - a0) >= 0.0:
                obs[O_T50 + nfr] = hermite_crossing(t, t_new, a, a_new, da_old, da_new, target)
                nfr += 1
            else:
                break
        for i in range(n):
            v[i] = vnew[i]
            f0[i] = fnew[i]
        t = t_new
        a = a_new
        c_old = c_new
        surf_guess = surf[2]
        steps += 1
        m_cur = _observe(t, v, f0, a, float(mode), event, surf, mu_star, fd_star, work, w, alpha, chi, beta,
                         tmp, obs, trace)
        # ---- a maximum of max_r s_t between accepted states: sample at the vertex of the parabola
        # through the last three (twice), integrating from the stored state just before it.  The
        # samples are true states of the scheme, so this can only raise the maximum toward the peak.
        if (nhist >= 2 and evB < 0.5 and event < 0.5 and mB >= mA and mB >= m_cur
                and mB >= (1.0 - 10.0 * tol) * obs[O_MAX_ST]):
            t0 = tA
            m0 = mA
            t1 = tB
            m1 = mB
            t2 = t
            m2 = m_cur
            for _ in range(2):
                tv, yv = _vertex(t0, t1, t2, m0, m1, m2)
                if not (tv > tA and tv < t) or tv == tB:
                    break
                stale = True
                if tv < tB:
                    mz, nc = _sample(tA, vA, fA, tv - tA, method, mode, dvref, Rc, w, alpha, chi, beta,
                                     mu_star, fd_star, tol, work, surf, surf_guess, vec, tmp, obs, steppers)
                else:
                    mz, nc = _sample(tB, vB, fB, tv - tB, method, mode, dvref, Rc, w, alpha, chi, beta,
                                     mu_star, fd_star, tol, work, surf, surf_guess, vec, tmp, obs, steppers)
                nrhs += nc
                if not (mz == mz):
                    break
                # keep the best sample and its two neighbours in time
                if tv < t1:
                    if mz >= m1:
                        t2 = t1
                        m2 = m1
                        t1 = tv
                        m1 = mz
                    else:
                        t0 = tv
                        m0 = mz
                else:
                    if mz >= m1:
                        t0 = t1
                        m0 = m1
                        t1 = tv
                        m1 = mz
                    else:
                        t2 = tv
                        m2 = mz
        for i in range(n):
            vA[i] = vB[i]
            fA[i] = fB[i]
            vB[i] = v[i]
            fB[i] = f0[i]
        tA = tB
        mA = mB
        evA = evB
        tB = t
        mB = m_cur
        evB = event
        nhist += 1
        surf[2] = surf_guess
        if mode == FREE and nfr == 3 and _settled(v, dvref, a, a0, a_eq, settle) and (
                t >= t_need or abs(a - a_eq) <= a_done):
            break
        if peak_drop > 0.0 and a_eq < a0 and t >= t_need and _peak_final(
                mode, obs, -f0[n - 1] / (a * a), fd_star, m_cur, mA, peak_drop):
            obs[O_STOP] = 1.0
            break
        # elementary controller with PI memory (Gustafsson): growth damped by the previous error,
        # and no growth right after a rejection
        fac = 4.0 if err == 0.0 else 0.9 * err ** (-0.7 * expo) * (err_prev / err) ** (0.4 * expo)
        fac = min(4.0, max(0.2, fac))
        if rejected_here and fac > 1.0:
            fac = 1.0
        err_prev = max(err, 1e-4)
        h = h_used * fac if h_used < h else h * fac
    if status == S_OK and obs[O_STOP] < 0.5:
        while it_times < times.shape[0]:
            a_at[it_times] = a_eq  # after t_final: settled (see a_done above)
            it_times += 1
        if snap_t is not None:
            while it_snap < snap_t.shape[0]:
                snap_v[it_snap, :] = v  # after t_final: the settled final state
                it_snap += 1
    obs[O_A_FINAL] = a
    obs[O_T_FINAL] = t
    obs[O_STEPS] = steps
    obs[O_RHS] = nrhs
    obs[O_REJECT] = rejects
    obs[O_JACS] = njac
    return status
