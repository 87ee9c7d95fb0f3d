"""The driver: one scene on one grid through the compiled solver (kernels.solve), and the
closed-form quasi-static model, each turned into run_scene's result dict.

A "scene" is any object with sweep.scene.Scene's attributes.  The constants a run needs (the
settling tolerance, t_max, the step budget, the skin grid's fraction) come from the ``policy``
argument (solver.policy); which grids to solve and how to combine them is solver.resolution's.
"""

from __future__ import annotations

import functools
import time

import numpy as np

from kernels import grid, params, solve, state, status
from kernels.quasistatic import quasistatic_scene

from .physics import quasi_static_error, radii
from .policy import DEFAULT_POLICY, Policy

# The keys only a run to equilibrium gives (and a_at): None after a peak stop.  Not a policy
# choice: what the solver cannot know when it stops at the peak.
TIME_COURSE = ("t50", "t90", "t99", "a_final", "t_final")

METHOD_CODES = {"rosenbrock": solve.M_ROS34, "ros2": solve.M_ROS2, "rkc": solve.M_RKC2, "explicit": solve.M_HEUN}


def method_of(scene):
    """(method name, kernels.solve method code) of a scene: method "auto" is ROS34PW2."""
    method = "rosenbrock" if scene.method == "auto" else scene.method
    return method, METHOD_CODES[method]


def control_and_outputs(*, a0, a_eq, tol, t_max, policy: Policy, peak_drop, times, a_at, trace, obs):
    """(CONTROL record, Outputs) of one kernel run (kernels.params): the change a0 -> a_eq, the
    step control at ``tol`` from the first step 1e-14 to ``t_max`` within the policy's step budget
    and settling fraction, ``peak_drop`` (> 0: stop at a final stress peak); a(t) at the sorted
    ``times`` into ``a_at``, the trace rows and the observables' record ``obs``."""
    ctl = params.control(
        a0=a0,
        a_eq=a_eq,
        tol=tol,
        h0=1e-14,
        t_max=t_max,
        max_steps=policy.max_steps,
        settle=policy.settle,
        peak_drop=peak_drop,
    )
    return ctl, params.Outputs(times, a_at, trace, obs)


@functools.lru_cache(maxsize=64)
def reference_grid(cells: int, kind: str):
    """(R_f, dvref, Rc) of the reference grid (kernels.grid), memoised: a ladder solves the same
    few grids scene after scene.  The kernels only read the geometry (tests/kernels/test_state.py
    checks a solve leaves it as it was); hand out copies of R_f."""
    R_f = grid.reference_faces(cells, kind)
    dvref, Rc = grid.geometry(R_f)
    return R_f, dvref, Rc


