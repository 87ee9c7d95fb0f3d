"""Protocols: one gel through a sequence of stages (ambient mu, evaporation limit F_d*, duration),
its state carried from each stage to the next.

A protocol on one grid is a chain of solves of kernels.solve.solve_scene: stage k integrates from
the state the stage before it left (solve_scene overwrites v with its final state), for its
duration (solve_scene's t_max: the last step lands on it), or to equilibrium (duration inf, the
last stage only).  Each stage is a scene of its own to the kernel -- its ambient, its limit, the
radius it starts from and the equilibrium of its ambient -- and this module puts the stages on one
clock: times are shifted by the stage's start, the running maxima folded, a(t) reported at the
requested protocol times, and the protocol's t50/t90/t99 (the first times a passes 50/90/99 % of
its change from the initial radius to the last stage's equilibrium) found on the accepted steps
with the kernel's own monotone Hermite cubic (kernels.observe), so that a one-stage protocol
gives the kernel's values bit for bit.

``solve_stages_on_grid`` has the signature of solver.driver.solve_on_grid, so the grid ladder of
solver.resolution runs a protocol as it runs a scene (``run_stages``): the error estimate of a
protocol is the ladder's, as for one stage, and every stage summary is extrapolated from the same
two finest levels.

A protocol object has the attributes of a scene (mu0, material, rtol, cells, times, method, grid)
plus ``stages``: a sequence of objects with ``mu``, ``fd_star`` and ``duration`` (sweep.protocol).
"""

from __future__ import annotations

import math
import time
from types import SimpleNamespace

import numpy as np

from kernels import dense, grid, params, solve, state, status
from kernels.observe import hermite_crossing, monotone_slopes

from .driver import TIME_COURSE, control_and_outputs, method_of, reference_grid
from .physics import equilibrium_radius
from .policy import DEFAULT_POLICY, Policy
from .resolution import extrapolate, first_grid, ladder, next_cells, order2_grid, richardson_div, time_tolerance

FRACTIONS = dense.FRACTIONS
TRACE_CHUNK = 20000  # trace rows per stage (more when a stage takes more steps: it is re-run with enough)
# A stage of finite duration ends with the kernel's t_max status (its last step lands on the end);
# the last step can also fall one rounding short of it, which the step-size floor then reports.
END_RTOL = 1e-12
REFERENCE_T_END = 1.0  # the reference path's end of a stage run to equilibrium (tau)

# the per-stage keys extrapolated from the ladder's two finest levels (and given an _err)
STAGE_EXTRAPOLATED = ("max_s_theta", "t_max_s_theta", "t_crossover", "a_end")
SUMMED = ("steps", "rejected", "rhs_evals", "jac_evals", "zooms", "events", "recaps", "rejected_domain")


def stage_scene(protocol, k: int, drying: bool):
    """Stage k as a scene-like object for the resolution rules (first grid, time tolerance):
    its ambient and limit, and whether it dries."""
    s = protocol.stages[k]
    return SimpleNamespace(
        mu=s.mu,
        mu0=protocol.mu0,
        fd_star=s.fd_star,
        drying=drying,
        omega_ratio=protocol.omega_ratio,
        alpha=protocol.alpha,
        chi=protocol.chi,
        beta=protocol.beta,
        rtol=protocol.rtol,
        cells=protocol.cells,
        grid=protocol.grid,
        times=(),
    )


def _stage_scenes(protocol):
    """Every stage as a scene (stage_scene): a stage dries when its ambient is below the one before
    it, or, at the same ambient (a stage continued at another limit), when the stage before dried."""
    prev, drying, out = protocol.mu0, False, []
    for k, s in enumerate(protocol.stages):
        drying = s.mu < prev if s.mu != prev else drying
        out.append(stage_scene(protocol, k, drying))
        prev = s.mu
    return out


