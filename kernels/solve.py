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
from .jacobian import fd_jacobian
from .observe import hermite, hermite_crossing, max_cell_stress, surface_state
from .steppers import error_norm, heun_step, ros2_step
from .tridiag import gershgorin_radius

# methods
M_ROS2 = 0
M_HEUN = 1

# status codes
S_OK = 0
S_DOMAIN = 1      # a state left the model's domain (J <= 1) and no smaller step helped
S_MAXSTEPS = 2
S_TMAX = 3        # did not settle before t_max
S_HMIN = 4        # step size underflow
S_LINEAR = 5

# observable slots in obs
O_A_FINAL, O_T_FINAL, O_MAX_ST, O_T_MAX, O_R_MAX, O_T_CROSS, O_T50, O_T90, O_T99 = 0, 1, 2, 3, 4, 5, 6, 7, 8
O_STEPS, O_RHS, O_REJECT, O_CAPPED, O_MAX_SURF, O_MAX_CELLS, O_JACS, O_FD0, O_FD_MAX, O_NTRACE = (
    9, 10, 11, 12, 13, 14, 15, 16, 17, 18)
O_MAX_AT_SURFACE = 19
O_EVENTS = 20
O_MIN_J = 21      # smallest cell J over every accepted state (must stay > 1)
NOBS = 24

# trace columns
T_T, T_A, T_FD, T_PHI_S, T_MAX_ST, T_MU_S, T_CAPPED = 0, 1, 2, 3, 4, 5, 6
NTRACE_COLS = 7

NVEC = 20


@njit(cache=True, error_model="numpy")
def _observe(t, v, f, a, capped, surf, mu_star, fd_star, work, w, alpha, chi, beta, tmp, obs, trace):
    """Update running observables at an accepted state (work/surf from rhs at this state)."""
    n = v.shape[0]
    Js, mu_s = surface_state(a, capped, surf[2], mu_star, fd_star, work, w, alpha, chi, beta, tmp)
    st_surf = (a * a - 1.0) / Js
    st_cell, ic = max_cell_stress(work)
    fd = -f[n - 1] / (a * a)
    if st_surf > obs[O_MAX_SURF]:
        obs[O_MAX_SURF] = st_surf
    if st_cell > obs[O_MAX_CELLS]:
        obs[O_MAX_CELLS] = st_cell
    m = st_surf
    r = a
    at_surface = 1.0
    if st_cell > st_surf:
        m = st_cell
        r = work[1, ic]
        at_surface = 0.0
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
           work, surf, surf_guess, vec, vnew, fnew):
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
    if method == M_ROS2:
        st = ros2_step(v, f0, h, lo, di, up, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work,
                       surf, mlo, mdi, mup, c, d, k1, k2, y2, vnew, errv)
    else:
        st = heun_step(v, f0, h, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf,
                       y2, k2, vnew, errv)
    if st == S_LINEAR:
        return S_LINEAR, math.inf, 1
    if st != 0:
        return S_DOMAIN, math.inf, 1
    err = error_norm(errv, vnew, dvref, tol)
    if not (err <= 1.0):
        return 0, err, 1
    surf[2] = surf_guess
    if rhs_mode(vnew, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf, fnew) != 0:
        return S_DOMAIN, math.inf, 2
    return 0, err, 2


