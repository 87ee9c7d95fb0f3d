"""The stress-limited drying schedule: the fastest drying history that keeps the overall maximum of
the azimuthal effective stress at a fracture stress, and staged recipes of 2, 3, 5 constant rates.

At a constant evaporation limit the stress reaches its maximum once, near the crossover, and
stays below it for the rest of the drying: the time spent below the limit is time a programmed
schedule wins back.  Formulation: a piecewise-constant drying-rate schedule found stage by stage.

1. The stages end at times growing geometrically (STAGE_RATIO, from FIRST_FRACTION of the
   constant critical rate's drying time).  From the state the stages before left, each stage's
   rate is the root (brentq on ln F_d*, RATE_XTOL) of "the maximum of max_r s_theta over the
   stage, at the surface or inside, equals the fracture stress": the stress touches the limit at
   the stage's end and stays below it within.  Before each stage free drying is tried: when
   free drying for the stage keeps the stress below the limit and so does free drying from there
   to equilibrium, the schedule ends with one free stage ("dries freely once it is not possible"
   to reach the limit).  After MAX_STAGES limited stages, the last runs to equilibrium at its own
   root rate.  This is built on one grid (the constant critical rate's first ladder grid, x2).
2. The build grid's stresses differ from the converged ones by a few 1e-3 to a few 1e-2 (more for
   the early, thin-skinned stages): each limited stage's rate is then moved so that its maximum
   on the grid ladder (sweep.protocol.run_protocol, as ``scene --stages`` solves it: the stage
   maxima are extrapolated there) is TARGET of the fracture stress, a diagonal Newton step per
   stage (REFINE_ITERS rounds at most, secant slopes between rounds); a final free stage that
   overshoots on the ladder becomes a limited stage to equilibrium.  The schedule is accepted
   when its overall maximum is within [ACCEPT_LO, ACCEPT_HI] of the fracture stress.  (A common
   factor on every rate does not work: slower early stages leave a wetter gel to the last ones,
   whose maximum then rises.)  The reported drying time and maximum are the last ladder run's, so
   a replay of the schedule reproduces them.

Staged recipes: K constant-rate stages, stage j ending at ``T q**-(K-1-j)`` (j = 1..K-1, q =
RECIPE_RATIO), the last to equilibrium; each rate the root of step 1, the end T of the
(K-1)-th stage the best of RECIPE_ENDS times the stress-limited schedule's drying time on the
build grid (then one more either side of the best, half-way in ln), then refined and calibrated as
in step 2.  As the end tends to 0 the recipe tends to the constant critical rate (its last stage
starts from the initial state), so the family holds the constant rate's drying time in its limit.
"""

from __future__ import annotations

import math
import time

from sweep.analysis.critical import CriticalError, critical_rate, memo_run
from sweep.protocol import Protocol, Stage, run_protocol, stage_file_text
from sweep.scene import Scene
from sweep.units import Scales

STAGE_RATIO = 1.35  # stage ends t_k = t_1 STAGE_RATIO**(k-1)
FIRST_FRACTION = 1e-3  # t_1 = FIRST_FRACTION x the constant critical rate's drying time (t99)
MAX_STAGES = 40
RATE_XTOL = 1e-2  # ln F_d* of each stage's root on the build grid (the ladder refinement of step 2 follows)
BRACKET_FACTOR = 3.0
FD_CEIL = 1e9  # above this a stage's rate is free drying in all but name (the bracket search stops)
# each limited stage's maximum on the ladder / fracture stress, to within REFINE_TOL.  The constant critical
# rate sits within rtol/4 below the limit (sweep.analysis.critical); the ladder's error estimate of a
# protocol's maximum is ~1e-4 relative.
TARGET = 0.999
REFINE_ITERS = 6  # per-stage refinements on the ladder (step 2); RECIPE_REFINE_ITERS for the recipes
RECIPE_REFINE_ITERS = 4
# the refined schedule is accepted when its overall maximum is within this band of the fracture stress
# (the band the replay check asks for is [0.95, 1.002]; the refinement aims at TARGET +- REFINE_TOL)
ACCEPT_LO, ACCEPT_HI = 0.98, 1.0015
REFINE_STEP = 1.25  # at most this factor on a stage's rate per refinement
REFINE_TOL = 1e-3  # ... until every limited stage's maximum is within this of TARGET s_f
RECIPE_STAGES = (2, 3, 5)
RECIPE_RATIO = 2.5
RECIPE_ENDS = (0.02, 0.1, 0.4)  # a tiny first end: the recipe tends to the constant rate


class ScheduleFailed(Exception):
    """A stage could not be kept at the limit (no rate brackets it) or the refinement did not settle."""


