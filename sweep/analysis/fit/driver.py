"""The fit: input checks, starting values, grid choice, and the bounded least-squares driver
(``scipy.optimize.least_squares``, trust-region reflective, x_scale="jac") with its solve budget."""

from __future__ import annotations

import math
import time

import numpy as np

from sweep.analysis.fit.data import noise_estimate
from sweep.analysis.fit.parameters import PARAMS, FitError, FitInputError, parse_free, parse_value
from sweep.analysis.fit.problem import A_RTOL_RANGE, MAX_CELLS, Problem, choose_grid, grid_error, resolve_experiments
from sweep.analysis.fit.report import FitResult, LSQResult, build_result, failed_result
from sweep.analysis.fit.start import default_x, start_values
from sweep.scene import SceneError
from sweep.units import Scales, UnitsError

MAX_GRID_ROUNDS = 3  # grid doublings at the optimum before giving up (with a warning)
MAX_SOLVES = 400  # default budget (a two-parameter fit of one curve takes 15-25)
PENALTY = 1e3  # residual of a trial point whose scene is invalid or fails (step rejected)


def fit(
    experiments,
    free,
    fixed=None,
    *,
    conditions=None,
    start=None,
    rtol=None,
    cells=None,
    scales=None,
    max_solves=MAX_SOLVES,
) -> FitResult:
    """Fit the model to one or more measured curves a(t): material parameters with standard errors.

    Method, tolerances and the meaning of the result: the ``sweep.analysis.fit`` package docstring.

    Parameters
    ----------
    experiments : sequence of str, Path, Curve or Experiment
        The data: CSV files (each with the spec file beside it, if any), curves read with
        ``read_curve``, or ``Experiment`` objects (a curve with its conditions).
    free : str or sequence of str
        The fitted parameters, e.g. ``"omega_ratio@each,k0"`` (``NAME@each``: one value per file).
    fixed : dict, optional
        {name: value} for all files: SI numbers or strings with units (``{"a_d": "0.80 mm"}``).
    conditions : dict, optional
        {"rh0": "60 %", "rh": "100 %", "kind": ..., "mu0": ..., "mu": ...} for the files that do
        not give their own.
    start : dict, optional
        {name: value} starting values of free (shared) parameters.
    rtol : float, optional
        The scene tolerance on a(t) (default: from the data noise).
    cells : int, optional
        One fixed grid instead of the one chosen per file.
    scales : Scales, optional
        eta, T, Omega_f, kB (its a_d and k0 are not used: give them in ``fixed`` or free them).
    max_solves : int, optional
        Budget of scene solves (every solve counts: start, grid choice and fit).

    Returns
    -------
    FitResult
        Values and standard errors in SI, ``covariance`` (SI, ordered as ``names``), correlation,
        residuals, warnings in words; ``as_dict()`` is the ``gelsweep fit --json`` object.

    Raises
    ------
    FitInputError
        Bad input (``CurveError`` for a data file), before any scene is solved.

    Examples
    --------
    >>> from sweep import fit
    >>> res = fit(["bead1.csv"], "omega_ratio,k0", {"a_d": "0.80 mm"},
    ...           conditions={"rh0": "60 %", "rh": "100 %"})  # doctest: +SKIP
    >>> res.values["k0"], res.stderr["k0"], res.covariance  # doctest: +SKIP
    """
    t_start = time.perf_counter()
    if not experiments:
        raise FitInputError("no data: give at least one CSV file")
    free = parse_free(free)
    fixed_g = {k: parse_value(k, v, f"--fix {k}") for k, v in (fixed or {}).items()}
    start = {k: parse_value(k, v, f"--start {k}") for k, v in (start or {}).items()}
    exps = resolve_experiments(experiments, conditions)
    free_names = [n for n, _ in free]
    for n in free_names:
        if n in fixed_g:
            raise FitInputError(
                f"{n} is both free (--free) and fixed (--fix {n} or its option); a parameter is either free or fixed"
            )
        for e in exps:
            if n in e.fixed:
                raise FitInputError(
                    f"{e.source.spec or e.curve.path}: {n} is fixed there and free (--free); a "
                    "parameter is either free or fixed"
                )
    for n in start:
        if n not in free_names:
            raise FitInputError(f"--start {n}: {n} is not free; a start value is for a parameter in --free")
    rate_given = {
        n for n in ("drying_rate", "fd_star") if n in free_names or n in fixed_g or any(n in e.fixed for e in exps)
    }
    if len(rate_given) == 2:
        raise FitInputError(
            "drying_rate and fd_star are the same evaporation limit (F_d* = rate tau/a_d); free or fix one of them"
        )
    if rate_given & set(free_names) and not any(e.kind == "drying" for e in exps):
        raise FitInputError(
            f"{(rate_given & set(free_names)).pop()} is free but no curve dries: the evaporation limit "
            "only acts in drying"
        )
    for _i, e in enumerate(exps):
        if "a_d" not in free_names and "a_d" not in fixed_g and "a_d" not in e.fixed:
            raise FitInputError(
                f"{e.curve.path}: the dry radius a_d is needed: fix it (--fix a_d=0.80mm, "
                "--a-d 0.80mm or a_d in the spec file beside the data) or free it (--free ...,a_d)"
            )
    if len({e.curve.sigma is None for e in exps}) > 1:
        raise FitInputError("some files have a sigma column and some do not; give sigma in every file or in none")
    if cells is not None:
        if not (isinstance(cells, int) and 8 <= cells <= 20000):
            raise FitInputError(f"--cells: {cells!r}; give a whole number in [8, 20000]")
    if isinstance(max_solves, bool) or not isinstance(max_solves, int) or max_solves < 1:
        raise FitInputError(f"--max-solves: {max_solves!r}; give a whole number >= 1")
    if rtol is not None:
        rtol = float(rtol)
        if not (1e-8 <= rtol <= 1e-2):
            raise FitInputError(f"--rtol: {rtol!r}; give the scene tolerance on a(t) in [1e-8, 1e-2]")
    n_points = sum(e.curve.n for e in exps)
    sc_base = scales or Scales()
    noise = float(np.median([noise_estimate(e.curve) for e in exps]))
    a_rtol = rtol if rtol is not None else float(np.clip(noise / (10.0 * math.sqrt(n_points)), *A_RTOL_RANGE))
    pb = Problem(exps, free, fixed_g, sc_base, a_rtol, cells)
    p = len(pb.slots)
    if n_points <= p:
        raise FitInputError(
            f"{n_points} points for {p} free parameters ({', '.join(pb.names)}); a fit needs more "
            "points than free parameters"
        )
    units = {nm: PARAMS[n].unit for nm, (n, _) in zip(pb.names, pb.slots)}
    # input validation that needs the material: every start scene must be a valid Scene
    x_probe = default_x(pb, start)
    for i in range(len(exps)):
        try:
            pb.scene_and_times(x_probe, i)
        except SceneError as e:
            raise FitInputError(f"{exps[i].curve.path}: {e}") from None
        except UnitsError as e:
            raise FitInputError(str(e)) from None
    notes = []
    try:
        x0, lb, ub = start_values(pb, start, notes)
    except FitError as e:
        return failed_result(f"starting values: {e}", pb, pb.names, units, t_start)
    start_vals = {nm: pb.to_value(k, x0[k]) for k, nm in enumerate(pb.names)}
    try:
        grid_err = {}
        for i, e in enumerate(exps):
            if cells is not None:
                e.cells = cells
                grid_err[i] = None
            else:
                e.cells, grid_err[i] = choose_grid(pb, x0, i)
        res, rounds, warn_grid = None, 0, []
        x = x0
        while True:
            res = least_squares_fit(pb, x, lb, ub, max_solves)
            x = res.x
            if cells is not None or res.status_code != "ok":
                break
            # the grid was chosen at the start: check it at the best fit
            worse = []
            for i, e in enumerate(exps):
                grid_err[i] = grid_error(pb, x, i, e.cells)
                if grid_err[i] > pb.a_rtol:
                    worse.append(i)
            if not worse:
                break
            rounds += 1
            if rounds > MAX_GRID_ROUNDS or any(exps[i].cells * 2 > MAX_CELLS for i in worse):
                warn_grid = [
                    f"{exps[i].label}: the grid error estimate at the best fit ({grid_err[i]:.2g}) is above "
                    f"the scene tolerance {pb.a_rtol:.2g} on {exps[i].cells} cells"
                    for i in worse
                ]
                break
            for i in worse:
                exps[i].cells *= 2
    except FitError as e:
        return failed_result(str(e), pb, pb.names, units, t_start, start_vals)
    if res.status_code == "failed":
        return failed_result(res.message, pb, pb.names, units, t_start, start_vals)
    return build_result(pb, res, x0, lb, ub, grid_err, notes + warn_grid, t_start, noise)


