"""The whole time loop of one scene, compiled end to end (nopython mode).

Adaptive steps from an embedded error estimate, controlled as in SciPy's and Hairer & Wanner's
codes (named factors below); the explicit methods are also capped at their stability limit.
The surface is in one of two modes, FREE (it sees mu_star) or CAPPED (the outflow is held at
a^2 F_d*), each with a smooth right-hand side.  The release of the limit (CAPPED -> FREE, where
c = F_free - F_d* falls through 0) defines t_crossover: the step that crosses it is shortened by
Illinois regula falsi on the step length (kernels.roots) so that a step ends on it.  A maximum of
max_r s_theta between accepted states is sampled at its interpolated vertex ("zoom").
Observables go to a record (kernels.state.OBS), the status to a code of kernels/status.py; the
Python layer (``solver``) reads both back.

``solve_scene`` reads as the algorithm; its parts, one nopython function each:
  ``_attempt``         trial steps (``_trial``) from the accepted state until one is accepted,
                       shrinking h by ``reject_factor``, capped by ``_cap_step``;
  ``_locate_release``  the release event inside an accepted step;
  ``_switched``        the observers of a surface-mode switch;
  ``_report``, ``_fractions``  a(t) at the requested times and t50..t99 inside the step;
  ``_observe``, ``_zoom``      the observers of an accepted state, and the peak sampling;
  ``_peak_final``, ``settled`` the two stop rules;
  ``accept_factor``    the step size after an accepted step.
"""

import math

import numpy as np
from numba import njit

from .fv import CAPPED, FREE, rhs_mode
from .jacobian import analytic_jacobian
from .observe import hermite, hermite_crossing, max_cell_stress, monotone_slopes, reset, settled, surface_state
from .params import Problem, Run, Tridiag
from .rkc import S_MAX as RKC_S_MAX
from .rkc import rkc2_h_max, rkc2_stages, rkc2_step
from .roots import falsi_point, illinois_update
from .state import OBS_INIT, Surf, Trace, Vec, Work
from .status import S_DOMAIN, S_HMIN, S_LINEAR, S_MAXSTEPS, S_METHOD, S_OK, S_TMAX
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

# The release search: Illinois on the step length until |c| <= RELEASE_C_TOL F_d* or the bracket
# is below RELEASE_H_TOL h, at most RELEASE_ITERS trial steps.
RELEASE_ITERS = 40
RELEASE_C_TOL = 1e-10
RELEASE_H_TOL = 1e-10

# Peak sampling: within ZOOM_WINDOW tol of the running maximum, ZOOM_PASSES vertex samples.
ZOOM_WINDOW = 10.0
ZOOM_PASSES = 2

FRACTIONS = (0.5, 0.9, 0.99)  # of the change a0 -> a_eq: t50, t90, t99

# solve_scene's compile-time switches: each value is a type of its own, so numba compiles one
# build per value and prunes the branches the type rules out.  The cache readers (sweep.execute
# compiled_kinds) find the switches by these parameter names.
ROS34PW2_ONLY = None  # every_stepper: only ROS34PW2 is compiled; another method returns S_METHOD
EVERY_STEPPER = 1  # every_stepper: every stepper is compiled, ``method`` chooses
NO_SNAPSHOTS = None  # snaps: no dense output compiled
STEPPER_SWITCH = "every_stepper"
SNAPSHOT_SWITCH = "snaps"

# The step control holds the error of the radius a per step below A_TOL_FACTOR tol min(a, |a0 - a_eq|)
# (steppers.error_norm); the same scale says when a is at a_eq "to the solver's tolerance".
A_TOL_FACTOR = 0.1

# The stop rule of peak-only drying scenes (solve_scene with peak_drop > 0).  Not a theorem: a
# rule checked on every scene of tests/kernels/test_peak_stop.py (F_d* 1e2..1e7 and free drying,
# beta 1..2.5, chi 0/0.4, w 5e-5..5e-4, mu* -5e3/-2e4, several grids and tolerances), where the
# stopped run's max_s_theta and t_crossover equal the full run's bit for bit.
PEAK_FD_MARGIN = 0.1  # the outflow must be this far below the limit (no re-engagement in sight)


