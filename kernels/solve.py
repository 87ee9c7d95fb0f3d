"""The whole time loop of one scene, compiled end to end (nopython mode).

The surface is in one of two modes, FREE (it sees mu_star) or CAPPED (the outflow is held at
a^2 F_d*), each with a smooth right-hand side.  Observables go to a record (kernels.state.OBS),
the status to a code of kernels/status.py; the Python layer (``solver``) reads both back.

``solve_scene`` reads as the algorithm; its parts, by idea:
  kernels.stepcontrol  ``attempt``: trial steps (``trial``) from the accepted state until one is
                       accepted, shrinking h by ``reject_factor``, capped by ``cap_step``;
                       ``accept_factor``: the step size after an accepted step;
  kernels.release      ``locate_release``: the release event inside an accepted step;
                       ``switched``: the observers of a surface-mode switch;
  kernels.dense        ``report_times``, ``fractions``, ``snapshot``: a(t) at the requested times,
                       t50..t99 and the field states inside the step;
  kernels.peak         ``observe_accepted``, ``zoom``: the observers of an accepted state and the
                       peak sampling; ``peak_final``: the stop rule of peak-only runs
                       (kernels.observe.settled: the other).
The parts called from one or two places are ``inline="always"``: numba types them inside their
caller and compiles no library of their own, each of which would optimise and generate machine
code for its whole call tree once more (docs/kernels.md, "Cold compile of the default build").
"""

import math

import numpy as np
from numba import njit

from .dense import fractions, report_times, snapshot
from .fv import CAPPED, FREE, rhs_mode
from .jacobian import analytic_jacobian
from .observe import close_run, monotone_slopes, reset, settled
from .params import Problem, Run, Snapshots, Tridiag
from .peak import ZOOM_WINDOW, observe_accepted, peak_final, zoom
from .release import locate_release, switched
from .state import OBS_INIT, Surf, Vec
from .status import S_DOMAIN, S_HMIN, S_LINEAR, S_MAXSTEPS, S_METHOD, S_OK, S_TMAX
from .stepcontrol import ERR_PREV_FLOOR, M_HEUN, M_RKC2, M_ROS2, M_ROS34, accept_factor, attempt, too_small

__all__ = ["M_HEUN", "M_RKC2", "M_ROS2", "M_ROS34", "solve_scene"]

# solve_scene has one build: every stepper is compiled (``method`` chooses at run time) and the
# dense output always is (NO_SNAPSHOTS(cells), empty, costs nothing per step).  A build per
# stepper set or per snapshot type would each be compiled by sweep.warm, each with the whole loop
# (docs/kernels.md, "Cold compile of the default build").
METHODS = (M_ROS2, M_HEUN, M_ROS34, M_RKC2)


def NO_SNAPSHOTS(cells: int) -> Snapshots:
    """The Snapshots of a run without field times: none (solve_scene's one build takes arrays)."""
    return Snapshots(np.zeros(0), np.zeros((0, cells)))


# The step control holds the error of the radius a per step below A_TOL_FACTOR tol min(a, |a0 - a_eq|)
# (steppers.error_norm); the same scale says when a is at a_eq "to the solver's tolerance".
A_TOL_FACTOR = 0.1


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def _copy_row(m, k, v):
    """m[k, :] = v, element by element: a row assigned from an array compiles numba's
    shape-mismatch error and its string formatting (docs/kernels.md, "Cold compile")."""
    for i in range(v.shape[0]):
        m[k, i] = v[i]


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def _push(vA, fA, vB, fB, v, f):
    """The two-state history moves on: A <- B <- (v, f)."""
    for i in range(v.shape[0]):
        vA[i] = vB[i]
        fA[i] = fB[i]
        vB[i] = v[i]
        fB[i] = f[i]


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def solve_scene(method, v, geo, mat, amb, ctl, out, sc, snaps):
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
    by the rule of peak_final (the field ``stop`` = 1); the time-course observables are then
    incomplete.
    method: one of METHODS (another returns S_METHOD).  snaps (kernels.params.Snapshots, sorted
    times): the state v at those times (dense output, kernels.dense.snapshot), the final state
    after t_final, NaN rows after a peak stop; NO_SNAPSHOTS(N): none.
    """
    if method != M_ROS34 and method != M_ROS2 and method != M_RKC2 and method != M_HEUN:
        return S_METHOD
    n = v.shape[0]
    work, vec, surf, _ = sc
    pb = Problem(geo, mat, amb)
    a0, a_eq, tol = ctl.a0, ctl.a_eq, ctl.tol
    fd_star = amb.fd_star
    times, a_at, trace, _ = out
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
    snaps.v[:, :] = math.nan
    while it_snap < snaps.t.shape[0] and snaps.t[it_snap] <= 0.0:
        _copy_row(snaps.v, it_snap, v)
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
    m_cur = observe_accepted(rn, t, v, f0, a, float(mode), trace)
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
        if too_small(h, t):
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
        st, err, h, nc, nrej = attempt(rn, mode, h, t, expo, v, surf_guess)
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
            h_used, c_new, nc = locate_release(rn, mode, h, c_old, c_new, v, surf_guess)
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
            switched(o, mode, t + h_used, surf)
        # ---- accept
        a_new = surf[Surf.A]
        t_new = t + h_used
        # slopes limited to a monotone interpolant of the step (observe.monotone_slopes: why), for
        # a_at and the crossings t50..t99 alike (unchanged, bit for bit, where already monotone)
        da_old, da_new = monotone_slopes(t, t_new, a, a_new, f0[n - 1] / (a * a), fnew[n - 1] / (a_new * a_new))
        if it_snap < snaps.t.shape[0]:
            it_snap = snapshot(t, t_new, v, vnew, f0, fnew, snaps, it_snap)
        it_times = report_times(t, t_new, a, a_new, da_old, da_new, out, it_times, a_lo, a_hi)
        nfr = fractions(o, nfr, a0, a_eq, t, t_new, a, a_new, da_old, da_new)
        for i in range(n):
            v[i] = vnew[i]
            f0[i] = fnew[i]
        t = t_new
        a = a_new
        c_old = c_new
        surf_guess = surf[Surf.JS]
        steps += 1
        m_cur = observe_accepted(rn, t, v, f0, a, float(mode), trace)
        # ---- a maximum of max_r s_t between accepted states (B the highest of the last three)
        if (
            nhist >= 2
            and evB < 0.5
            and event < 0.5
            and mB >= mA
            and mB >= m_cur
            and mB >= (1.0 - ZOOM_WINDOW * tol) * o.max_s_theta
        ):
            nc, sampled = zoom(rn, tA, mA, tB, mB, t, m_cur, mode, surf_guess)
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
            and peak_final(mode, o, -f0[n - 1] / (a * a), fd_star, m_cur, mA, ctl.peak_drop)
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
        while it_snap < snaps.t.shape[0]:
            _copy_row(snaps.v, it_snap, v)  # after t_final: the settled final state
            it_snap += 1
    close_run(o, a, t, steps, rejects, nrhs)
    o.jac_evals = njac
    return status