def solve_on_grid(
    scene,
    cells: int,
    tol: float,
    trace_rows: int = 0,
    peak_drop: float = 0.0,
    times=None,
    r_skin=None,
    policy: Policy = DEFAULT_POLICY,
    fields_at=None,
) -> dict:
    """One solve of the scene on one grid of ``cells`` cells (no extrapolation).

    peak_drop > 0 (drying): stop once the stress peak and t_crossover are final (kernels.solve
    _peak_final); the time-course keys (t50..t99, a_at, a_final, t_final) are then None
    (``a_stop``, ``t_stop``: where the run ended, either way).  ``times`` overrides scene.times
    (the a(t) report times).  ``r_skin``: the skin grid (kernels.grid.skin_faces) instead of
    scene.grid.  ``policy``: settle, t_max, max_steps and skin_fraction of the run.  ``fields_at``
    (sorted times): also the state at those times (dense output, kernels.dense.snapshot) as
    ``snap_t``, ``snap_v`` (times, cells) and the grid's faces ``R_f`` (solver.fields turns them
    into fields); None: the kernel is called without them (a study scene pays nothing)."""
    method, code = method_of(scene)
    w, al, ch = scene.omega_ratio, scene.alpha, scene.chi
    a0, aeq = radii(scene)
    if r_skin is None:
        R_f, dvref, Rc = reference_grid(cells, scene.grid)
    else:
        R_f = grid.skin_faces(cells, r_skin, policy.skin_fraction)
        dvref, Rc = grid.geometry(R_f)
    v = grid.uniform_state(R_f, a0**3)
    times_in = tuple(scene.times if times is None else times)
    times = np.asarray(times_in, dtype=float)
    order = np.argsort(times, kind="stable")
    times = times[order]
    a_at = np.full(times.shape, np.nan)
    trace = np.empty((trace_rows, state.NTRACE_COLS))  # rows past the filled ones are never read
    obs = state.OBS.new()
    snaps = solve.NO_SNAPSHOTS(cells)
    if fields_at is not None:
        snap_t = np.asarray(fields_at, dtype=float)
        if np.any(np.diff(snap_t) < 0.0):
            raise ValueError("fields_at must be sorted")
        snaps = params.Snapshots(snap_t, np.full((snap_t.shape[0], cells), np.nan))
    mat = params.material(w=w, alpha=al, chi=ch, beta=scene.beta)
    amb = params.ambient(mu_star=scene.mu, fd_star=scene.fd_star)
    ctl, outputs = control_and_outputs(
        a0=a0,
        a_eq=aeq,
        tol=tol,
        t_max=policy.t_max,
        policy=policy,
        peak_drop=peak_drop,
        times=times,
        a_at=a_at,
        trace=trace,
        obs=obs,
    )
    t0 = time.perf_counter()
    st = solve.solve_scene(code, v, params.Geometry(dvref, Rc), mat, amb, ctl, outputs, state.scratch(cells), snaps)
    wall = time.perf_counter() - t0
    a_at_out = np.empty_like(a_at)
    a_at_out[order] = a_at
    a_at_list = [state.nan2none(x) for x in a_at_out.tolist()]
    rb = state.OBS.readback(obs, trace if trace_rows else None)  # every observable, named once (kernels.state)
    own = a_at_own_err(times_in, a_at_list, a0, aeq, rb["a_final"], rb["t_final"], tol)
    out = {
        "a0": float(a0),
        "a_eq": float(aeq),
        **rb,
        "a_at": a_at_list,
        # one grid: no estimate of its grid error, so a bound only where a_at = a_eq (after t_final)
        "a_at_err": [e if (t <= 0.0 or t > rb["t_final"]) else None for t, e in zip(times_in, own)],
        "wall_s": wall,
        "method": method,
        "cells": cells,
        "grid": scene.grid if r_skin is None else "skin",
        "r_skin": None if r_skin is None else float(r_skin),
        "a_stop": rb["a_final"],
        "t_stop": rb["t_final"],
        "status": status.word(st),
        "status_code": int(st),
        "message": status.message(st),
    }
    if out["stopped"] == "peak":
        out["message"] = "stopped once the stress peak and t_crossover were final"
        for k in TIME_COURSE:
            out[k] = None
        out["a_at"] = [None] * len(out["a_at"])
        out["a_at_err"] = [None] * len(out["a_at"])
    if fields_at is not None:
        out["snap_t"], out["snap_v"], out["R_f"] = snaps.t, snaps.v, R_f.copy()
    return out


def a_at_own_err(times, a_at, a0, a_eq, a_final, t_final, tol):
    """Per requested time, the error of one grid's a(t) apart from its grid error (None where a_at
    is None): 0 at t <= 0 (a0, exact); else the step control's tolerance on a, A_TOL_FACTOR tol
    min(a, |a0 - a_eq|) (the time-integration part: measured global errors of a are 0.1-0.3 of it,
    e.g. free drying, 96/192 cells, tol 2.5e-4: <= 8e-6 against 3e-5), plus, after t_final, where
    a_at = a_eq (kernels.solve: the run stopped settled), the settling bound |a(t_final) - a_eq|
    (a approaches a_eq monotonically)."""
    da = abs(a0 - a_eq)
    out = []
    for t, a in zip(times, a_at):
        if a is None:
            out.append(None)
        elif t <= 0.0:
            out.append(0.0)
        else:
            e = solve.A_TOL_FACTOR * tol * min(abs(a), da)
            if t > t_final:
                e += abs(a_final - a_eq)
            out.append(float(e))
    return out