def least_squares_fit(pb: Problem, x0, lb, ub, max_solves):
    from scipy.optimize import least_squares

    cache = {}
    n_res = sum(e.curve.n for e in pb.exps)
    budget = {"on": True}

    def fun(x):
        if budget["on"] and pb.solves >= max_solves:  # every solve counts: start, grid and fit
            raise _Budget()
        key = x.tobytes()
        if key in cache:
            return cache[key][0]
        # the columns that leave every scene unchanged (time scale, size) are asked from the same solve
        pts, hs = pb.steps(x, lb, ub)
        try:
            base = [pb.scene_and_times(x, i)[0] for i in range(len(pb.exps))]
            cheap = [
                k
                for k, xp in enumerate(pts)
                if all(pb.scene_and_times(xp, i)[0] == base[i] for i in range(len(pb.exps)))
            ]
        except SceneError:
            cheap = []
        got = pb.evaluate([x] + [pts[k] for k in cheap])
        if got[0] is None:
            r = np.full(n_res, PENALTY)
        else:
            r = pb.residual_of(got[0])
        cache.clear()
        cache[key] = (r, {k: (None if g is None else pb.residual_of(g)) for k, g in zip(cheap, got[1:])})
        return r

    def jac(x):
        if budget["on"] and pb.solves >= max_solves:
            raise _Budget()
        key = x.tobytes()
        if key not in cache:
            fun(x)
        r0, have = cache[key]
        pts, hs = pb.steps(x, lb, ub)
        todo = [k for k in range(len(pts)) if have.get(k) is None]
        got = pb.evaluate([pts[k] for k in todo]) if todo else []
        cols = dict(have)
        for k, g in zip(todo, got):
            if g is None:
                # the forward point is invalid: a backward difference
                xp = np.array(x, dtype=float)
                xp[k] -= hs[k]
                g2 = pb.evaluate([xp])[0]
                if g2 is None:
                    raise FitError(
                        f"no valid scene on either side of {pb.names[k]} at the current point: "
                        + (pb.failures[-1] if pb.failures else "")
                    )
                cols[k] = pb.residual_of(g2)
                hs[k] = -hs[k]
            else:
                cols[k] = pb.residual_of(g)
        J = np.empty((r0.size, len(pts)))
        for k in range(len(pts)):
            J[:, k] = (cols[k] - r0) / hs[k]
        return J

    state = {}

    def jac_kept(x):
        J = jac(x)
        state["x"], state["J"] = x.copy(), J
        return J

    try:
        r = least_squares(
            fun,
            x0,
            jac=jac_kept,
            bounds=(lb, ub),
            x_scale="jac",
            method="trf",
            ftol=1e-10,
            xtol=1e-8,
            gtol=1e-10,
            max_nfev=10**6,
        )
    except _Budget:
        budget["on"] = False  # the last accepted point (or the start), evaluated past the budget
        xb = state.get("x", x0)
        rb = fun(xb)
        Jb = state["J"] if "J" in state else jac_kept(x0)
        return LSQResult(
            xb,
            rb,
            Jb,
            np.zeros(len(x0), int),
            0,
            0,
            "not_converged",
            f"stopped after {max_solves} scene solves before converging (the values are the last accepted point)",
        )
    if not np.all(np.isfinite(r.fun)) or np.all(r.fun == PENALTY):
        return LSQResult(
            r.x,
            r.fun,
            r.jac,
            r.active_mask,
            r.nfev,
            r.njev,
            "failed",
            "no valid scene near the start: " + (pb.failures[-1] if pb.failures else ""),
        )
    J = state["J"] if state.get("x") is not None and np.array_equal(state["x"], r.x) else jac_kept(r.x)
    return LSQResult(r.x, r.fun, J, r.active_mask, r.nfev, r.njev, "ok" if r.status > 0 else "not_converged", r.message)


class _Budget(Exception):
    pass