def protocol_first_grid(protocol, policy: Policy = DEFAULT_POLICY) -> int:
    """The ladder's first grid: the finest that any stage alone would start from."""
    return max(first_grid(sc, policy) for sc in _stage_scenes(protocol))


def protocol_time_tolerance(protocol, policy: Policy = DEFAULT_POLICY) -> float:
    """The time-integration tolerance: the tightest of the stages' (solver.resolution.time_tolerance)."""
    return min(time_tolerance(sc, policy) for sc in _stage_scenes(protocol))


def _crossings(o_fr, targets, direction, tr, rows, offset):
    """Protocol times where a first passes each target, on one stage's accepted steps (trace rows
    ``tr[:rows]``: t, a, F_d = -da/dt) and the kernel's monotone Hermite cubic; fills o_fr (None)."""
    T, A, FD = state.Trace.T, state.Trace.A, state.Trace.FD
    for j in range(rows - 1):
        t0, t1 = tr[j, T], tr[j + 1, T]
        a0, a1 = tr[j, A], tr[j + 1, A]
        pending = [i for i in range(len(targets)) if o_fr[i] is None]
        if not pending:
            return
        if t1 <= t0:
            continue
        d0, d1 = monotone_slopes(t0, t1, a0, a1, -tr[j, FD], -tr[j + 1, FD])
        for i in pending:
            if i > 0 and o_fr[i - 1] is None:
                break
            if (a1 - targets[i]) * direction >= 0.0:
                o_fr[i] = offset + hermite_crossing(t0, t1, a0, a1, d0, d1, targets[i])
            else:
                break


class StageRunner:
    """One grid's solver for stages: the geometry, the scratch arrays and the settings of a
    protocol's solves on ``cells`` cells, and ``stage`` (one kernel run of one stage from a state)."""

    def __init__(self, protocol, cells: int, tol: float, policy: Policy = DEFAULT_POLICY):
        self.method, self.code = method_of(protocol)
        self.w, self.al, self.ch, self.be = protocol.omega_ratio, protocol.alpha, protocol.chi, protocol.beta
        self.a_init = equilibrium_radius(protocol.mu0, self.w, self.al, self.ch)
        self.R_f, self.dvref, self.Rc = reference_grid(cells, protocol.grid)
        self.geo = params.Geometry(self.dvref, self.Rc)
        self.mat = params.material(w=self.w, alpha=self.al, chi=self.ch, beta=self.be)
        self.obs = state.OBS.new()
        self.scratch = state.scratch(cells)
        self.snaps = solve.NO_SNAPSHOTS(cells)
        self.tol, self.policy, self.cells = tol, policy, cells

    def initial_state(self):
        """The uniform equilibrium with the protocol's mu0."""
        return grid.uniform_state(self.R_f, self.a_init**3)

    def a_eq(self, mu: float) -> float:
        return equilibrium_radius(mu, self.w, self.al, self.ch)

    def stage(self, v, mu, fd_star, duration, a_start, times=None, a_at=None, rows: int = 0, grow: bool = False):
        """One stage from the state v (overwritten with the stage's final state): (kernel status,
        readback dict, wall seconds).  ``times`` (stage clock, sorted) -> ``a_at``; ``rows``: trace
        rows; ``grow``: re-run with enough rows when the trace filled (every accepted step kept)."""
        times = np.empty(0) if times is None else times
        a_at = np.empty(0) if a_at is None else a_at
        t_end = duration if math.isfinite(duration) else self.policy.t_max
        aeq = self.a_eq(mu)
        v_start = v.copy() if grow else None
        wall = 0.0
        while True:
            trace = np.empty((rows, state.NTRACE_COLS))
            t0 = time.perf_counter()
            ctl, outputs = control_and_outputs(
                a0=a_start,
                a_eq=aeq,
                tol=self.tol,
                t_max=t_end,
                policy=self.policy,
                peak_drop=0.0,
                times=times,
                a_at=a_at,
                trace=trace,
                obs=self.obs,
            )
            amb = params.ambient(mu_star=mu, fd_star=fd_star)
            st = solve.solve_scene(self.code, v, self.geo, self.mat, amb, ctl, outputs, self.scratch, self.snaps)
            wall += time.perf_counter() - t0
            rb = state.OBS.readback(self.obs, trace if rows else None)
            if not (grow and rows and len(rb["trace"]) == rows and rb["steps"] + 1 > rows):
                return st, rb, wall
            rows = rb["steps"] + 2
            v[:] = v_start

    @staticmethod
    def ended(st, rb, duration) -> bool:
        """A stage of finite duration ran to its end (the kernel's t_max status, or its step-size
        floor one rounding short of the end)."""
        return math.isfinite(duration) and (
            st == status.S_TMAX or (st == status.S_HMIN and rb["t_final"] >= duration * (1.0 - END_RTOL))
        )

    @staticmethod
    def ok(st, rb, duration) -> bool:
        return st == status.S_OK or StageRunner.ended(st, rb, duration)