def a_at_ladder(coarse: dict, fine: dict, tol: float, times):
    """(a_at, a_at_err) of a ladder from its two finest levels: Richardson (order 2) as t50..t99,
    with the error bound |a_2N - a_N| r/(r**2 - 1) (r = N_fine/N_coarse) plus the levels' own
    time-integration and settling parts (a_at_own_err) weighted as in the extrapolation.

    Why r/(r**2 - 1) and not the other keys' 1/(r**2 - 1): a(t) converges like t50, which in free
    drying is not yet at order 2 on the ladder's grids (successive-difference ratios 2.2-2.8 on
    48..384 cells at t = 1e-6..2e-4, 3.1-3.5 on 768/1536; t50 alike), where |a_2N - a_N|/3 would
    understate the extrapolated value's error by up to 1.3x; r/(r**2 - 1) (2/3 for r = 2) bounds it
    for any order >= 1.  Evaporation-limited drying (F_d* 1e4) and swelling are at order 2 (ratios
    3.5-4), where this is a 2x margin."""
    r = fine["cells"] / coarse["cells"]
    c = 1.0 / (r * r - 1.0)
    own_c = a_at_own_err(times, coarse["a_at"], coarse["a0"], coarse["a_eq"], coarse["a_final"], coarse["t_final"], tol)
    own_f = a_at_own_err(times, fine["a_at"], fine["a0"], fine["a_eq"], fine["a_final"], fine["t_final"], tol)
    vals, errs = [], []
    for ac, af, ec, ef in zip(coarse["a_at"], fine["a_at"], own_c, own_f):
        if ac is None or af is None:
            vals.append(None)
            errs.append(None)
            continue
        # clipped to [a0, a_eq] as the levels' own values are (kernels.solve: why)
        lo, hi = min(fine["a0"], fine["a_eq"]), max(fine["a0"], fine["a_eq"])
        vals.append(min(hi, max(lo, af + c * (af - ac))))
        errs.append(abs(af - ac) * r * c + (1.0 + c) * ef + c * ec)
    return vals, errs


def run_quasi_static(scene, policy: Policy = DEFAULT_POLICY) -> dict:
    """The closed-form quasi-static model with the run_scene keys (method 'quasi-static')."""
    t0 = time.perf_counter()
    a0, aeq = radii(scene)
    o = np.zeros(7)
    quasistatic_scene(a0, aeq, scene.fd_star, o)
    err = quasi_static_error(scene, policy)
    t_eq = o[3]
    da = abs(a0 - aeq)
    sign = 1.0 if aeq > a0 else -1.0
    a_at = [float(aeq if scene.fd_star * t >= da else a0 + sign * scene.fd_star * max(t, 0.0)) for t in scene.times]
    # a(t) of the full model equals a0 - F_d* t exactly while the limit binds (the capped outflow is
    # a^2 F_d*), i.e. until its t_c; after it lags the closed form, by at most F_d* (t_eq - t_c)
    # (it lies between a_qs(t) and a(t_c)).  So the bound is F_d* t_crossover_err from
    # t_eq - t_crossover_err on, 0 before.
    dt_c = 0.1 * err * t_eq
    a_at_err = [float(scene.fd_star * dt_c) if t > t_eq - dt_c else 0.0 for t in scene.times]
    return {
        "a0": float(a0),
        "a_eq": float(aeq),
        "a_final": float(aeq),
        "t_final": float(t_eq),
        "max_s_theta": float(o[0]),
        "t_max_s_theta": float(o[1]),
        "r_max_s_theta": float(o[2]),
        "max_at_surface": True,  # uniform: the surface carries the maximum too
        "t_crossover": float(t_eq),
        "t50": float(o[4]),
        "t90": float(o[5]),
        "t99": float(o[6]),
        "a_at": a_at,
        "a_at_err": a_at_err,
        "fd_initial": float(scene.fd_star),
        "min_J": float(aeq**3),
        "events": 1,
        "t_crossover_last": float(t_eq),
        "recaps": 0,
        "zooms": 0,
        "fd_max": float(scene.fd_star),
        "steps": 0,
        "rejected": 0,
        "rhs_evals": 0,
        "wall_s": time.perf_counter() - t0,
        "method": "quasi-static",
        "cells": 0,
        "grid": scene.grid,
        "status": "ok",
        "status_code": 0,
        "message": f"closed-form quasi-static model (estimated error {err:.2g} < rtol/{policy.qs_safety:g})",
        "max_s_theta_err": float(err * o[0]),
        # measured: the quasi-static t_c is ~100x closer to the full model than its max stress
        "t_crossover_err": float(dt_c),
        "extrapolated": False,
        "resolved": 1,
        "levels": [],
        "warnings": [],  # meets rtol: resolution.tolerance_warnings
        # the other keys of a solver run (tests/kernels/test_state.py): the uniform sphere has its
        # maximum everywhere and reaches equilibrium, its surface too, at t_eq
        "phi_s_crossover": float(1.0 - 1.0 / aeq**3),
        "ever_capped": True,
        "max_s_theta_surface": float(o[0]),
        "max_s_theta_cells": float(o[0]),
        "jac_evals": 0,
        "rejected_domain": 0,
        "stopped": "settled",
        "a_stop": float(aeq),
        "t_stop": float(t_eq),
        "r_skin": None,
        "t50_err": None,
        "t90_err": None,
        "t99_err": None,
        "t_max_s_theta_err": None,
    }