# ---------------------------------------------------------------------------------------------
# step control
# ---------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def _too_small(h, t):
    """Step-size underflow."""
    return h < H_MIN_ABS or h < H_MIN_REL * t


@njit(cache=True, error_model="numpy")
def reject_factor(err, expo):
    """The step factor after a rejected trial (error norm err > 1; inf: it left the domain)."""
    if err == math.inf:
        return DOMAIN_FACTOR
    return max(MIN_FACTOR, SAFETY * err**-expo)


@njit(cache=True, error_model="numpy")
def accept_factor(err, err_prev, expo, rejected):
    """The step factor after an accepted step (err <= 1): the PI controller, no growth right
    after a rejection (``rejected``: this step was preceded by one)."""
    fac = MAX_FACTOR if err == 0.0 else SAFETY * err ** (-PI_ALPHA * expo) * (err_prev / err) ** (PI_BETA * expo)
    fac = min(MAX_FACTOR, max(MIN_FACTOR, fac))
    if rejected and fac > 1.0:
        fac = 1.0
    return fac


@njit(cache=True, error_model="numpy")
def _cap_step(method, h, t, t_max, jac):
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


# ---------------------------------------------------------------------------------------------
# trial steps
# ---------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def _trial(rn, mode, h, v, f0, surf_guess, new, every_stepper):
    """One trial step of length h from (v, f0) in a fixed surface mode; on success new[0] is the
    state, new[1] = rhs(new[0]) and work/surf describe it.  Returns (status, error norm, rhs
    calls); error inf on failure.  every_stepper: solve_scene's compile-time switch."""
    pb = rn.pb
    sc = rn.sc
    surf = sc.surf
    vnew = new[0]
    fnew = new[1]
    tol = rn.ctl.tol
    dvref = pb.geo.dvref
    surf[Surf.JS] = surf_guess
    if every_stepper is None:
        # ROS34PW2 only: with every_stepper = None (a type, so numba prunes the other branch when
        # it compiles) the other steppers are not compiled at all
        st = ros34pw2_step(v, f0, h, mode, rn.jac, pb, sc, vnew)
    elif rn.method == M_ROS34:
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


@njit(cache=True, error_model="numpy")
def _attempt(rn, mode, h, t, expo, v, surf_guess, every_stepper):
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
        h = _cap_step(rn.method, h, t, t_max, rn.jac)
        st, err, nc = _trial(rn, mode, h, v, f0, surf_guess, new, every_stepper)
        nrhs += nc
        if st == S_LINEAR or (err <= 1.0) or _too_small(h, t):
            break
        rejects += 1
        if err == math.inf:
            rn.o.rejected_domain += 1.0
        h *= reject_factor(err, expo)
    return st, err, h, nrhs, rejects


# ---------------------------------------------------------------------------------------------
# the release event
# ---------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def _locate_release(rn, mode, h, c_old, c_new, v, surf_guess, every_stepper):
    """The release inside the accepted CAPPED step of length h from v, where c = F_free - F_d*
    falls from c_old > 0 to c_new < 0: Illinois regula falsi on the step length (kernels.roots),
    each point a trial step from v; every accepted trial replaces the rows (VNEW, FNEW).  Ends
    when |c| <= RELEASE_C_TOL F_d*, the bracket is below RELEASE_H_TOL h, or a trial fails (the
    best bracketing step found so far stands).  Returns (its step length, c there, rhs calls)."""
    n = v.shape[0]
    vec = rn.sc.vec
    surf = rn.sc.surf
    f0 = vec[Vec.F0]
    vnew = vec[Vec.VNEW]
    fnew = vec[Vec.FNEW]
    best = vec[Vec.VBEST : Vec.FBEST + 1]
    vbest = vec[Vec.VBEST]
    fbest = vec[Vec.FBEST]
    fd_star = rn.pb.amb.fd_star
    h_used = h
    nrhs = 0
    h_lo = 0.0
    h_hi = h
    c_lo = c_old
    c_hi = c_new
    side = np.int64(0)  # int64, not a literal (one specialisation of illinois_update)
    for _ in range(RELEASE_ITERS):
        if abs(c_new) <= RELEASE_C_TOL * fd_star or (h_hi - h_lo) <= RELEASE_H_TOL * h or c_lo <= 0.0:
            break
        he = falsi_point(h_lo, h_hi, c_lo, c_hi)
        st, err, nc = _trial(rn, mode, he, v, f0, surf_guess, best, every_stepper)
        nrhs += nc
        if st != 0 or not (err <= 1.0):
            break
        h_used = he
        for i in range(n):
            vnew[i] = vbest[i]
            fnew[i] = fbest[i]
        c_new = surf[Surf.F_FREE] - fd_star
        h_lo, h_hi, c_lo, c_hi, side = illinois_update(he, c_new, h_lo, h_hi, c_lo, c_hi, side)
    return h_used, c_new, nrhs