def solve_stages_on_grid(
    protocol,
    cells: int,
    tol: float,
    trace_rows: int = 0,
    peak_drop: float = 0.0,
    times=None,
    r_skin=None,
    policy: Policy = DEFAULT_POLICY,
) -> dict:
    """The protocol on one grid of ``cells`` cells (no extrapolation): the keys of
    solver.driver.solve_on_grid for the whole protocol, plus ``stages`` (one summary per stage,
    times on the protocol's clock).  ``peak_drop`` and ``r_skin`` are not used (a protocol runs
    every stage to its end on protocol.grid); ``trace_rows`` > 0: the trace of every stage, on
    the protocol's clock, at most trace_rows rows."""
    if peak_drop > 0.0 or r_skin is not None:
        raise ValueError("a protocol runs every stage in full on its own grid (no peak stop, no skin grid)")
    method, _ = method_of(protocol)
    w, al, ch = protocol.omega_ratio, protocol.alpha, protocol.chi
    stages = protocol.stages
    a_init = equilibrium_radius(protocol.mu0, w, al, ch)
    a_last = equilibrium_radius(stages[-1].mu, w, al, ch)
    run = StageRunner(protocol, cells, tol, policy)
    v = run.initial_state()
    times_in = tuple(protocol.times if times is None else times)
    tq = np.asarray(times_in, dtype=float)
    a_at = np.full(tq.shape, np.nan)
    direction = a_last - a_init
    targets = [a_init + f * direction for f in FRACTIONS]
    fr = [None, None, None]
    need_fractions = len(stages) > 1 and direction != 0.0
    out_trace = []
    summaries = []
    tot = dict.fromkeys(SUMMED, 0)
    best = None  # (max_s_theta, t, r, at_surface)
    surf_max = cells_max = -math.inf
    fd_max, min_J = -math.inf, math.inf
    ever_capped = False
    t_cross = phi_cross = t_cross_last = None
    offset = 0.0
    a_start = a_init
    st_code = status.S_OK
    msg = ""
    rb = None
    wall = 0.0
    fd_initial = None
    for k, s in enumerate(stages):
        last = k == len(stages) - 1
        aeq = equilibrium_radius(s.mu, w, al, ch)
        finite = math.isfinite(s.duration)
        # requested protocol times inside this stage (the first stage also answers t <= 0)
        idx = [
            i
            for i, t in enumerate(tq)
            if (t > offset or (k == 0 and t <= 0.0)) and (not finite or last or t <= offset + s.duration)
        ]
        idx = [i for i in idx if np.isnan(a_at[i])]
        idx.sort(key=lambda i: tq[i])
        loc = np.array([tq[i] - offset for i in idx], dtype=float)
        loc_a = np.full(loc.shape, np.nan)
        if k > 0 and abs(a_start - aeq) <= policy.settle * a_start * tol:
            # the gel is at rest in this stage's ambient already (the stage before settled in it): a
            # hold; the kernel's step control scales its errors by |a0 - a_eq|, which is 0 here
            for i in idx:
                a_at[i] = a_start
            summaries.append(_hold_summary(k, s, offset, a_start, aeq))
            offset += s.duration if finite else 0.0
            continue
        rows = max(trace_rows, TRACE_CHUNK if need_fractions else 0)
        st, rb, dt = run.stage(v, s.mu, s.fd_star, s.duration, a_start, loc, loc_a, rows, grow=need_fractions)
        wall += dt
        ended = run.ended(st, rb, s.duration)
        ok = st == status.S_OK or ended
        for j, i in enumerate(idx):
            a_at[i] = loc_a[j]
        tr = rb.get("trace")
        if tr is not None and len(tr):
            if need_fractions:
                _crossings(fr, targets, direction, tr, len(tr), offset)
            if trace_rows:
                shifted = np.array(tr, copy=True)
                shifted[:, state.Trace.T] += offset
                out_trace.append(shifted)
        if k == 0:
            fd_initial = rb["fd_initial"]
        m = rb["max_s_theta"]
        if best is None or m > best[0]:
            best = (m, offset + rb["t_max_s_theta"], rb["r_max_s_theta"], rb["max_at_surface"])
        surf_max = max(surf_max, rb["max_s_theta_surface"])
        cells_max = max(cells_max, rb["max_s_theta_cells"])
        fd_max = max(fd_max, rb["fd_max"])
        min_J = min(min_J, rb["min_J"])
        ever_capped = ever_capped or rb["ever_capped"]
        if rb["t_crossover"] is not None:
            if t_cross is None:
                t_cross, phi_cross = offset + rb["t_crossover"], rb["phi_s_crossover"]
            t_cross_last = offset + rb["t_crossover_last"]
        for key in SUMMED:
            tot[key] += rb[key]
        summaries.append(
            {
                "stage": k + 1,
                "mu": float(s.mu),
                "fd_star": float(s.fd_star),
                "duration": float(s.duration),
                "t_start": float(offset),
                "t_end": float(offset + (rb["t_final"] if not finite or not ended else s.duration)),
                "a_start": float(a_start),
                "a_end": float(rb["a_final"]),
                "a_eq": float(aeq),
                "max_s_theta": float(m),
                "t_max_s_theta": float(offset + rb["t_max_s_theta"]),
                "r_max_s_theta": float(rb["r_max_s_theta"]),
                "max_at_surface": bool(rb["max_at_surface"]),
                "t_crossover": None if rb["t_crossover"] is None else float(offset + rb["t_crossover"]),
                "ever_capped": bool(rb["ever_capped"]),
                "settled": st == status.S_OK,
                "steps": int(rb["steps"]),
                "status": "ok" if ok else status.word(st),
            }
        )
        if not ok:
            st_code = st
            msg = f"stage {k + 1} of {len(stages)}: {status.message(st)}"
            break
        offset += s.duration if finite else rb["t_final"]
        a_start = rb["a_final"]
    done_all = st_code == status.S_OK
    out = dict(rb)
    out.pop("trace", None)
    if len(stages) == 1 and done_all:
        fr = [rb["t50"], rb["t90"], rb["t99"]]  # one stage: the kernel's own (same cubic, same clock)
    a_at_list = [state.nan2none(x) for x in a_at]
    out.update(
        {
            "a0": float(a_init),
            "a_eq": float(a_last),
            "a_final": float(rb["a_final"]),
            "t_final": float(offset if done_all else offset + rb["t_final"]),
            "max_s_theta": float(best[0]),
            "t_max_s_theta": float(best[1]),
            "r_max_s_theta": float(best[2]),
            "max_at_surface": bool(best[3]),
            "max_s_theta_surface": float(surf_max),
            "max_s_theta_cells": float(cells_max),
            "t_crossover": t_cross,
            "phi_s_crossover": phi_cross,
            "t_crossover_last": t_cross_last,
            "t50": fr[0],
            "t90": fr[1],
            "t99": fr[2],
            "fd_initial": float(fd_initial),
            "fd_max": float(fd_max),
            "min_J": float(min_J),
            "ever_capped": bool(ever_capped),
            **{key: int(tot[key]) for key in SUMMED},
            "a_at": a_at_list,
            "a_at_err": [None] * len(a_at_list),
            "wall_s": wall,
            "method": method,
            "cells": cells,
            "grid": protocol.grid,
            "r_skin": None,
            "a_stop": float(rb["a_final"]),
            "t_stop": float(offset if done_all else offset + rb["t_final"]),
            "status": status.word(st_code),
            "status_code": int(st_code),
            "message": msg or status.message(st_code),
            "stages": summaries,
        }
    )
    if len(stages) == 1 and done_all:
        out["a_at_err"] = _own_err(times_in, a_at_list, out, tol)
    if not done_all:
        for key in TIME_COURSE:
            out[key] = None
    if trace_rows:
        tr_all = np.concatenate(out_trace) if out_trace else np.empty((0, state.NTRACE_COLS))
        out["trace"] = tr_all[:trace_rows]
    return out