def _builder(scene: Scene, fc: float):
    """(StageRunner on the build grid, tolerance): the constant critical rate's first ladder grid x2."""
    from solver.resolution import first_grid, time_tolerance
    from solver.stages import StageRunner

    sc = scene.replace(fd_star=fc)
    cells = scene.cells or 2 * first_grid(sc)
    tol = time_tolerance(sc)
    return StageRunner(scene, cells, tol), cells


def _greedy(run, scene: Scene, s_lim: float, ends, counter: list, fd_first: float, slopes: list):
    """Stages (Stage tuple) whose rates are the stage-by-stage roots of step 1 for the stage ends
    ``ends`` (the last stage to equilibrium at its root rate, or free), on the build grid."""
    from scipy.optimize import brentq

    mu = scene.mu
    v = run.initial_state()
    a, t = run.a_init, 0.0
    stages = []
    r_guess = fd_first

    def trial(fd, dur):
        vc = v.copy()
        st, rb, _ = run.stage(vc, mu, fd, dur, a)
        counter[0] += 1
        if not run.ok(st, rb, dur):
            raise ScheduleFailed(f"a stage at F_d* = {fd:g} from t = {t:g} failed (status {st})")
        return rb["max_s_theta"], vc, rb

    def root(dur):
        """The largest rate whose stage max meets s_lim (inf when free drying does)."""
        cache = {}

        def f(x):
            if x not in cache:
                cache[x] = trial(math.exp(x), dur)
            return cache[x][0] - s_lim

        x = math.log(r_guess)
        fx = f(x)
        if fx < 0:
            lo, hi = x, None
            while hi is None:
                x += math.log(BRACKET_FACTOR)
                if math.exp(x) > FD_CEIL:
                    return math.inf, None
                if f(x) >= 0:
                    hi = x
                else:
                    lo = x
        else:
            lo, hi = None, x
            floor = math.log(r_guess) - 12 * math.log(BRACKET_FACTOR)
            while lo is None:
                x -= math.log(BRACKET_FACTOR)
                if x < floor:
                    raise ScheduleFailed(
                        f"the stage from t = {t:g} cannot be kept below the limit at any rate down to "
                        f"F_d* = {math.exp(x):.3g} (the stress carried into it is at the limit already)"
                    )
                if f(x) < 0:
                    lo = x
                else:
                    hi = x
        xr = brentq(f, lo, hi, xtol=RATE_XTOL)
        below = max((y for y in cache if cache[y][0] <= s_lim), default=lo)  # the safe side of the root
        xr = below if below >= xr - RATE_XTOL else xr
        f(xr)
        # d ln max / d ln rate at the root, from the two evaluations nearest to it on either side
        xs = sorted(cache)
        i = xs.index(xr)
        j = i + 1 if i + 1 < len(xs) else i - 1
        slope = (math.log(cache[xs[j]][0]) - math.log(cache[xr][0])) / (xs[j] - xr) if j >= 0 else 0.5
        slopes.append(slope if slope > 0.05 else 0.5)
        return math.exp(xr), cache[xr]

    for t_end in list(ends) + [math.inf]:
        last = math.isinf(t_end)
        dur = math.inf if last else t_end - t
        m_free, v_free, _ = trial(math.inf, dur)
        if m_free <= s_lim:
            m_rest = m_free if last else trial(math.inf, math.inf)[0]
            if m_rest <= s_lim:
                stages.append(Stage(mu, math.inf, math.inf))
                slopes.append(0.0)
                return tuple(stages)
        fd, res = root(dur)
        if res is None:  # no finite rate reaches the limit within this stage, yet free drying does: FD_CEIL
            fd = FD_CEIL
            res = trial(fd, dur)
            slopes.append(0.5)
        stages.append(Stage(mu, fd, dur))
        _, v, rb = res
        a, t = rb["a_final"], t + (dur if not last else 0.0)
        r_guess = fd
    return tuple(stages)


def _scaled(p: Protocol, c: float) -> Protocol:
    return p.replace(stages=tuple(Stage(s.mu, s.fd_star * c, s.duration) for s in p.stages))


def _ladder(q: Protocol, counter: list) -> dict:
    r = run_protocol(q)
    counter[1] += 1
    if r["status_code"] != 0:
        raise ScheduleFailed(f"the schedule's ladder run failed: {r['message']}")
    return r