@njit(cache=True, error_model="numpy")
def _switched(o, mode, t_event, surf):
    """The observers of a switch of the surface mode to ``mode`` at t_event (surf from the rhs
    call in the new mode at the state there)."""
    o.events += 1.0
    if mode == FREE:
        # t_crossover is the FIRST release: the change from transport-away-limited to
        # transport-within-limited drying.  Converged runs never re-engage (recaps = 0 in
        # every test and benchmark scene at default settings); loose-tolerance runs can,
        # on integration noise, and a 'last release' would then land arbitrarily late.
        if o.t_crossover != o.t_crossover:
            o.t_crossover = t_event
            o.phi_s_crossover = 1.0 - 1.0 / surf[Surf.JS]  # the surface sees mu_star from here
        o.t_crossover_last = t_event
    else:
        o.ever_capped = 1.0
        if o.t_crossover == o.t_crossover:
            o.recaps += 1.0


# ---------------------------------------------------------------------------------------------
# observers
# ---------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def _report(t, t_new, a, a_new, da_old, da_new, out, it_times, a_lo, a_hi):
    """a(t) at the requested times (out.times into out.a_at) inside the accepted step [t, t_new]:
    the Hermite cubic with monotone slopes, clipped to [a_lo, a_hi].  Returns the index of the
    next requested time."""
    times = out.times
    a_at = out.a_at
    while it_times < times.shape[0] and times[it_times] <= t_new:
        a_at[it_times] = min(a_hi, max(a_lo, hermite(t, t_new, a, a_new, da_old, da_new, times[it_times])))
        it_times += 1
    return it_times


@njit(cache=True, error_model="numpy")
def _fractions(o, nfr, a0, a_eq, t, t_new, a, a_new, da_old, da_new):
    """t50, t90, t99 (FRACTIONS) that a crosses inside the accepted step, on the same cubic.
    nfr: how many were found before; returns how many are found now."""
    while nfr < 3:
        target = a0 + FRACTIONS[nfr] * (a_eq - a0)
        if (a_new - target) * (a_eq - a0) >= 0.0:
            tf = hermite_crossing(t, t_new, a, a_new, da_old, da_new, target)
            if nfr == 0:
                o.t50 = tf
            elif nfr == 1:
                o.t90 = tf
            else:
                o.t99 = tf
            nfr += 1
        else:
            break
    return nfr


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
def _stress_at(rn, a, capped):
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


@njit(cache=True, error_model="numpy")
def _fold_stress(o, t, m, r, at_surface, st_surf, st_cell):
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


@njit(cache=True, error_model="numpy")
def _observe(rn, t, v, f, a, capped, trace):
    """Update the running observables at an accepted state (work/surf from rhs at this state).
    Returns max_r s_t there."""
    n = v.shape[0]
    o = rn.o
    m, r, at_surface, st_surf, st_cell, Js, mu_s = _stress_at(rn, a, capped)
    fd = -f[n - 1] / (a * a)
    _fold_stress(o, t, m, r, at_surface, st_surf, st_cell)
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