def _hold_summary(k, s, offset, a, aeq) -> dict:
    """The summary of a stage in which the gel is already at rest (no solve)."""
    return {
        "stage": k + 1,
        "mu": float(s.mu),
        "fd_star": float(s.fd_star),
        "duration": float(s.duration),
        "t_start": float(offset),
        "t_end": float(offset + (s.duration if math.isfinite(s.duration) else 0.0)),
        "a_start": float(a),
        "a_end": float(a),
        "a_eq": float(aeq),
        "max_s_theta": (a * a - 1.0) / a**3,
        "t_max_s_theta": float(offset),
        "r_max_s_theta": float(a),
        "max_at_surface": True,
        "t_crossover": None,
        "ever_capped": False,
        "settled": True,
        "steps": 0,
        "status": "ok",
    }


def _own_err(times, a_at, r, tol):
    """a(t)'s error apart from the grid error: solver.driver.a_at_own_err over the protocol's range
    of a (its settling part after the protocol's end)."""
    from .driver import a_at_own_err

    own = a_at_own_err(times, a_at, r["a0"], r["a_eq"], r["a_final"], r["t_final"], tol)
    # one grid: no estimate of its grid error, so a bound only where a_at = a_eq (as solve_on_grid)
    return [e if (t <= 0.0 or t > r["t_final"]) else None for t, e in zip(times, own)]


