"""Reference path: the same compiled RHS (kernels.fv.rhs) integrated by SciPy's BDF.

Plain Python around ``scipy.integrate.BDF`` (the class behind ``solve_ivp(method="BDF")``),
stepped one accepted step at a time exactly as ``solve_ivp`` does with events, with the
tridiagonal Jacobian *structure* given as ``jac_sparsity`` (SciPy then builds the Jacobian by
grouped finite differences: 3 RHS calls, like kernels/jacobian.py).  Two uses:

* the error yardstick ("tight reference": rtol ~1e-9 on a fine grid), and
* the peer a researcher would otherwise write ("tuned peer": the loosest rtol that meets 1e-3).

``integrate`` takes the grid and the scene's numbers (the driver that builds them from a scene
and the result dict is solver.schemes.solve_reference).  Observables are those of
``kernels.solve.solve_scene`` / ``sweep.scene.run_scene``, taken from the accepted steps and the
solver's dense output:

* ``max_s_theta``: max over accepted steps of max(surface s_t, max cell s_t) (as ``_observe``),
  then refined by a bounded scalar maximisation on the dense output over the two steps either
  side of the best step.
* ``t_crossover``: event F_free(y(t)) - F_d* = 0 (downward; surf[0] of the RHS is F_free),
  located by Brent's method on the dense output.  With ``modes=True`` (default) each phase is
  integrated with its own smooth RHS (kernels.fv.rhs_mode CAPPED, then FREE) and BDF is
  restarted on the event, as kernels.solve does; ``modes=False`` integrates the pointwise
  min(F_free, F_d*) (rhs_mode AUTO, a kink at t_c) and only locates the event.
* ``t50/t90/t99``: events a(t) = a0 + f (a_eq - a0); ``a_at``: dense output at ``times``.
* stops when settled by the rule of kernels.solve (``kernels.observe.settled``), after the crossover, the
  fractions and the last requested time.

States with some J <= 1 (rhs status 1) get a NaN derivative: the Newton iteration then fails to
converge and BDF shrinks the step.  If the NaN reaches SciPy's sparse LU ("Factor is exactly
singular"), BDF is restarted from the last accepted state with a 10x smaller step (``lu_restarts``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.integrate import BDF
from scipy.optimize import brentq, minimize_scalar

from .fv import AUTO, CAPPED, FREE, rhs_mode
from .observe import max_cell_stress, settled, surface_state
from .state import N_SURF, N_WORK_ROWS, Surf, Work
from .status import S_BUDGET, S_DOMAIN, S_HMIN, S_LINEAR, S_MAXSTEPS, S_OK, S_TMAX


def tridiagonal_sparsity(n: int):
    """n x n sparse 0/1 matrix of the tridiagonal Jacobian structure of kernels.fv.rhs."""
    return sp.diags([np.ones(n - 1), np.ones(n), np.ones(n - 1)], [-1, 0, 1], format="csc")


class Model:
    """The compiled RHS with its scratch arrays, and the observables of one state."""

    def __init__(self, pb):
        self.n = pb.geo.dvref.shape[0]
        self.pb = pb
        self.work = np.zeros((N_WORK_ROWS, self.n))
        self.surf = np.zeros(N_SURF)
        self.surf[Surf.JS] = 2.0
        self.tmp = np.zeros(2)
        self.nfev = 0
        self.mode = AUTO

    def f(self, t, y):
        out = np.empty(self.n)
        y = np.ascontiguousarray(y, dtype=float)
        self.nfev += 1
        if rhs_mode(y, self.pb, self.mode, self.work, self.surf, out) != 0:
            out[:] = np.nan
        return out

    def state(self, y):
        """(ok, a, capped, F_free, fd, s_t at surface, max cell s_t, r of that cell) at y."""
        out = np.empty(self.n)
        y = np.ascontiguousarray(y, dtype=float)
        self.nfev += 1
        if rhs_mode(y, self.pb, self.mode, self.work, self.surf, out) != 0:
            return None
        a = self.surf[Surf.A]
        capped = self.surf[Surf.CAPPED]
        F_free = self.surf[Surf.F_FREE]
        Js, _ = surface_state(a, capped, self.surf[Surf.JS], self.pb.amb, self.work, self.pb.mat, self.tmp)
        st_surf = (a * a - 1.0) / Js
        st_cell, ic = max_cell_stress(self.work)
        return a, capped, F_free, -out[-1] / (a * a), st_surf, st_cell, self.work[Work.RC, ic]


def _stress(model, y):
    s = model.state(y)
    if s is None:
        return -math.inf, 0.0, False
    a, _, _, _, st_surf, st_cell, r_cell = s
    if st_cell > st_surf:
        return st_cell, r_cell, False
    return st_surf, a, True


@dataclass(frozen=True)
class BDFOptions:
    """The limits of one SciPy BDF run (integrate): ``settle`` is the settling rule's fraction
    (kernels.observe.settled), ``t_max`` the end time, ``first_step`` the first step size,
    ``max_steps`` the step budget, ``max_wall`` (s) a wall budget (status S_BUDGET), ``modes``
    restarts each surface mode's phase on the event (False: the pointwise rhs), ``max_restarts``
    the restarts after a failed step."""

    settle: float = 1e-5
    t_max: float = 1e6
    first_step: float = 1e-14
    max_steps: int = 2_000_000
    max_wall: float = math.inf
    modes: bool = True
    max_restarts: int = 20


def integrate(
    pb,
    y0,
    a0,
    aeq,
    times,
    rtol: float,
    atol: float,
    opts: BDFOptions = BDFOptions(),
) -> dict:
    """Integrate one scene with SciPy BDF from the state y0.

    pb: the kernels.params.Problem (grid, material, ambient); initial and equilibrium radii a0, aeq;
    ``times``: the a(t) report times (any order); ``opts``: the run's limits (BDFOptions).
    Returns the observables as plain numbers (NaN where a time never came; ``a_at`` in the order
    of ``times``) with the status code; solver.schemes.solve_reference builds the result dict.
    """
    settle, t_max, first_step, max_steps = opts.settle, opts.t_max, opts.first_step, opts.max_steps
    max_wall, modes, max_restarts = opts.max_wall, opts.modes, opts.max_restarts
    dvref = pb.geo.dvref
    fd = pb.amb.fd_star
    n = dvref.shape[0]
    model = Model(pb)
    sparsity = tridiagonal_sparsity(n)
    times = np.asarray(times, dtype=float)
    order = np.argsort(times, kind="stable")
    ts = times[order]
    a_at = np.full(ts.shape, np.nan)
    fracs = (0.5, 0.9, 0.99)
    t_frac = [math.nan] * 3
    nfr = 0
    it_times = 0
    while it_times < ts.size and ts[it_times] <= 0.0:
        a_at[it_times] = a0
        it_times += 1
    t_need = ts[-1] if ts.size else 0.0

    wall0 = time.perf_counter()
    st0 = model.state(y0)
    if st0 is None:
        raise ValueError("initial state outside the model's domain")
    a, capped, F_free, fd0, st_surf, st_cell, r_cell = st0
    if modes:
        model.mode = CAPPED if capped > 0.5 else FREE
    best = (max(st_surf, st_cell), 0.0, a if st_surf >= st_cell else r_cell, st_surf >= st_cell)
    best_k = 0  # index into step_t of the step end holding the best value
    fd_max = fd0
    ever_capped = capped > 0.5
    t_cross = math.nan
    events = 0
    restarts = 0
    min_J = float(model.work[Work.J].min())

    def make_solver(t0, y, h):
        return BDF(model.f, t0, y, t_max, rtol=rtol, atol=atol, jac_sparsity=sparsity, first_step=h)

    solver = make_solver(0.0, y0, first_step)
    step_t = [0.0]
    step_sol = [None]  # dense output of the step ending at step_t[k]
    steps = 0
    status = S_OK
    t = 0.0
    y = y0.copy()
    while True:
        if steps >= max_steps:
            status = S_MAXSTEPS
            break
        if time.perf_counter() - wall0 > max_wall:
            status = S_BUDGET
            break
        try:
            msg = solver.step()
        except (RuntimeError, ValueError, np.linalg.LinAlgError):  # e.g. splu: "Factor is exactly singular"
            # a trial state left the domain (NaN derivative) and poisoned the Jacobian: restart BDF from
            # the last accepted state with a 10x smaller first step, at most max_restarts times
            if restarts >= max_restarts:
                status = S_LINEAR
                break
            restarts += 1
            h_last = solver.step_size if solver.step_size and math.isfinite(solver.step_size) else first_step
            solver = make_solver(t, y, max(0.1 * h_last, 1e-14 * max(t, 1e-300), 1e-300))
            continue
        if solver.status == "failed":
            status = S_HMIN if "step size" in (msg or "") else S_DOMAIN
            break
        t_new = solver.t
        y_new = solver.y.copy()
        sol = solver.dense_output()
        s = model.state(y_new)
        if s is None:  # cannot happen for a converged step unless at the very edge
            status = S_DOMAIN
            break
        a_new, capped_new, F_free_new, fd_new, st_surf, st_cell, r_cell = s
        min_J = min(min_J, float(model.work[Work.J].min()))
        restart = False
        mode_step = model.mode  # the RHS this step integrated
        switch = math.isfinite(fd) and (
            (capped > 0.5 and F_free_new <= fd) if modes else (capped > 0.5 and capped_new < 0.5)
        )
        into_capped = modes and math.isfinite(fd) and capped < 0.5 and F_free_new > fd
        if switch or into_capped:
            g = lambda tt: model.state(sol(tt))[2] - fd  # noqa: B023, E731
            g_lo, g_hi = g(t), g(t_new)
            if g_lo * g_hi < 0.0:
                t_ev = brentq(g, t, t_new, xtol=1e-15 * t_new, rtol=4 * np.finfo(float).eps)
            else:  # the end values straddle zero only to round-off
                t_ev = t if (g_lo <= 0.0) == switch else t_new
            if switch:
                t_cross = t_ev
            events += 1
            if modes:
                t_new = t_ev
                y_new = sol(t_ev)
                model.mode = FREE if switch else CAPPED
                restart = True
                s = model.state(y_new)
                if s is None:
                    status = S_DOMAIN
                    break
                a_new, capped_new, F_free_new, fd_new, st_surf, st_cell, r_cell = s
        steps += 1
        # a(t) at requested times and the fractions, on this step's dense output
        while it_times < ts.size and ts[it_times] <= t_new:
            a_at[it_times] = (3.0 * sol(ts[it_times])[-1]) ** (1.0 / 3.0)
            it_times += 1
        while nfr < 3:
            target = a0 + fracs[nfr] * (aeq - a0)
            if (a_new - target) * (aeq - a0) >= 0.0:
                ga = lambda tt: (3.0 * sol(tt)[-1]) ** (1.0 / 3.0) - target  # noqa: B023, E731
                t_frac[nfr] = (
                    brentq(ga, t, t_new, xtol=1e-15 * t_new, rtol=4 * np.finfo(float).eps)
                    if ga(t) * ga(t_new) < 0.0
                    else t_new
                )
                nfr += 1
            else:
                break
        step_t.append(t_new)
        step_sol.append((sol, mode_step))
        m = max(st_surf, st_cell)
        if m > best[0]:
            best = (m, t_new, a_new if st_surf >= st_cell else r_cell, st_surf >= st_cell)
            best_k = len(step_t) - 1
        fd_max = max(fd_max, fd_new)
        t, y, a, capped = t_new, y_new, a_new, capped_new
        if capped > 0.5:
            ever_capped = True
        if restart and t < t_max:
            solver = make_solver(t, y, max(solver.step_size or first_step, 1e-14 * max(t, 1e-300)))
        if capped < 0.5 and t >= t_need and nfr == 3 and settled(y, dvref, a, a0, aeq, settle):
            break
        if t >= t_max:
            status = S_TMAX
            break

    # refine the maximum on the dense output of the steps either side of the best step end
    m0, tb, rb, at_surf = best
    for k in (best_k, best_k + 1):
        if 1 <= k < len(step_t) and step_sol[k] is not None:
            lo_t, hi_t = step_t[k - 1], step_t[k]
            if hi_t <= lo_t:
                continue
            solk, model.mode = step_sol[k]
            res = minimize_scalar(
                lambda tt: -_stress(model, solk(tt))[0],  # noqa: B023 (called within this iteration)
                bounds=(lo_t, hi_t),
                method="bounded",
                options={"xatol": 1e-12 * hi_t},
            )
            val = -res.fun
            if val > m0:
                _, rr, su = _stress(model, solk(res.x))
                m0, tb, rb, at_surf = val, float(res.x), rr, su
    wall = time.perf_counter() - wall0

    a_at_out = np.empty_like(a_at)
    a_at_out[order] = a_at
    return {
        "a_final": float(a),
        "t_final": float(t),
        "max_s_theta": float(m0),
        "t_max_s_theta": float(tb),
        "r_max_s_theta": float(rb),
        "max_at_surface": bool(at_surf),
        "t_crossover": t_cross,
        "t50": t_frac[0],
        "t90": t_frac[1],
        "t99": t_frac[2],
        "a_at": a_at_out,
        "fd_initial": float(fd0),
        "fd_max": float(fd_max),
        "steps": int(steps),
        "rhs_evals": int(model.nfev),
        "wall_s": wall,
        "status_code": int(status),
        "events": int(events),
        "lu_restarts": int(restarts),
        "min_J": float(min_J),
        "ever_capped": bool(ever_capped),
        "jac_evals": int(getattr(solver, "njev", 0)),
    }