@njit(cache=True, error_model="numpy")
def _sample(rn, t_from, v_from, f_from, hz, mode, surf_guess, every_stepper):
    """Integrate one step of length hz from a stored accepted state and fold the stress there into
    the running maximum.  Returns the sampled max_r s_t (nan if the step failed) and rhs calls."""
    sc = rn.sc
    surf = sc.surf
    surf[Surf.JS] = surf_guess
    if rhs_mode(v_from, rn.pb, mode, sc.work, surf, sc.vec[Vec.FP]) != 0:
        return math.nan, 1
    if analytic_jacobian(v_from, rn.pb, mode, sc.work, surf, rn.jac) != 0:
        return math.nan, 1
    st, err, nc = _trial(rn, mode, hz, v_from, f_from, surf_guess, sc.vec[Vec.VBEST : Vec.FBEST + 1], every_stepper)
    if st != 0 or not (err <= 1.0):
        return math.nan, 1 + nc
    a = surf[Surf.A]
    m, r, at_surface, st_surf, st_cell, Js, mu_s = _stress_at(rn, a, float(mode))
    _fold_stress(rn.o, t_from + hz, m, r, at_surface, st_surf, st_cell)
    rn.o.zooms += 1.0
    return m, 1 + nc


@njit(cache=True, error_model="numpy")
def _zoom(rn, tA, mA, tB, mB, t, m_cur, mode, surf_guess, every_stepper):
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
        tv, yv = _vertex(t0, t1, t2, m0, m1, m2)
        if not (tv > tA and tv < t) or tv == tB:
            break
        sampled = True
        if tv < tB:
            mz, nc = _sample(rn, tA, vec[Vec.VA], vec[Vec.FA], tv - tA, mode, surf_guess, every_stepper)
        else:
            mz, nc = _sample(rn, tB, vec[Vec.VB], vec[Vec.FB], tv - tB, mode, surf_guess, every_stepper)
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


@njit(cache=True, error_model="numpy")
def _snapshot(t, t_new, v, vnew, f, fnew, snaps, k):
    """Dense output for the requested field times in (t, t_new]: per cell, the cubic Hermite of its
    volume v_i - v_{i-1} from the values and right-hand sides at both ends of the accepted step,
    slopes limited to a monotone interpolant (observe.monotone_slopes), and the faces' cumulative
    volumes v_i as the running sums.  A monotone interpolant stays between its end values, so
    every cell keeps J > 1; the faces interpolated one by one did not (neighbouring faces crossed
    over the long late steps of free swelling on 384 cells: a cell of volume -0.14 at t = 3e-3).
    The step sequence is the one a run without snapshots takes, bit for bit.  snaps:
    kernels.params.Snapshots.  Returns the next k."""
    snap_t = snaps.t
    snap_v = snaps.v
    while k < snap_t.shape[0] and snap_t[k] <= t_new:
        acc = 0.0
        p0 = 0.0
        p1 = 0.0
        q0 = 0.0
        q1 = 0.0
        for i in range(v.shape[0]):
            y0 = v[i] - p0
            y1 = vnew[i] - p1
            d0, d1 = monotone_slopes(t, t_new, y0, y1, f[i] - q0, fnew[i] - q1)
            acc += hermite(t, t_new, y0, y1, d0, d1, snap_t[k])
            snap_v[k, i] = acc
            p0 = v[i]
            p1 = vnew[i]
            q0 = f[i]
            q1 = fnew[i]
        k += 1
    return k


@njit(cache=True, error_model="numpy")
def _push(vA, fA, vB, fB, v, f):
    """The two-state history moves on: A <- B <- (v, f)."""
    for i in range(v.shape[0]):
        vA[i] = vB[i]
        fA[i] = fB[i]
        vB[i] = v[i]
        fB[i] = f[i]


@njit(cache=True, error_model="numpy")
def _peak_final(mode, o, fd, fd_star, m_cur, m_prev, peak_drop):
    """Drying: the first release has happened (or the limit never bound), the outflow is well
    below the limit, and max_r s_t is falling and peak_drop below its running maximum."""
    if mode != FREE:
        return False
    if o.ever_capped > 0.5 and not (o.t_crossover == o.t_crossover):
        return False
    if not (fd <= (1.0 - PEAK_FD_MARGIN) * fd_star):
        return False
    return m_cur <= m_prev and m_cur <= (1.0 - peak_drop) * o.max_s_theta


# ---------------------------------------------------------------------------------------------
# the loop
# ---------------------------------------------------------------------------------------------


