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

from .driver import TIME_COURSE, a_at_ladder, method_of, run_quasi_static, solve_on_grid
from .fields import FIELD_TRACE_ROWS
from .physics import drying_peclet, quasi_static_error, skin_front_radius
from .policy import DEFAULT_POLICY, Policy
from .schemes import solve_paper


def time_tolerance(scene, policy: Policy = DEFAULT_POLICY) -> float:
    """The time-integration tolerance: rtol for one grid as asked and for fast drying
    (Pe >= pe_loose_time), rtol * time_tol_factor otherwise (solver.policy: why)."""
    if scene.cells is not None or (drying_peclet(scene) or 0.0) >= policy.pe_loose_time:
        return scene.rtol
    return scene.rtol * policy.time_tol_factor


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
) -> dict:
    """Solve on N, 2N, 4N, ... until the error estimate of every one of done_keys (default: the
    targets; estimates are made for all targets) is below rtol, or max_cells.

    The estimate of each target: |x_2N - x_N| / (r**2 - 1) of the last pair, or from three levels
    on the change of the extrapolated value between the last two pairs when that is smaller
    (solver.policy: why both are upper bounds when converging)."""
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
            errs[k] = abs(fine[k] - coarse[k]) / richardson_div(coarse, fine)
            if extrap_prev is not None and extrap_prev.get(k) is not None:
                errs[k] = min(errs[k], abs(x - extrap_prev[k]))
        done = all(errs[k] is None or errs[k] <= scene.rtol * abs(extrap[k]) for k in done_keys)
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


def ladder_result(scene, lad: dict, targets, policy: Policy, done_keys=None) -> dict:
    """The finest level's dict with the extrapolated values, estimates and the ladder's totals."""
    levels, extrap, errs, done = lad["levels"], lad["extrap"], lad["errs"], lad["done"]
    out = dict(levels[-1])
    if len(levels) >= 2 and out["status_code"] == 0:
        for k in policy.extrapolated:
            out[k] = extrap[k]
        for k in targets:
            out[k + "_err"] = errs[k]
        out["a_at"], out["a_at_err"] = a_at_ladder(levels[-2], levels[-1], lad["tol"], lad["times"])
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
        ladder(solve, scene, tol, n1, targets, policy, peak_drop=policy.peak_drop, times=(), r_skin=r_skin),
        targets,
        policy,
    )
    for k in ("wall_s", "steps", "rhs_evals", "rejected"):
        peak[k] += sum(p[k] for p in pilots)
    timec = ladder_result(
        scene,
        ladder(solve, scene, tol, policy.time_first_grid, reported, policy, done_keys=time_targets),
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
        for k in policy.targets:
            out.setdefault(k + "_err", None)
        out.setdefault("extrapolated", False)
        out.setdefault("resolved", -1)
        out["warnings"] = tolerance_warnings(scene, out, policy)  # 2.704 at F_d* = 1e4 (converged 2.930): say so
        return out
    if uses_quasi_static(scene, trace_rows, policy):
        return run_quasi_static(scene, policy)
    if scene.cells is not None:
        out = solve(scene, scene.cells, tol, trace_rows=trace_rows)
        out["levels"] = [scene.cells]
        for k in policy.targets:
            out[k + "_err"] = None
        out["extrapolated"] = False
        out["resolved"] = -1  # one grid as asked: no error estimate
        out["warnings"] = tolerance_warnings(scene, out, policy)
        return out
    if splits(scene, trace_rows, policy):
        return run_split(solve, scene, tol, policy)
    done = policy.targets + policy.time_targets
    reported = policy.targets + policy.time_reported
    lad = ladder(solve, scene, tol, first_grid(scene, policy), reported, policy, trace_rows=trace_rows, done_keys=done)
    out = ladder_result(scene, lad, reported, policy, done_keys=done)
    if trace_rows and "trace" not in out:
        out["trace"] = solve(scene, out["cells"], tol, trace_rows=trace_rows)["trace"]
    out["warnings"] = tolerance_warnings(scene, out, policy)
    return out