@njit(cache=True, error_model="numpy")
def solve_scene(method, v, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, a0, a_eq,
                tol, h0, t_max, max_steps, settle, times, a_at, trace, obs, work, vec, surf, tmp):
    """Integrate one scene from the state v (overwritten with the final state) until it settles.

    The surface is in one of two modes, FREE (mu_star) or CAPPED (outflow a^2 F_d*), each with a
    smooth right-hand side; a switch is an event located by regula falsi on the step length
    (c = F_free - F_d* crossing zero), and t_crossover is the last CAPPED -> FREE event.
    times (sorted) -> a_at; trace (rows, 7) filled while rows last; obs (NOBS,) observables.
    work (8, N), vec (NVEC, N), surf (8,), tmp (2,) are scratch.  Returns a status code.
    """
    n = v.shape[0]
    f0 = vec[0]
    vnew = vec[4]
    fnew = vec[5]
    lo = vec[7]
    di = vec[8]
    up = vec[9]
    delta = vec[15]
    vp = vec[16]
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
    # A switch needs |c| = |F_free - F_d*| beyond tol F_d*: F_free carries the integration error, and
    # on fine grids it grazes F_d* right after release; without this margin the mode chatters (seen
    # at F_d* = 1e5 on 400-800 cells: step-size underflow at t_c).
    hyst = tol * fd_star
    surf[2] = 2.0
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
    _observe(t, v, f0, a, float(mode), surf, mu_star, fd_star, work, w, alpha, chi, beta, tmp, obs, trace)
    obs[O_FD0] = -f0[n - 1] / (a * a)
    h = h0
    steps = 0
    rejects = 0
    njac = 0
    status = S_OK
    surf_guess = surf[2]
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
        # ---- Jacobian at the accepted state (ROS2 every step; Heun for its stability limit)
        surf[2] = surf_guess
        st = fd_jacobian(v, f0, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf,
                         delta, vp, fp, lo, di, up)
        nrhs += 3
        njac += 1
        if st != 0:
            status = S_DOMAIN
            break
        while True:
            if method == M_HEUN:
                h_stab = 0.9 * 2.0 / gershgorin_radius(lo, di, up)
                if h > h_stab:
                    h = h_stab
            if t + h > t_max:
                h = t_max - t
            st, err, nc = _trial(method, mode, h, v, f0, lo, di, up, dvref, Rc, w, alpha, chi, beta, mu_star,
                                 fd_star, tol, work, surf, surf_guess, vec, vnew, fnew)
            nrhs += nc
            if st == S_LINEAR or (err <= 1.0) or h < 1e-300 or h < 1e-14 * t:
                break
            rejects += 1
            h *= 0.25 if err == math.inf else max(0.2, 0.9 / math.sqrt(err))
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
        if mode == CAPPED and c_new < -hyst:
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
            for _ in range(40):
                if abs(c_new) <= 1e-10 * fd_star or (hhi - hlo) <= 1e-10 * h or clo <= 0.0:
                    break
                he = (hlo * chi_ - hhi * clo) / (chi_ - clo)
                st, e2, nc = _trial(method, mode, he, v, f0, lo, di, up, dvref, Rc, w, alpha, chi, beta,
                                    mu_star, fd_star, tol, work, surf, surf_guess, vec, vbest, fbest)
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
            obs[O_EVENTS] += 1.0
            surf[2] = surf_guess
            rhs_mode(vnew, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf, fnew)
            nrhs += 1
            if mode == FREE:
                obs[O_T_CROSS] = t + h_used
            else:
                obs[O_CAPPED] = 1.0
        # ---- accept
        a_new = surf[3]
        t_new = t + h_used
        da_old = f0[n - 1] / (a * a)
        da_new = fnew[n - 1] / (a_new * a_new)
        while it_times < times.shape[0] and times[it_times] <= t_new:
            a_at[it_times] = hermite(t, t_new, a, a_new, da_old, da_new, times[it_times])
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
        _observe(t, v, f0, a, float(mode), surf, mu_star, fd_star, work, w, alpha, chi, beta, tmp, obs, trace)
        surf[2] = surf_guess
        if mode == FREE and t >= t_need and nfr == 3 and _settled(v, dvref, a, a0, a_eq, settle):
            break
        fac = 4.0 if err == 0.0 else min(4.0, max(0.2, 0.9 / math.sqrt(err)))
        h = h_used * fac if h_used < h else h * fac
    obs[O_A_FINAL] = a
    obs[O_T_FINAL] = t
    obs[O_STEPS] = steps
    obs[O_RHS] = nrhs
    obs[O_REJECT] = rejects
    obs[O_JACS] = njac
    return status