@njit(cache=True, error_model="numpy")
def solve_scene(method, v, geo, mat, amb, ctl, out, sc, every_stepper=EVERY_STEPPER, snaps=NO_SNAPSHOTS):
    """Integrate one scene from the state v (overwritten with the final state) until it settles.

    The surface is in one of two modes, FREE (mu_star) or CAPPED (outflow a^2 F_d*), each with a
    smooth right-hand side; a release (CAPPED -> FREE) is an event located on the step length
    (c = F_free - F_d* crossing zero), and t_crossover is the FIRST release; a re-engagement
    (FREE -> CAPPED, c > tol F_d*) switches at the end of its step.
    geo, mat, amb, ctl: the scene (kernels.params: Geometry, MATERIAL, AMBIENT, CONTROL).
    out (kernels.params.Outputs): out.times (sorted) -> out.a_at (a_eq for times after t_final of
    a settled run); out.trace (rows, state.NTRACE_COLS) filled while rows last; out.obs: a
    record of the observables (``kernels.state.OBS.new()``; every field is reset here).
    sc (kernels.params.Scratch, ``kernels.state.scratch``): the work arrays.  Returns a status
    code of kernels/status.py.
    ctl.peak_drop > 0 (drying only): stop as soon as the stress peak and t_crossover are final
    by the rule of _peak_final (the field ``stop`` = 1); the time-course observables are then
    incomplete.
    every_stepper, snaps: compile-time switches (a type each: numba compiles a build per type
    and prunes the branch the type rules out).  every_stepper = EVERY_STEPPER (default) compiles
    every stepper and uses ``method``; ROS34PW2_ONLY compiles the default ROS34PW2 only and
    refuses any other method (S_METHOD).  snaps (kernels.params.Snapshots, sorted times): the
    state v at those times (dense output, _snapshot), the final state after t_final, NaN rows
    after a peak stop; NO_SNAPSHOTS (default) compiles none of it.
    """
    if every_stepper is None and method != M_ROS34:
        return S_METHOD
    n = v.shape[0]
    vec = sc.vec
    surf = sc.surf
    work = sc.work
    pb = Problem(geo, mat, amb)
    a0 = ctl.a0
    a_eq = ctl.a_eq
    tol = ctl.tol
    fd_star = amb.fd_star
    times = out.times
    a_at = out.a_at
    trace = out.trace
    f0 = vec[Vec.F0]
    vnew = vec[Vec.VNEW]
    fnew = vec[Vec.FNEW]
    fp = vec[Vec.FP]
    o = reset(out.obs, OBS_INIT)
    jac = Tridiag(vec[Vec.LO], vec[Vec.DI], vec[Vec.UP])
    rn = Run(method, pb, ctl, sc, jac, o)
    nfr = np.int64(0)  # fractions found so far (int64: see mode)
    it_times = 0
    while it_times < times.shape[0] and times[it_times] <= 0.0:
        a_at[it_times] = a0
        it_times += 1
    t_need = times[times.shape[0] - 1] if times.shape[0] > 0 else 0.0
    it_snap = 0
    if snaps is not None:
        snaps.v[:, :] = math.nan
        while it_snap < snaps.t.shape[0] and snaps.t[it_snap] <= 0.0:
            snaps.v[it_snap, :] = v
            it_snap += 1
        if snaps.t.shape[0] > 0:
            t_need = max(t_need, snaps.t[snaps.t.shape[0] - 1])
    # Requested times after the gel has settled are not integrated to: at the settled state the
    # error estimate is ~0, the steps grow 4x each, and a(t) interpolated across such a step carries
    # round-off slopes times a huge h (docs/kernels.md, "Settled runs stop").  Settled (as without
    # times) and |a - a_eq| within the step control's tolerance on a (A_TOL_FACTOR tol min(a, da),
    # steppers.error_norm), the run stops and later times get a_eq: a approaches a_eq
    # monotonically, so |a(t) - a_eq| <= |a(t_final) - a_eq| for t > t_final (sweep.scene reports
    # that bound in a_at_err; tests/kernels/test_a_at.py).  A time past t_max is answered too.
    a_done = A_TOL_FACTOR * tol * min(a_eq, abs(a0 - a_eq))
    # a(t) lies between a0 and a_eq (a monotone approach); the accepted states can pass a_eq by a
    # fraction of the tolerance once the L-stable steps span relaxation times (ROS34PW2's stability
    # function is negative at large h lambda, so a - a_eq alternates sign), and a_at is clipped to
    # that interval, which only moves it toward the solution (tests/kernels/test_a_at.py).  The
    # accepted states themselves (trace, t50..t99) are not clipped.
    a_lo = min(a0, a_eq)
    a_hi = max(a0, a_eq)
    # The release (CAPPED -> FREE at c = F_free - F_d* = 0) is located exactly; re-engaging the limit
    # needs c > tol F_d*: F_free carries the integration error and on fine grids grazes F_d* right
    # after release, and without this margin the mode chatters on fine grids into a step-size
    # underflow at t_c (docs/kernels.md, "Re-engagement margin").
    hyst = tol * fd_star
    surf[Surf.JS] = 2.0
    surf[Surf.DJ] = abs(a0 * a0 * a0 - a_eq * a_eq * a_eq)  # scales of the scene's change for error_norm
    surf[Surf.DA] = abs(a0 - a_eq)
    nrhs = 1
    # modes as int64, not the literal constants: a literal argument is a specialisation of its own,
    # and rhs_mode would be compiled once per literal mode besides int64
    mode = np.int64(FREE)
    if rhs_mode(v, pb, mode, work, surf, f0) != 0:
        return S_DOMAIN
    if surf[Surf.F_FREE] > fd_star:
        mode = np.int64(CAPPED)
        o.ever_capped = 1.0
        nrhs += 1
        rhs_mode(v, pb, mode, work, surf, f0)
    t = 0.0
    a = surf[Surf.A]
    c_old = surf[Surf.F_FREE] - fd_star
    m_cur = _observe(rn, t, v, f0, a, float(mode), trace)
    # the last two accepted states (A older, B newer) for zooming in on a maximum between steps
    vA = vec[Vec.VA]
    fA = vec[Vec.FA]
    vB = vec[Vec.VB]
    fB = vec[Vec.FB]
    tA = 0.0
    mA = 0.0
    tB = t
    mB = m_cur
    evB = 1.0
    nhist = 1
    for i in range(n):
        vB[i] = v[i]
        fB[i] = f0[i]
    o.fd_initial = -f0[n - 1] / (a * a)
    h = ctl.h0
    steps = 0
    rejects = 0
    njac = 0
    status = S_OK
    surf_guess = surf[Surf.JS]
    expo = 1.0 / 3.0 if (method == M_ROS34 or method == M_RKC2) else 0.5  # 1/(estimate order + 1)
    err_prev = 1.0
    stale = False  # True when work/surf no longer describe (v, mode)
    while True:
        if steps >= ctl.max_steps:
            status = S_MAXSTEPS
            break
        if t >= ctl.t_max:
            status = S_TMAX
            break
        if _too_small(h, t):
            status = S_HMIN
            break
        # ---- Jacobian at the accepted state, fresh every step (Rosenbrock: the stage matrix;
        # explicit methods: their stability limit); analytic, from the cell states that the last
        # rhs call at v left in work (refreshed when an event search or a zoom sample ran since).
        # Not reused across steps, which the W-method property of ROS34PW2/ROS2 would allow: more
        # steps and rejections on most scenes (docs/kernels.md).
        surf[Surf.JS] = surf_guess
        if stale:
            if rhs_mode(v, pb, mode, work, surf, fp) != 0:
                status = S_DOMAIN
                break
            nrhs += 1
            stale = False
        st = analytic_jacobian(v, pb, mode, work, surf, jac)
        surf[Surf.JS] = surf_guess
        njac += 1
        if st != 0:
            status = S_DOMAIN
            break
        # ---- trial steps until one is accepted
        st, err, h, nc, nrej = _attempt(rn, mode, h, t, expo, v, surf_guess, every_stepper)
        nrhs += nc
        rejects += nrej
        if st == S_LINEAR:
            status = S_LINEAR
            break
        if not (err <= 1.0):
            status = S_HMIN
            break
        h_used = h
        c_new = surf[Surf.F_FREE] - fd_star
        # ---- event: the surface mode switches inside this step
        new_mode = mode
        if mode == CAPPED and c_new < 0.0:
            new_mode = np.int64(FREE)
        elif mode == FREE and c_new > hyst:
            new_mode = np.int64(CAPPED)
        if new_mode == FREE and mode == CAPPED:
            # the release defines t_crossover: land a step on it
            h_used, c_new, nc = _locate_release(rn, mode, h, c_old, c_new, v, surf_guess, every_stepper)
            nrhs += nc
        event = 0.0
        if new_mode != mode:
            # a re-engagement of the limit switches at the end of the step (first order in time;
            # the overshoot of F_free is within the tolerance)
            mode = new_mode
            event = 1.0
            surf[Surf.JS] = surf_guess
            rhs_mode(vnew, pb, mode, work, surf, fnew)
            nrhs += 1
            stale = False
            _switched(o, mode, t + h_used, surf)
        # ---- accept
        a_new = surf[Surf.A]
        t_new = t + h_used
        # slopes limited to a monotone interpolant of the step (observe.monotone_slopes: why), for
        # a_at and the crossings t50..t99 alike (unchanged, bit for bit, where already monotone)
        da_old, da_new = monotone_slopes(t, t_new, a, a_new, f0[n - 1] / (a * a), fnew[n - 1] / (a_new * a_new))
        if snaps is not None:
            it_snap = _snapshot(t, t_new, v, vnew, f0, fnew, snaps, it_snap)
        it_times = _report(t, t_new, a, a_new, da_old, da_new, out, it_times, a_lo, a_hi)
        nfr = _fractions(o, nfr, a0, a_eq, t, t_new, a, a_new, da_old, da_new)
        for i in range(n):
            v[i] = vnew[i]
            f0[i] = fnew[i]
        t = t_new
        a = a_new
        c_old = c_new
        surf_guess = surf[Surf.JS]
        steps += 1
        m_cur = _observe(rn, t, v, f0, a, float(mode), trace)
        # ---- a maximum of max_r s_t between accepted states (B the highest of the last three)
        if (
            nhist >= 2
            and evB < 0.5
            and event < 0.5
            and mB >= mA
            and mB >= m_cur
            and mB >= (1.0 - ZOOM_WINDOW * tol) * o.max_s_theta
        ):
            nc, sampled = _zoom(rn, tA, mA, tB, mB, t, m_cur, mode, surf_guess, every_stepper)
            nrhs += nc
            if sampled:
                stale = True
        _push(vA, fA, vB, fB, v, f0)
        tA = tB
        mA = mB
        tB = t
        mB = m_cur
        evB = event
        nhist += 1
        surf[Surf.JS] = surf_guess
        # ---- stop: settled (and at a_eq to the tolerance when times were asked), or peak final
        if (
            mode == FREE
            and nfr == 3
            and settled(v, geo.dvref, a, a0, a_eq, ctl.settle)
            and (t >= t_need or abs(a - a_eq) <= a_done)
        ):
            break
        if (
            ctl.peak_drop > 0.0
            and a_eq < a0
            and t >= t_need
            and _peak_final(mode, o, -f0[n - 1] / (a * a), fd_star, m_cur, mA, ctl.peak_drop)
        ):
            o.stop = 1.0
            break
        # ---- the next step
        fac = accept_factor(err, err_prev, expo, nrej > 0)
        err_prev = max(err, ERR_PREV_FLOOR)
        h = h_used * fac if h_used < h else h * fac
    if status == S_OK and o.stop < 0.5:
        while it_times < times.shape[0]:
            a_at[it_times] = a_eq  # after t_final: settled (see a_done above)
            it_times += 1
        if snaps is not None:
            while it_snap < snaps.t.shape[0]:
                snaps.v[it_snap, :] = v  # after t_final: the settled final state
                it_snap += 1
    o.a_final = a
    o.t_final = t
    o.steps = steps
    o.rhs_evals = nrhs
    o.rejected = rejects
    o.jac_evals = njac
    return status