def _refine(p: Protocol, s_f: float, counter: list, slopes, iters: int = REFINE_ITERS):
    """Each limited stage's rate moved so that its maximum on the grid ladder (the converged,
    extrapolated stage maxima of run_protocol) is TARGET s_f: a diagonal Newton step per stage,
    rate_k <- rate_k (goal/m_k)**(1/p_k), p_k = d ln m_k / d ln rate_k (from the build's roots,
    then secants between refinements); REFINE_ITERS rounds at most, until every stage is within
    REFINE_TOL.  Returns the refined Protocol and its ladder result."""
    goal = TARGET * s_f
    r = _ladder(p, counter)
    prev = None
    for _ in range(iters):
        ms = [st["max_s_theta"] for st in r["stages"]]
        last = p.stages[-1]
        if math.isinf(last.fd_star) and ms[-1] > goal * (1.0 + REFINE_TOL) and len(p.stages) > 1:
            # the final free stage overshoots on the ladder (the build grid put it just below): it
            # becomes a limited stage to equilibrium at the rate of the stage before, refined as they are
            p = p.replace(stages=p.stages[:-1] + (Stage(last.mu, p.stages[-2].fd_star, math.inf),))
            slopes = list(slopes[:-1]) + [0.5]
            prev = None
            r = _ladder(p, counter)
            continue
        limited = [k for k, st in enumerate(p.stages) if math.isfinite(st.fd_star)]
        if all(abs(ms[k] / goal - 1.0) <= REFINE_TOL for k in limited) and max(ms) <= goal * (1.0 + REFINE_TOL):
            break
        new = list(p.stages)
        for k in limited:
            pk = slopes[k]
            if prev is not None and prev[0].stages[k].fd_star != p.stages[k].fd_star:
                dm = math.log(ms[k]) - math.log(prev[1][k])
                dr = math.log(p.stages[k].fd_star) - math.log(prev[0].stages[k].fd_star)
                if dm / dr > 0.05:
                    pk = slopes[k] = dm / dr
            st = p.stages[k]
            f = (goal / ms[k]) ** (1.0 / max(pk, 0.05))
            new[k] = Stage(st.mu, st.fd_star * min(max(f, 1.0 / REFINE_STEP), REFINE_STEP), st.duration)
        prev = (p, ms)
        p = p.replace(stages=tuple(new))
        r = _ladder(p, counter)
    return p, r


def _accept(p: Protocol, r: dict, s_f: float) -> float:
    """The refined schedule's overall maximum over the fracture stress, if within [ACCEPT_LO, ACCEPT_HI]
    (ScheduleFailed otherwise)."""
    ratio = r["max_s_theta"] / s_f
    if not ACCEPT_LO <= ratio <= ACCEPT_HI:
        raise ScheduleFailed(
            f"the refined schedule's overall max s_theta is {ratio:.5f} of the fracture stress, outside "
            f"[{ACCEPT_LO:g}, {ACCEPT_HI:g}] after its refinements"
        )
    return ratio


def _summary(p: Protocol, r: dict, scales: Scales | None, w: float) -> dict:
    """Schedule lists (stage start times and rates) in tau and F_d*, and in h and mm/h with a_d."""
    t, fd = [], []
    for s in r["stages"]:
        t.append(s["t_start"])
        fd.append(s["fd_star"])
    out = {"t": t, "fd": fd, "t_h": None, "rate_mm_h": None, "t_end": r["t99"]}
    if scales is not None and scales.a_d is not None:
        tau_h = scales.tau(w) / 3600.0
        rate = scales.rate_scale(w) * 3.6e6
        out["t_h"] = [x * tau_h for x in t]
        out["rate_mm_h"] = [x * rate for x in fd]
    return out