def _a_at_stages(coarse: dict, fine: dict, tol: float):
    """(a_at, a_at_err) of the ladder from its two finest levels: Richardson (order 2) with the bound
    |a_2N - a_N| r/(r**2 - 1) (solver.driver.a_at_ladder: why) plus the step control's part,
    A_TOL_FACTOR tol a, of each level; clipped to the range of a over the stages."""
    r = fine["cells"] / coarse["cells"]
    c = 1.0 / (r * r - 1.0)
    lo = min(min(s["a_start"], s["a_eq"]) for s in fine["stages"])
    hi = max(max(s["a_start"], s["a_eq"]) for s in fine["stages"])
    vals, errs = [], []
    for ac, af in zip(coarse["a_at"], fine["a_at"]):
        if ac is None or af is None:
            vals.append(None)
            errs.append(None)
            continue
        own = solve.A_TOL_FACTOR * tol
        vals.append(min(hi, max(lo, af + c * (af - ac))))
        errs.append(abs(af - ac) * r * c + own * ((1.0 + c) * abs(af) + c * abs(ac)))
    return vals, errs


def _stage_ladder(coarse: dict, fine: dict) -> list:
    """Stage summaries of the finest level with STAGE_EXTRAPOLATED Richardson-extrapolated from the
    two finest levels, and their estimates ``<key>_err`` (|x_2N - x_N|/(r**2 - 1))."""
    out = []
    div = richardson_div(coarse, fine)
    for sc, sf in zip(coarse["stages"], fine["stages"]):
        s = dict(sf)
        for key in STAGE_EXTRAPOLATED:
            if key == "a_end" and sf["settled"]:  # where the run stopped settled: a_eq to the tolerance
                s["a_end_err"] = None
                continue
            x = extrapolate({**sc, "cells": coarse["cells"]}, {**sf, "cells": fine["cells"]}, key)
            s[key] = x
            s[key + "_err"] = None if x is None else abs(sf[key] - sc[key]) / div
        out.append(s)
    return out


