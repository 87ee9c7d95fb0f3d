"""Starting values by the paper's procedure: omega_ratio from the wet-end size, a_d from the dry end,
the drying rate from the initial slope, k0 from the time to half the change."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from sweep.analysis.fit.parameters import PARAMS, FitError, FitInputError
from sweep.analysis.fit.problem import Problem, ResolvedExperiment, bounds, mu_of
from sweep.scene import SceneError

START_CELLS = 48  # grid of the starting-value solves (coarse: only a start)


def _wet_dry_ends(e: ResolvedExperiment):
    """(radius at the wet end, radius at the dry end) of the data: swelling ends wet, drying starts wet."""
    a = e.curve.a
    k = min(3, a.size)
    first, last = float(np.median(a[:k])), float(np.median(a[-k:]))
    return (last, first) if e.kind == "swelling" else (first, last)


def omega_ratio_from_size(a_ratio, cond, alpha, chi):
    """The omega_ratio whose equilibrium radius under ``cond`` (('rh', RH) or ('mu', mu)) is a_ratio
    (in units of a_d): a 1-D root of ln a_eq(mu*(RH, w), w, alpha, chi) - ln a_ratio in ln w; mu*
    depends on w through ln(RH)/w.  None when no w in PARAMS' bounds gives that size."""
    from scipy.optimize import brentq

    from kernels.laws import a_eq

    lo, hi = PARAMS["omega_ratio"].bounds

    def g(lw):
        w = math.exp(lw)
        return math.log(a_eq(mu_of(cond, w), w, alpha, chi)) - math.log(a_ratio)

    try:
        glo, ghi = g(math.log(lo)), g(math.log(hi))
    except (ValueError, ZeroDivisionError):
        return None
    if not (np.isfinite(glo) and np.isfinite(ghi)) or glo * ghi > 0:
        return None
    return math.exp(brentq(g, math.log(lo), math.log(hi), xtol=1e-12))