def stress_limited_schedule(scene: Scene, fracture_stress, scales: Scales | None = None, *, recipes=RECIPE_STAGES):
    """The stress-limited schedule of the drying scene (its fd_star ignored) for a fracture stress
    (a plain number: dimensionless; "100 kPa": with ``scales``), beside the constant critical
    rate, and the staged recipes of ``recipes`` stages.  Returns the ``protocol`` command's dict
    (keys in sweep.cli.protocol), with ``protocol`` (the calibrated Protocol) and ``stage_file``
    (its text) for --out."""
    t0 = time.perf_counter()
    scales = Scales() if scales is None else scales
    w = scene.omega_ratio
    crit = critical_rate(scene, fracture_stress, scales)
    s_f = crit["fracture_stress"]
    counter = [crit["solves"], 0]  # [scene and stage solves, protocol ladder runs]
    out = {
        "verdict": crit["verdict"],
        "fracture_stress": s_f,
        "fracture_stress_pa": crit["fracture_stress_pa"],
        "schedule": None,
        "drying_time": None,
        "drying_time_h": None,
        "max_s_theta": None,
        "max_s_theta_kpa": None,
        "max_at_surface": None,
        "constant_fd_star": crit["critical_fd_star"],
        "constant_rate_mm_h": crit["critical_rate_mm_h"],
        "constant_drying_time": None,
        "constant_drying_time_h": None,
        "constant_max_s_theta": None,
        "speedup": None,
        "staged": [],
        "stages": None,
        "max_over_limit": None,
        "build_cells": None,
        "solves": 0,
        "ladder_runs": 0,
        "wall_s": 0.0,
        "message": crit["message"],
        "protocol": None,
    }
    tau_h = scales.tau(w) / 3600.0 if scales.a_d is not None else None
    kpa = scales.stress_scale(w) * 1e-3

    def hours(x):
        return None if tau_h is None or x is None else x * tau_h

    def finish():
        out["solves"] = counter[0]
        out["ladder_runs"] = counter[1]
        out["wall_s"] = time.perf_counter() - t0
        return out

    if crit["verdict"] != "critical":
        return finish()
    fc = crit["critical_fd_star"]
    const = memo_run(scene.replace(fd_star=fc))
    out["constant_drying_time"] = const["t99"]
    out["constant_drying_time_h"] = hours(const["t99"])
    out["constant_max_s_theta"] = const["max_s_theta"]
    run, cells = _builder(scene, fc)
    out["build_cells"] = cells
    t1 = FIRST_FRACTION * const["t99"]
    ends = [t1 * STAGE_RATIO**k for k in range(MAX_STAGES)]
    base = scene.replace(fd_star=fc)
    try:
        slopes = []
        stages = _greedy(run, scene, s_f, ends, counter, fc, slopes)
        p, r = _refine(Protocol(base, stages), s_f, counter, slopes)
        c = _accept(p, r, s_f)
    except ScheduleFailed as e:
        out["verdict"] = "failed"
        out["message"] = f"no stress-limited schedule: {e}"
        return finish()
    out.update(
        schedule=_summary(p, r, scales, w),
        drying_time=r["t99"],
        drying_time_h=hours(r["t99"]),
        max_s_theta=r["max_s_theta"],
        max_s_theta_err=r.get("max_s_theta_err"),
        max_s_theta_kpa=r["max_s_theta"] * kpa,
        max_at_surface=r["max_at_surface"],
        speedup=const["t99"] / r["t99"],
        stages=r["stages"],
        max_over_limit=c,
        protocol=p,
        drying_time_err=r.get("t99_err"),
    )
    for k in recipes:
        try:
            out["staged"].append(_recipe(run, scene, base, s_f, k, r["t99"], fc, counter, scales, w, hours, kpa))
        except ScheduleFailed as e:
            out["staged"].append({"stages": k, "drying_time": None, "drying_time_h": None, "message": str(e)})
    out["message"] = (
        f"the stress-limited schedule ({len(p.stages)} stages) dries in {r['t99']:.4g} tau, "
        f"{out['speedup']:.3g}x faster than the constant critical rate F_d* = {fc:.5g} ({const['t99']:.4g} tau); "
        f"its overall max s_theta {r['max_s_theta']:.6g} is {r['max_s_theta'] / s_f:.4f} of the fracture stress "
        f"({'at the surface' if r['max_at_surface'] else 'inside'})"
    )
    return finish()


def _recipe(run, scene, base, s_f, k, t_sl, fc, counter, scales, w, hours, kpa) -> dict:
    """The best K-stage constant-rate recipe (module docstring), calibrated on the ladder."""
    best = None
    tried = {}

    def candidate(f):
        nonlocal best
        if f in tried:
            return
        T = f * t_sl
        ends = [T * RECIPE_RATIO ** -(k - 1 - j) for j in range(1, k)]
        slopes = []
        stages = _greedy(run, scene, s_f, ends, counter, fc, slopes)
        r = _grid_time(run, base, stages, counter)
        tried[f] = r
        if r is not None and (best is None or r < best[0]):
            best = (r, stages, f, slopes)

    for f in RECIPE_ENDS:
        candidate(f)
    if best is not None:  # one refinement either side of the best end, half-way in ln f
        i = RECIPE_ENDS.index(best[2])
        for j in (i - 1, i + 1):
            if 0 <= j < len(RECIPE_ENDS):
                candidate(math.sqrt(RECIPE_ENDS[i] * RECIPE_ENDS[j]))
    if best is None:
        raise ScheduleFailed(f"no {k}-stage recipe reached equilibrium")
    p, r = _refine(Protocol(base, best[1]), s_f, counter, best[3], RECIPE_REFINE_ITERS)
    _accept(p, r, s_f)
    return {
        "stages": k,
        "drying_time": r["t99"],
        "drying_time_h": hours(r["t99"]),
        "max_s_theta": r["max_s_theta"],
        "max_s_theta_kpa": r["max_s_theta"] * kpa,
        "schedule": _summary(p, r, scales, w),
        "end_fraction": best[2],
        "stage_file": stage_file_text(p, scales),
    }


def _grid_time(run, base, stages, counter):
    """t99 of the stages on the build grid (None if it does not finish)."""
    from solver.stages import solve_stages_on_grid

    r = solve_stages_on_grid(Protocol(base, stages), run.cells, run.tol, policy=run.policy)
    counter[0] += len(stages)
    return r["t99"] if r["status_code"] == 0 else None


__all__ = ["CriticalError", "ScheduleFailed", "stress_limited_schedule"]