def run_stages(protocol, trace_rows: int = 0, policy: Policy = DEFAULT_POLICY, solve=None) -> dict:
    """A protocol as run_scene runs a scene on the grid ladder (solver.resolution.ladder: the same
    targets, stopping rule and extrapolation), or on one grid when protocol.cells is given.
    ``solve`` defaults to solve_stages_on_grid with this policy."""
    from .resolution import ladder_result, tolerance_warnings

    if solve is None:

        def solve(p, cells, tol, **kw):
            return solve_stages_on_grid(p, cells, tol, policy=policy, **kw)

    tol = protocol_time_tolerance(protocol, policy)
    if protocol.cells is not None:
        out = solve(protocol, protocol.cells, tol, trace_rows=trace_rows)
        out["levels"] = [protocol.cells]
        for k in policy.targets:
            out[k + "_err"] = None
        out["extrapolated"] = False
        out["resolved"] = -1
        out["warnings"] = tolerance_warnings(protocol, out, policy)
        return out
    done = policy.targets + policy.time_targets
    reported = policy.targets + policy.time_reported
    first = protocol_first_grid(protocol, policy)
    n2 = max(order2_grid(sc, policy) for sc in _stage_scenes(protocol))  # as protocol_first_grid
    lad = ladder(solve, protocol, tol, first, reported, policy, trace_rows=trace_rows, done_keys=done, n_order2=n2)
    out = ladder_result(protocol, lad, reported, policy, done_keys=done)
    levels = lad["levels"]
    if len(levels) >= 2 and out["status_code"] == 0:
        if len(protocol.stages) > 1:  # one stage: ladder_result's a(t) already (a monotone approach to a_eq)
            out["a_at"], out["a_at_err"] = _a_at_stages(levels[-2], levels[-1], lad["tol"])
        out["stages"] = _stage_ladder(levels[-2], levels[-1])
    if trace_rows and "trace" not in out:
        out["trace"] = solve(protocol, out["cells"], tol, trace_rows=trace_rows)["trace"]
    out["warnings"] = tolerance_warnings(protocol, out, policy)
    return out


__all__ = [
    "FRACTIONS",
    "next_cells",
    "protocol_first_grid",
    "protocol_time_tolerance",
    "run_stages",
    "solve_stages_on_grid",
    "stage_scene",
]