def _initial_slope(e: ResolvedExperiment, t_offset):
    """-da/dt [m/s] from a straight line through the points of the first half of the change."""
    c = e.curve
    a0, a1 = c.a[0], c.a[-1]
    sel = (c.t >= t_offset) & (np.abs(c.a - a0) <= 0.5 * abs(a1 - a0))
    if sel.sum() < 3:
        sel = np.zeros(c.n, bool)
        sel[: max(3, c.n // 3)] = True
    slope = np.polyfit(c.t[sel], c.a[sel], 1)[0]
    return -float(slope)


def start_values(pb: Problem, user_start, notes):
    """x0 by the paper's procedure: omega_ratio from the wet-end size (1-D root), a_d from the dry end,
    the drying rate from the initial slope, k0 from the time at which the data reach half their
    change (or the largest fraction they reach, below half), t_offset 0; then any user start."""
    from kernels.laws import a_eq

    lb, ub = bounds(pb)
    x = default_x(pb, user_start)
    vals = lambda i: pb.values(x, i)  # noqa: E731

    def set_slot(name, per_exp):
        """per_exp: {i: value}; a shared slot takes their geometric mean (all are ln-fitted, positive)."""
        for k, (n, j) in enumerate(pb.slots):
            if n != name or name in user_start:
                continue
            got = [
                v for i, v in per_exp.items() if (j is None or j == i) and v is not None and math.isfinite(v) and v > 0
            ]
            if got:
                x[k] = pb.to_x(k, float(np.exp(np.mean(np.log(got)))))

    free_names = {n for n, _ in pb.slots}
    for _ in range(3):  # omega_ratio and a_d depend on each other weakly (the dry size hardly on w)
        if "a_d" in free_names:
            est = {}
            for i, e in enumerate(pb.exps):
                v = vals(i)
                _, dry = _wet_dry_ends(e)
                dry_cond = e.cond0 if e.kind == "swelling" else e.cond
                est[i] = dry / a_eq(mu_of(dry_cond, v["omega_ratio"]), v["omega_ratio"], v["alpha"], v["chi"])
            set_slot("a_d", est)
        if "omega_ratio" in free_names:
            est = {}
            for i, e in enumerate(pb.exps):
                v = vals(i)
                wet, _ = _wet_dry_ends(e)
                if v["a_d"] is None:
                    continue
                wet_cond = e.cond if e.kind == "swelling" else e.cond0
                w = omega_ratio_from_size(wet / v["a_d"], wet_cond, v["alpha"], v["chi"])
                if w is None:
                    notes.append(
                        f"{e.label}: no omega_ratio in {PARAMS['omega_ratio'].bounds} gives the wet-end "
                        f"radius {wet * 1e3:.4g} mm with a_d = {v['a_d'] * 1e3:.4g} mm; started at the "
                        "default"
                    )
                est[i] = w
            set_slot("omega_ratio", est)
    if "drying_rate" in free_names or "fd_star" in free_names:
        est_rate, est_fd = {}, {}
        for i, e in enumerate(pb.exps):
            if e.kind != "drying":
                continue
            v = vals(i)
            rate = _initial_slope(e, v["t_offset"])
            if rate > 0:
                est_rate[i] = rate
                sc = replace(pb.scales, a_d=v["a_d"], k0=v["k0"])
                est_fd[i] = rate / sc.rate_scale(v["omega_ratio"])
        set_slot("drying_rate", est_rate)
        set_slot("fd_star", est_fd)
    if "k0" in free_names:
        est = {}
        for i, e in enumerate(pb.exps):
            if e.kind == "drying" and pb.rate_name == "drying_rate":
                continue  # the lab rate, not k0, sets the time course of evaporation-limited drying
            k0 = _k0_from_time_scale(pb, x, i)
            if k0 is not None:
                est[i] = k0
        set_slot("k0", est)
    for k, (n, _i) in enumerate(pb.slots):
        if n in user_start:
            x[k] = pb.to_x(k, user_start[n])
            if not (lb[k] <= x[k] <= ub[k]):
                raise FitInputError(
                    f"--start {n}: {user_start[n]:g} {PARAMS[n].unit} is outside the bounds "
                    f"[{pb.to_value(k, lb[k]):g}, {pb.to_value(k, ub[k]):g}]"
                )
    # strictly inside the bounds (trf needs an interior start)
    span = ub - lb
    x = np.minimum(np.maximum(x, lb + 1e-6 * span), ub - 1e-6 * span)
    return x, lb, ub


# starting points of parameters without a usable default (a_d, a drying rate): replaced by the
# estimates from the data in start_values; used as they are only to validate the input
PROBE = {"a_d": 1e-3, "drying_rate": 1e-7, "fd_star": 50.0}


def default_x(pb: Problem, user_start):
    """x of the defaults (PROBE where there is none), with the user's start values."""
    x = np.zeros(len(pb.slots))
    for k, (n, _) in enumerate(pb.slots):
        v = user_start.get(n, PARAMS[n].default)
        if v is None or not math.isfinite(v):
            v = PROBE[n]
        x[k] = pb.to_x(k, v)
    return x


def _k0_from_time_scale(pb: Problem, x, i):
    """k0 that puts the model's time to the data's fraction f* of the change at the data's time."""
    e = pb.exps[i]
    v = pb.values(x, i)
    try:
        sc, _, ad = pb.scene_and_times(x, i)
    except SceneError:
        return None
    sc = sc.replace(cells=START_CELLS, rtol=max(pb.time_rtol, 1e-4))
    try:
        _, _, r = pb.solve(sc, [])
        tt = np.geomspace(max(r["t_final"], 1e-12) * 1e-9, r["t_final"], 400)
        ts, am, _ = pb.solve(sc, tt)
    except FitError:
        return None
    A0, Aeq = ad * r["a0"], ad * r["a_eq"]
    fd = (e.curve.a - A0) / (Aeq - A0)
    fm = (am * ad - A0) / (Aeq - A0)
    fmax = float(np.max(fd))
    if fmax < 0.05:
        return None
    f = 0.5 if fmax >= 0.6 else 0.8 * fmax
    t_data = _crossing(np.concatenate([[v["t_offset"]], e.curve.t]), np.concatenate([[0.0], fd]), f) - v["t_offset"]
    t_model = _crossing(ts, fm, f)
    if not (t_data > 0 and t_model > 0):
        return None
    tau_now = replace(pb.scales, a_d=v["a_d"], k0=v["k0"]).tau(v["omega_ratio"])
    return v["k0"] * tau_now * t_model / t_data  # tau ~ 1/k0


def _crossing(t, f, level):
    """First time at which f reaches level (linear between samples); nan if never."""
    j = np.nonzero(f >= level)[0]
    if j.size == 0:
        return math.nan
    j = int(j[0])
    if j == 0:
        return float(t[0])
    return float(t[j - 1] + (level - f[j - 1]) * (t[j] - t[j - 1]) / (f[j] - f[j - 1]))
