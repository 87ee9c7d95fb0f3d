"""The resolution rules: which grids to solve a scene on, how to combine them, when to stop.

Every rule takes the numerics ``policy`` (solver.policy.Policy: the calibrated constants and their
reasons) and, where it solves, a ``solve`` callable with the signature of
solver.driver.solve_on_grid without its policy:

    solve(scene, cells, tol, *, trace_rows=0, peak_drop=0.0, times=None, r_skin=None) -> dict

returning at least status_code, cells, the policy's extrapolated keys (None when missing), a_at,
a0, a_eq, a_final, t_final, message, wall_s, steps, rhs_evals and rejected; a test can drive the
ladder with a synthetic solve (tests/sweep/test_resolution.py).  ``run`` is run_scene: the
paper's scheme, the quasi-static shortcut, one fixed grid, the grid ladder, or (fast drying) the
split into a peak ladder on the skin grid and a time-course ladder.  docs/numerics.md
"Resolution policy" has the measurements.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .driver import TIME_COURSE, a_at_ladder, method_of, run_quasi_static, solve_on_grid
from .fields import FIELD_TRACE_ROWS
from .physics import drying_peclet, quasi_static_error, skin_front_radius
from .policy import DEFAULT_POLICY, Policy
from .schemes import solve_paper


def time_tolerance(scene, policy: Policy = DEFAULT_POLICY, free: bool = False) -> float:
    """The time-integration tolerance: rtol for one grid as asked and for fast drying
    (Pe >= pe_loose_time), rtol * time_tol_factor_free for swelling and free drying (or
    ``free``: a drying scene whose time course runs mostly after the release, time_regime),
    rtol * time_tol_factor otherwise (solver.policy: why)."""
    if scene.cells is not None or (drying_peclet(scene) or 0.0) >= policy.pe_loose_time:
        return scene.rtol
    if free or _free_scene(scene):
        return scene.rtol * policy.time_tol_factor_free
    return scene.rtol * policy.time_tol_factor


def _free_scene(scene) -> bool:
    """Swelling or free drying: no evaporation-limited phase to speak of."""
    return scene.mu > scene.mu0 or math.isinf(scene.fd_star)


def resolve(scene, policy: Policy = DEFAULT_POLICY):
    """(method name, method code, time-integration tolerance) for a scene."""
    method, code = method_of(scene)
    return method, code, time_tolerance(scene, policy)


def _round_cells(n: float, policy: Policy) -> int:
    """n rounded up to a multiple of 8 in [min_cells, max_cells/2]."""
    n = int(math.ceil(n / 8.0 - 1e-9)) * 8
    return max(policy.min_cells, min(policy.max_cells // 2, n))


def first_grid(scene, policy: Policy = DEFAULT_POLICY) -> int:
    """First grid of the ladder: grid_c Pe**grid_q (rtol/1e-3)**-0.5 (base_cells without a finite
    drying limit), rounded up to a multiple of 8 in [min_cells, max_cells/2]."""
    pe = drying_peclet(scene)
    n = policy.base_cells if pe is None else policy.grid_c * pe**policy.grid_q * (scene.rtol / 1e-3) ** -0.5
    return _round_cells(n, policy)


def skin_first_grid(scene, policy: Policy = DEFAULT_POLICY) -> int:
    """First grid of the skin peak ladder: skin_c Pe**grid_q (rtol/1e-3)**-0.5, rounded up to a
    multiple of 8 in [min_cells, max_cells/2]."""
    n = policy.skin_c * drying_peclet(scene) ** policy.grid_q * (scene.rtol / 1e-3) ** -0.5
    return _round_cells(n, policy)


def next_cells(cells: int, policy: Policy):
    """The ladder's next grid: 2N, or max_cells as a last, shorter step when 2N would pass it and
    max_cells >= last_ratio_min N (Richardson with r = max_cells/N); None at the end."""
    if 2 * cells <= policy.max_cells:
        return 2 * cells
    last = (policy.max_cells // 8) * 8
    return last if last >= policy.last_ratio_min * cells else None


def richardson_div(coarse: dict, fine: dict) -> float:
    """r**2 - 1 for the refinement ratio r = N_fine / N_coarse (3 for the usual doubling)."""
    r = fine["cells"] / coarse["cells"]
    return r * r - 1.0


def order2_grid(scene, policy: Policy = DEFAULT_POLICY, skin: bool = False) -> int:
    """The coarsest grid of a pair whose grid term is taken at order 2 (grid_term): the ladder's
    first grid (first_grid, or skin_first_grid for the skin ladder) at rtol = policy.order2_rtol;
    0 without a finite drying limit (free drying and swelling start at base_cells at every rtol)."""
    pe = drying_peclet(scene)
    if pe is None:
        return 0
    c = policy.skin_c if skin else policy.grid_c
    return _round_cells(c * pe**policy.grid_q * (policy.order2_rtol / 1e-3) ** -0.5, policy)


def grid_term(policy: Policy, key: str, coarse: dict, fine: dict, n_order2: int = 0) -> float:
    """The grid part of a pair's error estimate of the extrapolated value: |x_rN - x_N| / (r**2 - 1)
    (for an error C N**-p it bounds the extrapolation's error where r**p >= (r**2 + 1)/2: p >= 1.32
    at r = 2), or r times that, the bound for any order p >= 1, for the keys of policy.any_order (t50) and
    for every key of a pair whose coarse grid is below ``n_order2`` (order2_grid: not yet at order
    2); solver.policy: why."""
    d = abs(fine[key] - coarse[key]) / richardson_div(coarse, fine)
    if key in policy.any_order or coarse["cells"] < n_order2:
        d *= fine["cells"] / coarse["cells"]
    return d


def extrapolate(coarse: dict, fine: dict, key: str):
    """Richardson value (order 2) of one observable from grids N and r N (r = 2, or less for a
    last level at max_cells); None if missing."""
    xc, xf = coarse.get(key), fine.get(key)
    if xc is None or xf is None:
        return None
    return xf + (xf - xc) / richardson_div(coarse, fine)


def ladder(
    solve,
    scene,
    tol: float,
    cells: int,
    targets,
    policy: Policy,
    trace_rows: int = 0,
    peak_drop: float = 0.0,
    times=None,
    done_keys=None,
    r_skin=None,
    a_target: bool = False,
    n_order2: int = 0,
) -> dict:
    """Solve on N, 2N, 4N, ... until the error estimate of every one of done_keys (default: the
    targets; estimates are made for all targets) is below rtol, or max_cells.

    The estimate of each target: the grid term of the last pair (grid_term: |x_2N - x_N| /
    (r**2 - 1), or r times that for a key of any order and for a pair coarser than ``n_order2``),
    or from three levels on the change of the extrapolated value between the last two pairs when
    that is smaller (solver.policy: why both are upper bounds when converging), plus the
    time-integration term time_error.  ``a_target``: a(t) at the requested times is a target too
    (a_at_met)."""
    done_keys = targets if done_keys is None else done_keys
    levels = []
    extrap_prev = None
    extrap, errs, done = {}, {}, False
    while True:
        r = solve(
            scene,
            cells,
            tol,
            trace_rows=trace_rows if next_cells(cells, policy) is None else 0,
            peak_drop=peak_drop,
            times=times,
            r_skin=r_skin,
        )
        levels.append(r)
        # a protocol (stages) has its own time tolerance, the tightest of its stages' (solver.stages)
        restartable = getattr(scene, "stages", None) is None
        if (
            restartable
            and len(levels) == 1
            and r["status_code"] == 0
            and scene.rtol > tol > time_tolerance(scene, policy, True)
        ):
            if released_early(r):  # the free regime's tolerance is needed: run says so, and restarts
                return dict(levels=levels, extrap={}, errs={}, done=False, cells=cells, tol=tol, times=(), restart=True)
        if r["status_code"] != 0 or len(levels) < 2:
            if r["status_code"] != 0:
                break
            cells *= 2
            continue
        coarse, fine = levels[-2], levels[-1]
        extrap = {k: extrapolate(coarse, fine, k) for k in policy.extrapolated}
        errs = {}
        for k in targets:
            x = extrap[k]
            if x is None:
                errs[k] = None
                continue
            errs[k] = grid_term(policy, k, coarse, fine, n_order2)
            if extrap_prev is not None and extrap_prev.get(k) is not None:
                errs[k] = min(errs[k], abs(x - extrap_prev[k]))
            errs[k] += time_error(policy, k, tol, x, scene, fine)
        done = all(errs[k] is None or errs[k] <= scene.rtol * abs(extrap[k]) for k in done_keys)
        if done and a_target:
            done = a_at_met(scene, ladder_a_at(scene, coarse, fine, tol, times_of(scene, times), policy)[1], fine)
        nxt = next_cells(cells, policy)
        if done or nxt is None:
            break
        extrap_prev = extrap
        cells = nxt
    return dict(
        levels=levels,
        extrap=extrap,
        errs=errs,
        done=done,
        cells=cells,
        tol=tol,
        times=tuple(scene.times if times is None else times),
    )


def t_max_error(scene, coarse: dict, fine: dict, tol: float, policy: Policy):
    """Error estimate of t_max_s_theta, the fine grid's own (not extrapolated: the time of a flat
    maximum does not converge smoothly): |t_2N - t_N| / (r - 1), a bound of the fine grid's error
    for any convergence order >= 1, plus the time term c sqrt(tol) t_max (solver.policy: the time
    of a maximum moves like the square root of the value's error); None without both values."""
    tc, tf = coarse.get("t_max_s_theta"), fine.get("t_max_s_theta")
    if tc is None or tf is None:
        return None
    r = fine["cells"] / coarse["cells"]
    c = dict(policy.time_err_c)["t_max_s_theta"][time_regime(scene, tol, fine)]
    return abs(tf - tc) / (r - 1.0) + c * math.sqrt(tol) * abs(tf)


LIMITED, FREE, FAST = 0, 1, 2


def time_regime(scene, tol: float, level: dict | None = None) -> int:
    """Which of solver.policy.time_err_c's constants applies: FAST where the time tolerance is
    rtol itself, FREE for swelling and free drying and for a drying scene whose ``level`` (a
    solve's result) released the limit before t50 (the time course runs mostly free), LIMITED
    for evaporation-limited drying."""
    if tol >= scene.rtol:
        return FAST
    if _free_scene(scene) or released_early(level):
        return FREE
    return LIMITED


def released_early(level: dict | None) -> bool:
    """The limit released before t50: most of the change is free diffusion (small pairs with a
    limit: at mu* -4.3e3 -> -5e3, F_d* = 1e3, t_c = 3.4e-6 against t50 = 7.1e-6 and t99 = 8e-5)."""
    if not level:
        return False
    tc, t50 = level.get("t_crossover"), level.get("t50")
    return tc is not None and t50 is not None and tc < t50


def time_error(policy: Policy, key: str, tol: float, x, scene, level: dict | None = None) -> float:
    """The time-integration part of an error estimate: c tol**q |x| (|x| the value; for a_at the
    size change |a0 - a_eq|), c = time_err_c[key][time_regime], q = time_err_q[key] (1 unless
    listed; solver.policy: the calibration); 0 for a key without constants."""
    c = dict(policy.time_err_c).get(key)
    if c is None:
        return 0.0
    return c[time_regime(scene, tol, level)] * tol ** dict(policy.time_err_q).get(key, 1.0) * abs(x)


def times_of(scene, times):
    return tuple(scene.times if times is None else times)


def ladder_a_at(scene, coarse: dict, fine: dict, tol: float, times, policy: Policy):
    """(a_at, a_at_err) of the ladder's two finest levels: solver.driver.a_at_ladder (Richardson,
    the grid term and the step control's own part) plus time_error on |a0 - a_eq| at t > 0."""
    vals, errs = a_at_ladder(coarse, fine, tol, times)
    span = abs(fine["a0"] - fine["a_eq"])
    dt = time_error(policy, "a_at", tol, span, scene, fine)
    errs = [None if e is None else (e + dt if t > 0.0 else e) for t, e in zip(times, errs)]
    return vals, errs


def a_at_met(scene, a_errs, level: dict) -> bool:
    """Does a(t) meet rtol at every requested time: a_at_err <= rtol |a0 - a_eq| (the measure of
    the benchmark, docs/numerics.md "Error estimates")?  A missing estimate does not meet it."""
    span = abs(level["a0"] - level["a_eq"])
    return all(e is not None and e <= scene.rtol * span for e in a_errs)


def ladder_result(scene, lad: dict, targets, policy: Policy, done_keys=None) -> dict:
    """The finest level's dict with the extrapolated values, estimates and the ladder's totals."""
    levels, extrap, errs, done = lad["levels"], lad["extrap"], lad["errs"], lad["done"]
    out = dict(levels[-1])
    if len(levels) >= 2 and out["status_code"] == 0:
        for k in policy.extrapolated:
            out[k] = extrap[k]
        for k in targets:
            out[k + "_err"] = errs[k]
        out["a_at"], out["a_at_err"] = ladder_a_at(scene, levels[-2], levels[-1], lad["tol"], lad["times"], policy)
        out["t_max_s_theta_err"] = t_max_error(scene, levels[-2], levels[-1], lad["tol"], policy)
        out["extrapolated"] = True
        out["resolved"] = 1 if done else 0
        if not done:
            out["message"] = (
                f"{out['message']}; the error estimate is above rtol = {scene.rtol:g} at the finest grid "
                f"({lad['cells']} cells): "
                + ", ".join(
                    f"{k} ~ {errs[k] / abs(extrap[k]):.2g} relative"
                    for k in (done_keys or targets)
                    if errs[k] is not None and extrap[k]
                )
            )
    else:
        for k in targets:
            out[k + "_err"] = None
        out["t_max_s_theta_err"] = None
        out["extrapolated"] = False
        out["resolved"] = -1
    out["levels"] = [lv["cells"] for lv in levels]
    for k in ("wall_s", "steps", "rhs_evals", "rejected"):
        out[k] = sum(lv[k] for lv in levels)
    return out


def tolerance_warnings(scene, out: dict, policy: Policy = DEFAULT_POLICY) -> list:
    """Why a result falls short of ``scene.rtol``, one line each; empty exactly when resolved == 1.

    Every path of run that can return without meeting rtol says so here (and in ``resolved``):
    one grid as asked (``cells`` given, or ``grid = "paper"``: no estimate, the values are those
    of that grid), the ladder stopped at max_cells above rtol, a failed scene.  The quasi-static
    shortcut meets rtol by its calibrated estimate (resolved = 1): measured against the full
    ladder at F_d* = 1e-2 and 1e-1, max_s_theta within 1.3e-6 and 2.6e-5, t50, t99 and
    t_crossover within 2.6e-6."""
    resolved, rtol = out.get("resolved"), scene.rtol
    if resolved == 1:
        return []
    if out.get("status_code", 0) != 0:
        return [
            f"no error estimate: the scene did not finish (status {out.get('status')}), so rtol = {rtol:g} is not met"
        ]
    if resolved == 0:
        over = [
            f"{k} ~ {out[k + '_err'] / abs(out[k]):.2g}"
            for k in policy.targets + policy.time_targets
            if out.get(k + "_err") is not None and out.get(k) and out[k + "_err"] > rtol * abs(out[k])
        ]
        span = abs(out.get("a0", 0.0) - out.get("a_eq", 0.0))
        over += [
            f"a_at(t = {t:g}) ~ {e / span:.2g} of |a0 - a_eq|"
            for t, e in zip(scene.times, out.get("a_at_err") or [])
            if span > 0.0 and (e is None or e > rtol * span)
        ]
        finest = f"{max(out['levels'])} cells" + (
            f", time course {max(out['time_levels'])} cells" if out.get("time_levels") else ""
        )
        return [
            f"does not meet rtol = {rtol:g}: the grid ladder stopped at its finest grid ({finest}; max_cells = "
            f"{policy.max_cells}) with relative error estimates " + (", ".join(over) if over else "above rtol")
        ]
    if scene.grid == "paper":
        return [
            f"rtol = {rtol:g} is not checked: grid = paper is one grid of {out['cells']} cells (the paper's "
            "Eulerian scheme), no error estimate, values of that grid (they differ from the converged ones: "
            "docs/numerics.md); rtol sets only its time-step tolerance"
        ]
    if scene.cells is not None:
        return [
            f"rtol = {rtol:g} is not checked: cells = {scene.cells} asks for one grid, no error estimate; "
            "rtol sets only the time-step tolerance (leave cells unset for the grid ladder)"
        ]
    return [f"rtol = {rtol:g} is not checked: no error estimate"]


def skin_radius(solve, scene, tol: float, policy: Policy):
    """(r_skin, pilots): r_skin of the peak ladder's skin grid from two pilot peak runs on
    skin_pilot_cells cells (fewer at loose rtol), or None if a pilot did not stop at the peak (the
    peak ladder then uses scene.grid); pilots: their result dicts (for the cost totals)."""
    r_skin, pilots = None, []
    # skin_pilot_cells, or half the first skin grid when that is smaller (solver.policy: why)
    cells = max(policy.min_cells, min(policy.skin_pilot_cells, 8 * math.ceil(skin_first_grid(scene, policy) / 16.0)))
    for _ in range(2):
        p = solve(scene, cells, tol, peak_drop=policy.peak_drop, times=(), r_skin=r_skin)
        pilots.append(p)
        if p["status_code"] != 0 or p["stopped"] != "peak":
            return None, pilots
        r = 1.0 - policy.skin_margin * (1.0 - skin_front_radius(p["a0"], p["a_stop"], p["a_eq"]))
        r_skin = min(max(r, policy.skin_r_range[0]), policy.skin_r_range[1])
    return r_skin, pilots


def splits(scene, trace_rows: int, policy: Policy) -> bool:
    """Fast drying (Pe >= pe_split) on the grid ladder: the peak and the time course get ladders of
    their own (run_split); a trace asks for one full run, so it keeps the single ladder."""
    return scene.drying and not trace_rows and (drying_peclet(scene) or 0.0) >= policy.pe_split


def run_split(solve, scene, tol: float, policy: Policy) -> dict:
    """Fast drying: the peak ladder (runs stopped at the peak, on the skin grid) plus the
    time-course ladder (full runs on scene.grid)."""
    r_skin, pilots = skin_radius(solve, scene, tol, policy) if scene.grid == "clustered" else (None, [])
    n1 = first_grid(scene, policy) if r_skin is None else skin_first_grid(scene, policy)
    targets, reported, time_targets = policy.targets, policy.time_reported, policy.time_targets
    peak = ladder_result(
        scene,
        ladder(
            solve,
            scene,
            tol,
            n1,
            targets,
            policy,
            peak_drop=policy.peak_drop,
            times=(),
            r_skin=r_skin,
            n_order2=order2_grid(scene, policy, skin=r_skin is not None),
        ),
        targets,
        policy,
    )
    for k in ("wall_s", "steps", "rhs_evals", "rejected"):
        peak[k] += sum(p[k] for p in pilots)
    timec = ladder_result(
        scene,
        ladder(
            solve,
            scene,
            tol,
            policy.time_first_grid,
            reported,
            policy,
            done_keys=time_targets,
            a_target=bool(scene.times),
        ),
        reported,
        policy,
        done_keys=time_targets,
    )
    out = dict(peak)
    for k in TIME_COURSE + ("a_at", "a_at_err"):
        out[k] = timec[k]
    out["min_J"] = min(peak["min_J"], timec["min_J"])
    if peak.get("stopped") == "peak":
        # a re-engagement after the peak stop would only be seen by the full (coarse) runs; without
        # one, the last release is the first, t_crossover, at the peak ladder's accuracy
        out["recaps"] = timec["recaps"]
        out["t_crossover_last"] = out["t_crossover"] if timec["recaps"] == 0 else timec["t_crossover_last"]
    for k in reported:
        out[k + "_err"] = timec.get(k + "_err")
    out["time_levels"] = timec["levels"]
    out["time_resolved"] = timec["resolved"]
    out["r_skin"] = r_skin
    if r_skin is not None:
        out["grid"] = "skin+" + scene.grid  # the peak ladder on the skin grid, the time course on scene.grid
    if peak["resolved"] >= 0 and timec["resolved"] >= 0:
        out["resolved"] = min(peak["resolved"], timec["resolved"])  # as the single ladder: targets and t99
    for k in ("wall_s", "steps", "rhs_evals", "rejected"):
        out[k] = peak[k] + timec[k]
    if timec["status_code"] != 0 and out["status_code"] == 0:
        out["status"], out["status_code"], out["message"] = timec["status"], timec["status_code"], timec["message"]
    elif out["status_code"] == 0:
        out["message"] = (
            "stress peak and t_crossover from runs stopped once final; time course from runs to "
            "equilibrium"
            + ("" if timec["resolved"] == 1 else f" (its error estimate is above rtol: {timec['message']})")
        )
        if peak["resolved"] != 1:
            out["message"] = peak["message"] + "; " + out["message"]
    out["warnings"] = tolerance_warnings(scene, out, policy)
    return out


def _snap_kw(scene) -> dict:
    """The snapshot request of a one-grid run with a(t) times (fixed_grid_a_at): the state at
    each requested time t > 0, sorted."""
    times = sorted({float(t) for t in scene.times if t > 0.0})
    return {"fields_at": times} if times else {}


def fixed_grid_a_at(scene, out: dict) -> dict:
    """a(t) of one grid from the cell-volume dense output (kernels.solve._snapshot: the
    per-cell monotone Hermite of the volumes, summed to the surface face, a = (3 v_N)**(1/3))
    instead of the monotone Hermite of a(t) itself: on the long late steps of a fixed grid the
    latter is off by up to 3e-3 of |a0 - a_eq| where the former stays within 2e-4
    (tests/sweep/test_error_estimates.py).  Up to t_final and a0 at t <= 0 as before; after
    t_final the run's a_eq.  The snapshot arrays are dropped (no fields were asked for)."""
    out = dict(out)  # a fields run keeps its snapshots in the caller's list (with_snapshots)
    snap_t, snap_v = out.pop("snap_t", None), out.pop("snap_v", None)
    out.pop("R_f", None)
    if snap_t is None or out.get("a_at") is None:
        return out
    a_of = {float(t): float(np.cbrt(3.0 * v[-1])) for t, v in zip(snap_t, snap_v) if np.isfinite(v[-1])}
    lo, hi = min(out["a0"], out["a_eq"]), max(out["a0"], out["a_eq"])
    t_final = out.get("t_final")
    out["a_at"] = [
        a if (a is None or t_final is None or t <= 0.0 or t > t_final or t not in a_of) else min(hi, max(lo, a_of[t]))
        for t, a in zip(scene.times, out["a_at"])
    ]
    return out


def uses_quasi_static(scene, trace_rows: int = 0, policy: Policy = DEFAULT_POLICY) -> bool:
    """run takes the closed-form quasi-static model: method auto on the grid ladder (no cells, no
    trace, not the paper's grid) where qs_safety times its error estimate is below rtol."""
    if scene.grid == "paper" or scene.method != "auto" or scene.cells is not None or trace_rows:
        return False
    e = quasi_static_error(scene, policy)
    return e is not None and policy.qs_safety * e <= scene.rtol


def cost_hint(scene, policy: Policy = DEFAULT_POLICY) -> float:
    """Relative cost of a scene for scheduling (longest first): the finest grid of a two-level
    ladder, squared (the drying front crosses every cell, and each step costs N); for fast drying
    the skin peak ladder's plus the time-course ladder's."""
    if scene.cells is not None:
        return float(scene.cells) ** 2
    if scene.grid == "clustered" and (drying_peclet(scene) or 0.0) >= policy.pe_split:
        # skin peak ladder + the time-course ladder (three levels from time_first_grid)
        return float(2 * skin_first_grid(scene, policy)) ** 2 + float(4 * policy.time_first_grid) ** 2
    return float(2 * first_grid(scene, policy)) ** 2


def solve_with(policy: Policy):
    """The ``solve`` of the rules above: solver.driver.solve_on_grid with this policy."""
    return functools.partial(solve_on_grid, policy=policy)


def with_snapshots(solve, fields_at, runs: list, trace_rows: int):
    """``solve`` with state snapshots at fields_at and a trace of trace_rows in every full run
    (peak_drop = 0), each result appended to ``runs`` (solver.fields takes the finest two).  A
    trace on every level costs only its rows' writes, and spares the ladder a repeated finest run
    for the trace."""

    def snap_solve(scene, cells, tol, **kw):
        if kw.get("peak_drop", 0.0) > 0.0:
            return solve(scene, cells, tol, **kw)
        kw["trace_rows"] = max(kw.get("trace_rows", 0), trace_rows)
        kw.pop("fields_at", None)  # the fields' times (they include a fixed grid's a(t) times)
        r = solve(scene, cells, tol, fields_at=fields_at, **kw)
        runs.append(r)
        return r

    return snap_solve


def run(scene, trace_rows: int = 0, policy: Policy = DEFAULT_POLICY, solve=None, fields_at=None) -> dict:
    """run_scene (sweep.scene): solve one scene as the policy says; ``solve`` defaults to
    solve_with(policy).  ``fields_at`` (sorted times): the full model (a trace asked for too, so
    never the quasi-static shortcut nor the split ladder), and the result's ``field_runs`` holds
    the full runs with their state snapshots, in order (solver.fields)."""
    solve = solve_with(policy) if solve is None else solve
    if fields_at is not None:
        runs = []
        rows = max(trace_rows, FIELD_TRACE_ROWS)
        out = run(scene, rows, policy, with_snapshots(solve, fields_at, runs, rows))
        out["field_runs"] = runs
        return out
    tol = time_tolerance(scene, policy)
    if scene.grid == "paper":
        # the paper's uniformly stretched Eulerian grid, for comparison with its figures: one grid,
        # no extrapolation (its values depend on the grid; docs/numerics.md)
        out = solve_paper(scene, scene.cells or policy.paper_cells, rtol=scene.rtol)
        out.setdefault("levels", [out["cells"]])
        out.setdefault("a_at", [None] * len(scene.times))  # the paper grid does not report a(t)
        out.setdefault("a_at_err", [None] * len(scene.times))
        for k in policy.targets + ("t_max_s_theta",):
            out.setdefault(k + "_err", None)
        out.setdefault("extrapolated", False)
        out.setdefault("resolved", -1)
        out["warnings"] = tolerance_warnings(scene, out, policy)  # 2.704 at F_d* = 1e4 (converged 2.930): say so
        return out
    if uses_quasi_static(scene, trace_rows, policy):
        out = run_quasi_static(scene, policy)
        # the calibrated estimate qs_c F_d*/D is a fit (+- 2 %): reported with qs_err_margin
        for k in ("max_s_theta_err", "t_crossover_err"):
            out[k] *= policy.qs_err_margin
        return out
    if scene.cells is not None:
        out = fixed_grid_a_at(scene, solve(scene, scene.cells, tol, trace_rows=trace_rows, **_snap_kw(scene)))
        out["levels"] = [scene.cells]
        for k in policy.targets + ("t_max_s_theta",):
            out[k + "_err"] = None
        out["extrapolated"] = False
        out["resolved"] = -1  # one grid as asked: no error estimate
        out["warnings"] = tolerance_warnings(scene, out, policy)
        return out
    if splits(scene, trace_rows, policy):
        return run_split(solve, scene, tol, policy)
    done = policy.targets + policy.time_targets
    reported = policy.targets + policy.time_reported

    def run_ladder(tol):
        return ladder(
            solve,
            scene,
            tol,
            first_grid(scene, policy),
            reported,
            policy,
            trace_rows=trace_rows,
            done_keys=done,
            a_target=bool(scene.times),
            n_order2=order2_grid(scene, policy),
        )

    lad = run_ladder(tol)
    first = None
    if lad.get("restart"):
        # the time course runs mostly after the release (time_regime): the free regime's tolerance
        first, tol = lad["levels"][0], time_tolerance(scene, policy, free=True)
        lad = run_ladder(tol)
    out = ladder_result(scene, lad, reported, policy, done_keys=done)
    if first is not None:
        for k in ("wall_s", "steps", "rhs_evals", "rejected"):
            out[k] += first[k]
    if trace_rows and "trace" not in out:
        out["trace"] = solve(scene, out["cells"], tol, trace_rows=trace_rows)["trace"]
    out["warnings"] = tolerance_warnings(scene, out, policy)
    return out
