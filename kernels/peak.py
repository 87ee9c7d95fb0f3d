"""The stress maximum of kernels.solve: max_r s_theta observed at every accepted state and, near a
maximum between accepted states, sampled at the vertex of the parabola through the last three
("zoom"); the stop rule of peak-only drying runs.
"""

import math

from numba import njit

from .fv import FREE, rhs_mode
from .jacobian import analytic_jacobian
from .observe import max_cell_stress, surface_state
from .state import Surf, Trace, Vec, Work
from .stepcontrol import trial

# Peak sampling: within ZOOM_WINDOW tol of the running maximum, ZOOM_PASSES vertex samples.
ZOOM_WINDOW = 10.0
ZOOM_PASSES = 2

# The stop rule of peak-only drying scenes (solve_scene with peak_drop > 0).  Not a theorem: a
# rule checked on every scene of tests/kernels/test_peak_stop.py (F_d* 1e2..1e7 and free drying,
# beta 1..2.5, chi 0/0.4, w 5e-5..5e-4, mu* -5e3/-2e4, several grids and tolerances), where the
# stopped run's max_s_theta and t_crossover equal the full run's bit for bit.
PEAK_FD_MARGIN = 0.1  # the outflow must be this far below the limit (no re-engagement in sight)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def vertex(t0, t1, t2, y0, y1, y2):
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


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def stress_at(rn, a, capped):
    """(max_r s_t including the surface, its radius, at-surface flag, s_t at the surface, J_s, mu_s)
    of the state that the last rhs call described (work/surf)."""
    work = rn.sc.work
    surf = rn.sc.surf
    Js, mu_s = surface_state(a, capped, surf[Surf.JS], rn.pb.amb, work, rn.pb.mat, rn.sc.tmp)
    st_surf = (a * a - 1.0) / Js
    st_cell, ic = max_cell_stress(work)
    if st_cell > st_surf:
        return st_cell, work[Work.RC, ic], 0.0, st_surf, st_cell, Js, mu_s
    return st_surf, a, 1.0, st_surf, st_cell, Js, mu_s


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def fold_stress(o, t, m, r, at_surface, st_surf, st_cell):
    """Fold the stresses of one state at time t into the running maxima."""
    if st_surf > o.max_s_theta_surface:
        o.max_s_theta_surface = st_surf
    if st_cell > o.max_s_theta_cells:
        o.max_s_theta_cells = st_cell
    if m > o.max_s_theta:
        o.max_s_theta = m
        o.t_max_s_theta = t
        o.r_max_s_theta = r
        o.max_at_surface = at_surface


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def observe_accepted(rn, t, v, f, a, capped, trace):
    """Update the running observables at an accepted state (work/surf from rhs at this state).
    Returns max_r s_t there."""
    n = v.shape[0]
    o = rn.o
    m, r, at_surface, st_surf, st_cell, Js, mu_s = stress_at(rn, a, capped)
    fd = -f[n - 1] / (a * a)
    fold_stress(o, t, m, r, at_surface, st_surf, st_cell)
    if fd > o.fd_max:
        o.fd_max = fd
    J = rn.sc.work[Work.J]
    for i in range(n):
        if J[i] < o.min_J:
            o.min_J = J[i]
    k = int(o.trace_rows)
    if k < trace.shape[0]:
        trace[k, Trace.T] = t
        trace[k, Trace.A] = a
        trace[k, Trace.FD] = fd
        trace[k, Trace.PHI_S] = 1.0 - 1.0 / Js
        trace[k, Trace.MAX_ST] = m
        trace[k, Trace.MU_S] = mu_s
        trace[k, Trace.CAPPED] = capped
        o.trace_rows = k + 1
    return m


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def sample(rn, t_from, v_from, f_from, hz, mode, surf_guess):
    """Integrate one step of length hz from a stored accepted state and fold the stress there into
    the running maximum.  Returns the sampled max_r s_t (nan if the step failed) and rhs calls."""
    sc = rn.sc
    surf = sc.surf
    surf[Surf.JS] = surf_guess
    if rhs_mode(v_from, rn.pb, mode, sc.work, surf, sc.vec[Vec.FP]) != 0:
        return math.nan, 1
    if analytic_jacobian(v_from, rn.pb, mode, sc.work, surf, rn.jac) != 0:
        return math.nan, 1
    st, err, nc = trial(rn, mode, hz, v_from, f_from, surf_guess, sc.vec[Vec.VBEST : Vec.FBEST + 1])
    if st != 0 or not (err <= 1.0):
        return math.nan, 1 + nc
    a = surf[Surf.A]
    m, r, at_surface, st_surf, st_cell, Js, mu_s = stress_at(rn, a, float(mode))
    fold_stress(rn.o, t_from + hz, m, r, at_surface, st_surf, st_cell)
    rn.o.zooms += 1.0
    return m, 1 + nc


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def zoom(rn, tA, mA, tB, mB, t, m_cur, mode, surf_guess):
    """A maximum of max_r s_t between the last three accepted states (A at tA, B at tB, both in
    the rows VA/FA, VB/FB, and the current one at t): sample at the vertex of the parabola
    through them, ZOOM_PASSES times, integrating from the stored state just before it.  The
    samples are true states of the scheme, so this can only raise the maximum toward the peak.
    Returns (rhs calls, whether a sample ran: work and surf then describe it, not the current
    state)."""
    vec = rn.sc.vec
    nrhs = 0
    sampled = False
    t0 = tA
    m0 = mA
    t1 = tB
    m1 = mB
    t2 = t
    m2 = m_cur
    for _ in range(ZOOM_PASSES):
        tv, yv = vertex(t0, t1, t2, m0, m1, m2)
        if not (tv > tA and tv < t) or tv == tB:
            break
        sampled = True
        if tv < tB:
            mz, nc = sample(rn, tA, vec[Vec.VA], vec[Vec.FA], tv - tA, mode, surf_guess)
        else:
            mz, nc = sample(rn, tB, vec[Vec.VB], vec[Vec.FB], tv - tB, mode, surf_guess)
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
    return nrhs, sampled


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def peak_final(mode, o, fd, fd_star, m_cur, m_prev, peak_drop):
    """Drying: the first release has happened (or the limit never bound), the outflow is well
    below the limit, and max_r s_t is falling and peak_drop below its running maximum."""
    if mode != FREE:
        return False
    if o.ever_capped > 0.5 and not (o.t_crossover == o.t_crossover):
        return False
    if not (fd <= (1.0 - PEAK_FD_MARGIN) * fd_star):
        return False
    return m_cur <= m_prev and m_cur <= (1.0 - peak_drop) * o.max_s_theta
