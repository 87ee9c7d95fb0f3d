"""The fit's result: ``FitResult`` (values, standard errors, covariance and correlation in SI, warnings
in words, the model at the best fit) built from the optimum and its Jacobian."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from sweep.analysis.fit.parameters import PARAMS
from sweep.analysis.fit.problem import Problem
from sweep.analysis.fit.uncertainty import NULL_COMPONENT, covariance

CORR_WARN = 0.99


@dataclass
class FitResult:
    """The result of :func:`fit`: best-fit values with standard errors, covariance and correlation,
    residuals and bookkeeping.

    Attributes
    ----------
    status : str
        "ok", "not_converged" (the solve budget ran out) or "failed" (``message`` says why).
    names : list of str
        The free parameters (``NAME@label`` for one value per file), in the order of every table.
    values, stderr, units : dict
        {name: value}, {name: standard error or None}, {name: SI unit}: values in SI.
    covariance : numpy.ndarray or None
        (p, p) covariance of ``values`` in their SI units, ordered as ``names``; NaN where it
        cannot be estimated (a parameter the data do not determine); None for a failed fit.
        ``stderr`` is the square root of its diagonal.
    correlation : dict
        {name: {name: r}} (None where it cannot be estimated).
    rms : float or None
        Residual RMS in m.
    warnings : list of str
        In words: strong correlations, a rank-deficient Jacobian, a parameter at a bound, chi^2
        inconsistent with the given sigma, grid error at the optimum above the tolerance.

    Notes
    -----
    ``as_dict()`` is the ``gelsweep fit --json`` object; ``curves`` (data and model per file, for
    plots) is not in it.

    Examples
    --------
    >>> res = fit(["bead1.csv"], "omega_ratio,k0", {"a_d": "0.80 mm"})  # doctest: +SKIP
    >>> i = res.names.index("k0")  # doctest: +SKIP
    >>> res.covariance[i, i] ** 0.5 == res.stderr["k0"]  # doctest: +SKIP
    True
    """

    status: str
    message: str
    names: list
    values: dict
    stderr: dict
    units: dict
    correlation: dict
    rms: float | None
    solves: int
    wall_s: float
    warnings: list
    start: dict = field(default_factory=dict)
    bounds: dict = field(default_factory=dict)
    at_bound: dict = field(default_factory=dict)
    chi2: float | None = None
    dof: int | None = None
    stderr_from: str = "residual variance"
    singular_values: list = field(default_factory=list)
    tolerance: dict = field(default_factory=dict)
    experiments: list = field(default_factory=list)
    fixed: dict = field(default_factory=dict)
    nfev: int = 0
    njev: int = 0
    curves: list = field(default_factory=list)  # per experiment: data and model (for plots); not in as_dict
    # (p, p) in the SI units of values, ordered as names; NaN where it cannot be estimated
    covariance: np.ndarray | None = None

    def covariance_dict(self) -> dict:
        """The covariance as {name: {name: cov}} in SI (None where it cannot be estimated)."""
        if self.covariance is None:
            return {}
        c = np.asarray(self.covariance, dtype=float)
        return {
            a: {b: (None if not np.isfinite(c[i, j]) else float(c[i, j])) for j, b in enumerate(self.names)}
            for i, a in enumerate(self.names)
        }

    def as_dict(self) -> dict:
        """The ``--json`` object: params {name: {value, stderr, unit, start, bounds, at_bound}}, correlation
        {name: {name: r}} (null where it cannot be estimated), rms [m], solves, wall_s, status, warnings, ..."""
        params = {
            n: {
                "value": self.values.get(n),
                "stderr": self.stderr.get(n),
                "unit": self.units[n],
                "start": self.start.get(n),
                "bounds": self.bounds.get(n),
                "at_bound": self.at_bound.get(n),
            }
            for n in self.names
        }
        return {
            "params": params,
            "correlation": self.correlation,
            "covariance": self.covariance_dict(),
            "rms": self.rms,
            "rms_unit": "m",
            "solves": self.solves,
            "wall_s": self.wall_s,
            "status": self.status,
            "message": self.message,
            "warnings": list(self.warnings),
            "chi2": self.chi2,
            "dof": self.dof,
            "stderr_from": self.stderr_from,
            "singular_values": self.singular_values,
            "tolerance": self.tolerance,
            "experiments": self.experiments,
            "fixed": self.fixed,
            "nfev": self.nfev,
            "njev": self.njev,
        }


def failed_result(message, problem, names, units, t0, start=None):
    return FitResult(
        status="failed",
        message=message,
        names=names,
        values={},
        stderr={},
        units=units,
        correlation={},
        rms=None,
        solves=problem.solves if problem else 0,
        wall_s=time.perf_counter() - t0,
        warnings=[],
        start=start or {},
    )


@dataclass
class LSQResult:
    """What the least-squares driver hands to build_result: the optimum and its Jacobian."""

    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray
    active_mask: np.ndarray
    nfev: int
    njev: int
    status_code: str
    message: str


def build_result(pb: Problem, res: LSQResult, x0, lb, ub, grid_err, notes, t_start, noise) -> FitResult:
    names = pb.names
    p = len(names)
    n = res.fun.size
    dof = n - p
    J = res.jac
    r = res.fun
    warnings = list(notes)
    # covariance in the fitting coordinates (ln p; chi and t_offset linear): fit.covariance
    cv = covariance(J, r, dof, sigma_given=pb.weighted, rank_tol=pb.diff_step)
    rank_tol = pb.diff_step  # the relative accuracy of the finite-difference columns
    s, cov, chi2 = cv.singular_values, cv.matrix, cv.chi2
    smax = s[0] if s.size else 0.0
    stderr_from = "sigma (chi^2 not rescaled)" if pb.weighted else "residual variance"
    undetermined = set(cv.undetermined)
    for sv, v in cv.null_vectors:
        combo = " ".join(f"{c:+.2f} {_coord(pb, k)}" for k, c in enumerate(v) if abs(c) > NULL_COMPONENT)
        warnings.append(
            f"the Jacobian is rank deficient: singular value {sv:.2g} of {smax:.2g} (column-scaled; "
            f"below {rank_tol:.1g}, the accuracy of its finite differences): the combination "
            f"{combo} is not determined by the data"
        )
    sig = np.sqrt(np.maximum(np.diag(cov), 0.0))
    values, stderr, start, bounds, at_bound = {}, {}, {}, {}, {}
    for k, nm in enumerate(names):
        v = pb.to_value(k, res.x[k])
        values[nm] = v
        start[nm] = pb.to_value(k, x0[k])
        bounds[nm] = [pb.to_value(k, lb[k]), pb.to_value(k, ub[k])]
        at_bound[nm] = bool(res.active_mask[k] != 0)
        if k in undetermined or not np.isfinite(sig[k]):
            stderr[nm] = None
        else:
            stderr[nm] = float(v * sig[k]) if PARAMS[pb.slots[k][0]].log else float(sig[k])
    corr = {}
    for a in range(p):
        corr[names[a]] = {}
        for b in range(p):
            if a in undetermined or b in undetermined or not (sig[a] > 0 and sig[b] > 0):
                corr[names[a]][names[b]] = 1.0 if a == b else None
            else:
                corr[names[a]][names[b]] = float(np.clip(cov[a, b] / (sig[a] * sig[b]), -1.0, 1.0))
    # in SI: d value/d x is the value for a parameter fitted in ln, 1 for a linear one
    grad = np.array([pb.to_value(k, res.x[k]) if PARAMS[pb.slots[k][0]].log else 1.0 for k in range(p)])
    cov_si = cov * np.outer(grad, grad)
    for k in undetermined:
        cov_si[k, :] = np.nan
        cov_si[:, k] = np.nan
    for a in range(p):
        for b in range(a + 1, p):
            rr = corr[names[a]][names[b]]
            if rr is not None and abs(rr) > CORR_WARN:
                warnings.append(
                    f"{names[a]} and {names[b]} are correlated (r = {rr:+.4f}): the data cannot separate "
                    "them; fix one (--fix) or add data that constrain one of them alone"
                )
    for k, nm in enumerate(names):
        if at_bound[nm]:
            side = "lower" if abs(res.x[k] - lb[k]) <= abs(ub[k] - res.x[k]) else "upper"
            warnings.append(
                f"{nm} = {values[nm]:.6g} {units_of(nm, pb)} sits at its {side} bound "
                f"({bounds[nm][0]:.3g} .. {bounds[nm][1]:.3g}): its standard error is not meaningful"
            )
        elif stderr[nm] is not None and PARAMS[pb.slots[k][0]].log and sig[k] > 1.0:
            warnings.append(
                f"{nm} is not determined by the data: its standard error is {sig[k]:.2g} in ln({nm}), more "
                f"than a factor e"
            )
    chi2_out = None
    if pb.weighted:
        from scipy.stats import chi2 as chi2_dist

        chi2_out = chi2
        lo, hi = chi2_dist.cdf(chi2, dof), chi2_dist.sf(chi2, dof)
        if min(lo, hi) < 1e-3:
            warnings.append(
                f"chi^2 = {chi2:.4g} for {dof} degrees of freedom (chi^2/dof = {chi2 / dof:.3g}): the "
                f"sigma column {'understates' if hi < lo else 'overstates'} the scatter about the model, "
                "or the model does not describe the data; the standard errors take sigma as given"
            )
    if res.status_code == "not_converged":
        warnings.append(f"not converged: {res.message}")
    # model at the best fit: data times and a dense curve for plots (one solve per file)
    curves, exps_out = [], []
    for i, e in enumerate(pb.exps):
        sc, tt, ad = pb.scene_and_times(res.x, i)
        v = pb.values(res.x, i)
        tau = replace(pb.scales, a_d=v["a_d"], k0=v["k0"]).tau(v["omega_ratio"])
        # linear in time, plus geometric from the change (the fast start of swelling)
        t_a, t_b = float(e.curve.t[0]), float(e.curve.t[-1])
        t_geo = v["t_offset"] + np.geomspace(1e-5 * (t_b - t_a), max(t_b - v["t_offset"], 1e-5 * (t_b - t_a)), 150)
        t_dense = np.unique(np.concatenate([np.linspace(t_a, t_b, 300), t_geo[(t_geo > t_a) & (t_geo < t_b)]]))
        td = np.maximum((t_dense - v["t_offset"]) / tau, 0.0)
        ts, av, _ = pb.solve(sc, np.concatenate([tt, td]))
        model = ad * av[np.searchsorted(ts, tt)]
        dense = ad * av[np.searchsorted(ts, td)]
        resid = e.curve.a - model
        rms_m = float(np.sqrt(np.mean(resid**2)))
        f = e.curve.length_factor
        curves.append(
            {
                "label": e.label,
                "t": e.curve.t,
                "a": e.curve.a,
                "sigma": e.curve.sigma,
                "model": model,
                "t_dense": t_dense,
                "model_dense": dense,
                "curve": e.curve,
            }
        )
        exps_out.append(
            {
                "file": e.curve.path,
                "label": e.label,
                "kind": e.kind,
                "points": e.curve.n,
                "measured": e.curve.measured,
                "data_unit": e.curve.length_unit,
                "time_unit": e.curve.time_unit,
                "rms": rms_m,
                "rms_data_unit": rms_m / f,
                "cells": e.cells,
                "grid_error": grid_err.get(i),
                "rh0" if e.cond0[0] == "rh" else "mu0": e.cond0[1],
                "rh" if e.cond[0] == "rh" else "mu": e.cond[1],
                "mu0_fit": sc.mu0,
                "mu_fit": sc.mu,
                "fd_star_fit": sc.fd_star,
                "tau_s": tau,
                "spec": e.source.spec if e.source else None,
                "fixed": {k: {"value": x, "unit": PARAMS[k].unit} for k, x in e.fixed.items()},
            }
        )
    allres = np.concatenate([c["a"] - c["model"] for c in curves])
    rms = float(np.sqrt(np.mean(allres**2)))
    fixed_out = {}
    for nm, v in pb.fixed.items():
        fixed_out[nm] = {"value": v, "unit": PARAMS[nm].unit}
    status = res.status_code
    message = res.message if status != "ok" else f"converged ({res.message})"
    return FitResult(
        status=status,
        message=message,
        names=names,
        values=values,
        stderr=stderr,
        units={nm: PARAMS[pb.slots[k][0]].unit for k, nm in enumerate(names)},
        correlation=corr,
        covariance=cov_si,
        rms=rms,
        solves=pb.solves,
        wall_s=time.perf_counter() - t_start,
        warnings=warnings,
        start=start,
        bounds=bounds,
        at_bound=at_bound,
        chi2=chi2_out,
        dof=dof,
        stderr_from=stderr_from,
        singular_values=[float(x) for x in s],
        tolerance={
            "a_rtol": pb.a_rtol,
            "time_rtol": pb.time_rtol,
            "diff_step": pb.diff_step,
            "noise_rel": noise,
            "points": int(n),
        },
        experiments=exps_out,
        fixed=fixed_out,
        nfev=res.nfev,
        njev=res.njev,
        curves=curves,
    )


def _coord(pb, k):
    n = pb.names[k]
    if n.split("@")[0] == "t_offset":
        return f"{n}/{pb.t_span:.3g}s"
    return f"ln({n})" if PARAMS[pb.slots[k][0]].log else n


def units_of(name, pb):
    return PARAMS[name.split("@")[0]].unit