def solve_stages_reference(protocol, cells: int = 200, rtol: float = 1e-9, atol: float | None = None) -> dict:
    """The protocol with SciPy's BDF (``solve_ivp``) on the reference path's model
    (kernels.reference.Model: the compiled rhs with the pointwise limit min(F_free, F_d*), the
    tridiagonal sparsity), stage by stage from the state the stage before left, on protocol.grid.
    Independent of solver.stages's chaining and of the kernel's time loop.  Returns max_s_theta
    (max over accepted steps, refined by a bounded maximisation on the dense output around the
    best step), t50/t90/t99 of the protocol (brentq on the dense output), a_at at protocol.times,
    a_final, and ``stages`` (a_end, max_s_theta per stage)."""
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq, minimize_scalar

    from kernels.reference import Model, tridiagonal_sparsity

    w, al, ch, be = protocol.omega_ratio, protocol.alpha, protocol.chi, protocol.beta
    atol = rtol * 1e-3 if atol is None else atol
    a_init = equilibrium_radius(protocol.mu0, w, al, ch)
    a_last = equilibrium_radius(protocol.stages[-1].mu, w, al, ch)
    R_f, dvref, Rc = reference_grid(cells, protocol.grid)
    y = grid.uniform_state(R_f, a_init**3)
    tq = np.asarray(protocol.times, dtype=float)
    a_at = np.full(tq.shape, np.nan)
    a_at[tq <= 0.0] = a_init
    direction = a_last - a_init
    targets = [a_init + f * direction for f in FRACTIONS]
    fr = [None, None, None]
    offset = 0.0
    best = -math.inf
    stages = []
    code = status.S_OK
    sparsity = tridiagonal_sparsity(cells)

    def radius(v):
        return (3.0 * v[-1]) ** (1.0 / 3.0)

    for s in protocol.stages:
        aeq = equilibrium_radius(s.mu, w, al, ch)
        model = Model(params.problem_of(dvref, Rc, w=w, alpha=al, chi=ch, beta=be, mu_star=s.mu, fd_star=s.fd_star))
        finite = math.isfinite(s.duration)
        # to equilibrium: the scenes this path checks settle within 0.1 tau (drying by ~1e-2)
        t_end = s.duration if finite else REFERENCE_T_END
        sol = solve_ivp(
            model.f,
            (0.0, t_end),
            y,
            method="BDF",
            rtol=rtol,
            atol=atol,
            jac_sparsity=sparsity,
            dense_output=True,
            first_step=1e-14,
        )
        if sol.status != 0:
            code = status.S_DOMAIN
            break
        ts = sol.t
        m = [_ref_stress(model, sol.y[:, j])[0] for j in range(ts.size)]
        j = int(np.argmax(m))
        m_best = m[j]
        for lo, hi in ((max(j - 1, 0), j), (j, min(j + 1, ts.size - 1))):
            if ts[hi] > ts[lo]:
                res = minimize_scalar(
                    lambda tt: -_ref_stress(model, sol.sol(tt))[0],  # noqa: B023
                    bounds=(ts[lo], ts[hi]),
                    method="bounded",
                    options={"xatol": 1e-12 * ts[hi]},
                )
                m_best = max(m_best, -res.fun)
        best = max(best, m_best)
        for i, t in enumerate(tq):
            if t > offset and (not finite or t <= offset + s.duration):
                a_at[i] = radius(sol.sol(min(t - offset, t_end))) if t - offset <= t_end else aeq
        aa = np.array([radius(sol.y[:, j]) for j in range(ts.size)])
        for i, target in enumerate(targets if direction != 0.0 else ()):
            if fr[i] is not None:
                continue
            hit = np.nonzero((aa - target) * direction >= 0.0)[0]
            if not hit.size:
                break
            j = int(hit[0])
            if j == 0:
                fr[i] = offset
                continue
            g = lambda tt: radius(sol.sol(tt)) - target  # noqa: B023, E731
            fr[i] = offset + brentq(g, ts[j - 1], ts[j], xtol=1e-15 * ts[j], rtol=4 * np.finfo(float).eps)
        y = np.ascontiguousarray(sol.y[:, -1])
        stages.append({"a_end": radius(y), "max_s_theta": m_best})
        offset += t_end
    return {
        "max_s_theta": float(best),
        "t50": fr[0],
        "t90": fr[1],
        "t99": fr[2],
        "a_at": [float(x) for x in a_at],
        "a_final": radius(y),
        "stages": stages,
        "status_code": int(code),
    }


def _ref_stress(model, y):
    """(max_r s_theta including the surface, its radius) of a state on the reference model."""
    s = model.state(np.ascontiguousarray(y))
    if s is None:
        return -math.inf, 0.0
    a, _, _, _, st_surf, st_cell, r_cell = s
    return (st_cell, r_cell) if st_cell > st_surf else (st_surf, a)
