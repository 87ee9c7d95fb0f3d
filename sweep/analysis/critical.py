"""The critical drying rate: the largest evaporation limit F_d* at which a drying bead does not crack.

Fracture criterion (paper Sec. IV.C, Fig. 7): the bead cracks when the overall maximum over r
and t of the azimuthal effective stress, ``run_scene(scene)["max_s_theta"]``, reaches the
fracture stress.  That maximum rises with F_d* from the quasi-static value (F_d* -> 0: the
uniform stress (a**2 - 1)/a**3 along the drying path, 2/(3 sqrt 3) = 0.3849 when a = sqrt 3 is
on it) to the free-drying value (F_d* = inf: 28.74 for the paper's material).  So:

- fracture stress <= quasi-static value: the bead cracks at any drying rate
  (verdict ``cracks-at-any-rate``; no solve needed, the limit is closed-form);
- fracture stress >= free-drying maximum: it never cracks by drying from that state
  (``never-cracks``; one solve, free drying);
- in between: ``critical`` with the critical F_d*, found by bracketed root finding (brentq) on
  log10 F_d*.  The bracket is checked, never assumed: both ends are solved and must straddle
  the fracture stress; the bracket search widens by decades from a first guess, and says so
  (verdict ``failed``) if it cannot straddle within [FD_MIN, FD_MAX].

The returned F_d* is the largest *solved* F_d* whose stress is below the fracture stress (the
lower end of the final bracket, at most XTOL_FACTOR rtol relative below the root).  Its error
bar propagates the scene's own error estimate (max_s_theta_err, from the grid ladder) through
the local slope d max_s / d ln F_d* (a central secant over +-SLOPE_STEP around the root from
solved points, solving the missing ones), plus the bracket width.

Solved scenes are kept in a process-wide memo keyed by the Scene (frozen, hashable): a second
call with the same inputs solves nothing (``solves`` counts the solves of one call).
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict

from solver.physics import quasi_static_max
from sweep.scene import Scene, run_scene
from sweep.units import Scales, UnitsError

VERDICTS = ("critical", "cracks-at-any-rate", "never-cracks", "failed")

FD_MIN = 1e-3  # bracket search range of F_d*: below FD_MIN the stress is quasi-static to < 1e-6 relative
FD_MAX = 1e8  # above 1e7 the default scene's ladder reaches max_cells (1 s at 1e7, unresolved beyond)
FD_FIRST = 1e3  # first guess when the quasi-static error model does not apply
XTOL_FACTOR = 0.25  # root tolerance: F_d* to rtol/4 relative (inside the propagated error bar, see below)
SLOPE_STEP = 0.02  # the secant for the slope: F_d* (1 +- 2 %), points from 1 % to 5 % away reused
OVERSHOOT = 1.5  # bracket search: aim 1.5x beyond the extrapolated root, so one step usually straddles it
STEP_RANGE = (1.5, 10.0)  # ... but move by a factor 1.5 to 10 per step
MEMO_SIZE = 4096


class CriticalError(ValueError):
    """Input the critical-rate search cannot use (not a drying scene, a bad fracture stress)."""


_MEMO: OrderedDict = OrderedDict()


def clear_memo() -> None:
    _MEMO.clear()


def _solve(scene: Scene, counter: list) -> dict:
    """run_scene through the memo; counter[0] counts the actual solves."""
    r = _MEMO.get(scene)
    if r is not None:
        _MEMO.move_to_end(scene)
        return r
    r = run_scene(scene)
    counter[0] += 1
    _MEMO[scene] = r
    if len(_MEMO) > MEMO_SIZE:
        _MEMO.popitem(last=False)
    return r


def _first_guess(scene: Scene, s_f: float, s_qs: float) -> float:
    """F_d* from the linear quasi-static error model s = s_qs (1 + qs_c F/D(J*)) (solver.physics),
    which holds for small excess stress; FD_FIRST where it does not apply."""
    from solver.physics import quasi_static_error

    e1 = quasi_static_error(scene.replace(fd_star=1.0))  # qs_c / D(J*)
    if e1 is None or not e1 > 0:
        return FD_FIRST
    return min(max((s_f / s_qs - 1.0) / e1, 10 * FD_MIN), FD_MAX / 10)


def _stress_star(fracture_stress, scales: Scales, w: float) -> float:
    if isinstance(fracture_stress, bool):
        raise CriticalError(f"fracture stress {fracture_stress!r} is not a number or a stress")
    if isinstance(fracture_stress, (int, float)):
        v = float(fracture_stress)
        if not (math.isfinite(v) and v > 0):
            raise CriticalError(
                f"fracture stress = {v!r} must be finite and > 0 (dimensionless, units of "
                "kB T/Omega_p; or give a stress with its unit, e.g. '100 kPa')"
            )
        return v
    return scales.stress_star(fracture_stress, w, "fracture stress")


def critical_rate(scene: Scene, fracture_stress, scales: Scales | None = None, *, rtol: float | None = None) -> dict:
    """The largest F_d* at which max_s_theta stays below the fracture stress (module docstring).

    scene: a drying Scene (mu < mu0); its fd_star is ignored.  fracture_stress: a plain number is
    dimensionless (units of kB T/Omega_p, like max_s_theta); a string with a unit ("100 kPa") or
    a pint Quantity is divided by the stress scale of ``scales`` (default: the paper's values).
    rtol: accuracy of every scene solve (default scene.rtol); the root is found to XTOL_FACTOR rtol.

    Returns a dict: verdict (VERDICTS), critical_fd_star, critical_fd_star_err, and with a dry
    radius critical_rate_m_s, critical_rate_mm_h and their _err (else None), solves (new solves in
    this call), wall_s, fracture_stress (dimensionless), fracture_stress_pa, stress_scale_pa,
    max_s_theta_qs, max_s_theta_free (+ _err), tau_s, bracket, points (every solved F_d*, its
    max_s_theta and error estimate, sorted), monotone, message.
    """
    t0 = time.perf_counter()
    if not isinstance(scene, Scene):
        raise CriticalError(f"scene must be a sweep.scene.Scene, got {type(scene).__name__}")
    if not scene.drying:
        raise CriticalError(
            f"the critical drying rate needs a drying scene (mu < mu0), got mu0 = {scene.mu0:g}, mu = {scene.mu:g}"
        )
    if rtol is not None:
        scene = scene.replace(rtol=rtol)  # validated by Scene (RTOL_RANGE)
    scales = Scales() if scales is None else scales
    w = scene.omega_ratio
    s_f = _stress_star(fracture_stress, scales, w)
    stress_scale = scales.stress_scale(w)
    counter = [0]
    points = {}  # F_d* -> (max_s_theta, max_s_theta_err)

    def stress(fd):
        r = _solve(scene.replace(fd_star=fd), counter)
        if r["status_code"] != 0:
            raise _SceneFailed(fd, r)
        points[fd] = (r["max_s_theta"], r.get("max_s_theta_err"))
        return r["max_s_theta"]

    s_qs = quasi_static_max(scene)
    out = {
        "verdict": None,
        "critical_fd_star": None,
        "critical_fd_star_err": None,
        "critical_rate_m_s": None,
        "critical_rate_m_s_err": None,
        "critical_rate_mm_h": None,
        "critical_rate_mm_h_err": None,
        "solves": 0,
        "wall_s": 0.0,
        "fracture_stress": s_f,
        "fracture_stress_pa": s_f * stress_scale,
        "stress_scale_pa": stress_scale,
        "max_s_theta_qs": s_qs,
        "max_s_theta_free": None,
        "max_s_theta_free_err": None,
        "tau_s": scales.tau(w) if scales.a_d is not None else None,
        "rtol": scene.rtol,
        "bracket": None,
        "points": [],
        "monotone": None,
        "message": "",
    }
    pa = f"{s_f:.4g} ({s_f * stress_scale:.4g} Pa)"

    def finish(verdict, message):
        out["verdict"] = verdict
        out["message"] = message
        out["points"] = [[fd, s, e] for fd, (s, e) in sorted(points.items())]
        out["monotone"] = _monotone(out["points"], s_qs, out["max_s_theta_free"])
        if out["monotone"] is False:
            out["message"] += (
                "; WARNING: the solved max stresses are not monotone in F_d* beyond their error "
                "estimates (see points): the bracket may not be unique"
            )
        out["solves"] = counter[0]
        out["wall_s"] = time.perf_counter() - t0
        return out

    if s_f <= s_qs:
        return finish(
            "cracks-at-any-rate",
            f"the fracture stress {pa} is at or below the quasi-static maximum {s_qs:.4g} "
            f"({s_qs * stress_scale:.4g} Pa), which even vanishingly slow drying reaches: the bead cracks "
            "at any drying rate",
        )
    try:
        s_free = stress(math.inf)
        out["max_s_theta_free"] = s_free
        out["max_s_theta_free_err"] = points[math.inf][1]
        if s_f >= s_free:
            return finish(
                "never-cracks",
                f"the fracture stress {pa} is at or above the free-drying maximum {s_free:.4g} "
                f"({s_free * stress_scale:.4g} Pa): the bead never cracks by drying from this state",
            )
        lo, hi = _bracket(stress, s_f, _first_guess(scene, s_f, s_qs), s_qs)
        if hi is None:
            return finish(
                "failed",
                f"no bracket: the max stress at F_d* = {lo:g} is {points[lo][0]:.4g}, still below the "
                f"fracture stress {pa}, which is below the free-drying maximum {s_free:.4g}: the critical "
                f"F_d* lies above {lo:g}, beyond the range searched (the bead cracks only in nearly free "
                "drying)",
            )
        if lo is None:
            return finish(
                "failed",
                f"no bracket: the max stress at F_d* = {hi:g} is {points[hi][0]:.4g}, already above the "
                f"fracture stress {pa}, which is above the quasi-static limit {s_qs:.4g}: the critical "
                f"F_d* lies below {hi:g}, beyond the range searched",
            )
        from scipy.optimize import brentq

        xtol = XTOL_FACTOR * scene.rtol / math.log(10.0)
        xlo, xhi = math.log10(lo), math.log10(hi)
        exact = {xlo: lo, xhi: hi}  # 10**log10(F) may miss F by an ulp: the ends are solved already
        brentq(lambda x: stress(exact.get(x, 10.0**x)) - s_f, xlo, xhi, xtol=xtol)
        below = [fd for fd, (s, _) in points.items() if s < s_f and math.isfinite(fd)]
        above = [fd for fd, (s, _) in points.items() if s >= s_f and math.isfinite(fd)]
        fc, fa = max(below), min(above)
        out["bracket"] = [fc, fa]
        s_c, e_c = points[fc]
        slope = _slope(stress, fc, points)
    except _SceneFailed as e:
        return finish(
            "failed",
            f"the scene at F_d* = {e.fd:g} failed ({e.result['status']}: {e.result['message']}); no critical rate",
        )
    out["critical_fd_star"] = fc
    width = math.log(fa / fc) if fa > fc else 0.0
    if e_c is None:
        note = "no error estimate (the scene was solved on one given grid: set cells=None for the ladder)"
    elif not slope > 0:
        note = f"no error bar: the local slope d max_s/d ln F_d* = {slope:.3g} is not positive"
    else:
        rel = e_c / slope + width
        out["critical_fd_star_err"] = fc * rel
        note = (
            f"error bar from the scene's max_s_theta error {e_c:.2g} through the slope "
            f"d max_s/d ln F_d* = {slope:.3g}, plus the bracket width"
        )
    if scales.a_d is not None:
        rs = scales.rate_scale(w)
        out["critical_rate_m_s"] = fc * rs
        out["critical_rate_mm_h"] = fc * rs * 3.6e6
        if out["critical_fd_star_err"] is not None:
            out["critical_rate_m_s_err"] = out["critical_fd_star_err"] * rs
            out["critical_rate_mm_h_err"] = out["critical_fd_star_err"] * rs * 3.6e6
    err = out["critical_fd_star_err"]
    rate = (
        ""
        if out["critical_rate_mm_h"] is None
        else (
            f" = {out['critical_rate_mm_h']:.4g}"
            + ("" if err is None else f" +- {out['critical_rate_mm_h_err']:.2g}")
            + " mm/h"
        )
    )
    return finish(
        "critical",
        f"drying at F_d* <= {fc:.5g}"
        + ("" if err is None else f" +- {err:.2g}")
        + rate
        + f" keeps the max azimuthal stress ({s_c:.6g} at F_d* = {fc:.6g}) below the fracture stress {s_f:.6g}; "
        + note,
    )


class _SceneFailed(Exception):
    def __init__(self, fd, result):
        super().__init__(fd)
        self.fd, self.result = fd, result


def _bracket(stress, s_f: float, first: float, s_qs: float):
    """(lo, hi) with stress(lo) < s_f <= stress(hi), searching from ``first``; (lo, None) or
    (None, hi) when FD_MAX or FD_MIN is reached without a bracket.

    Each step extrapolates the excess stress s - s_qs as a power law F_d*^p (p from the last two
    points, 1 at first: the quasi-static regime) to the fracture stress, overshoots by
    OVERSHOOT and is kept within a factor STEP_RANGE: one or two steps straddle the root, and the
    expensive solves at F_d* ~ 1e6+ (0.2-1 s each) are not overshot by a whole decade."""
    xs = [first]
    ss = [stress(first)]
    up = ss[0] < s_f
    while True:
        f1, s1 = xs[-1], ss[-1]
        if (s1 >= s_f) == up:
            return (f1, xs[-2]) if not up else (xs[-2], f1)
        p = 1.0
        if len(xs) >= 2 and ss[-1] - s_qs > 0 and ss[-2] - s_qs > 0 and ss[-1] != ss[-2]:
            p = math.log((ss[-1] - s_qs) / (ss[-2] - s_qs)) / math.log(xs[-1] / xs[-2])
        ratio = (s_f - s_qs) / (s1 - s_qs) if s1 > s_qs else math.inf
        if p > 0 and math.isfinite(ratio) and ratio > 0:
            factor = ratio ** (1.0 / p) * (OVERSHOOT if up else 1.0 / OVERSHOOT)
        else:
            factor = STEP_RANGE[1] if up else 1.0 / STEP_RANGE[1]
        lo_f, hi_f = STEP_RANGE
        factor = min(max(factor, lo_f), hi_f) if up else min(max(factor, 1.0 / hi_f), 1.0 / lo_f)
        nxt = min(f1 * factor, FD_MAX) if up else max(f1 * factor, FD_MIN)
        if nxt == f1:
            return (f1, None) if up else (None, f1)
        xs.append(nxt)
        ss.append(stress(nxt))


def _slope(stress, fc: float, points: dict) -> float:
    """d max_s / d ln F_d* at fc: a secant through solved points 1-5 % below and above fc (the
    nearest to SLOPE_STEP), solving F_d* (1 -+ SLOPE_STEP) where none was solved."""
    ends = []
    for sign in (-1.0, 1.0):
        near = [fd for fd in points if math.isfinite(fd) and 0.01 <= sign * math.log(fd / fc) <= 0.05]
        if near:
            fd = min(near, key=lambda f: abs(abs(math.log(f / fc)) - SLOPE_STEP))
        else:
            fd = fc * math.exp(sign * SLOPE_STEP)
            stress(fd)
        ends.append(fd)
    (f1, f2) = ends
    return (points[f2][0] - points[f1][0]) / math.log(f2 / f1)


def _monotone(points, s_qs, s_free):
    """False if the solved stresses decrease with F_d* by more than their error estimates."""
    vals = [(s_qs, 0.0)] + [(s, e or 0.0) for fd, s, e in points if math.isfinite(fd)]
    if s_free is not None:
        vals.append((s_free, 0.0))
    for (s1, e1), (s2, e2) in zip(vals, vals[1:]):
        if s2 < s1 - (e1 + e2) - 1e-12 * abs(s1):
            return False
    return True


def at_rate(scene: Scene, rate_or_fd_star, scales: Scales | None = None) -> dict:
    """The inverse question: max stress and crossover time at one drying rate.

    rate_or_fd_star: a plain number is F_d* (dimensionless, inf = free drying); a string with a
    unit ("0.284 mm/h") or a pint Quantity is converted with ``scales`` (which then needs a_d).
    Returns fd_star, rate_m_s, rate_mm_h, max_s_theta (+ _err) and its _pa/_kpa twins,
    t_crossover (+ _err) and its _s/_h twins (None when never evaporation-limited), tau_s,
    status, message, solves, wall_s.  Uses the same memo as critical_rate.
    """
    from sweep.units import dimensional_twins

    t0 = time.perf_counter()
    scales = Scales() if scales is None else scales
    w = scene.omega_ratio
    if isinstance(rate_or_fd_star, bool):
        raise CriticalError(f"drying rate {rate_or_fd_star!r} is not a number or a rate")
    if isinstance(rate_or_fd_star, (int, float)):
        fd = float(rate_or_fd_star)
    else:
        try:
            fd = scales.fd_star(rate_or_fd_star, w, "drying rate")
        except UnitsError as e:
            raise CriticalError(str(e)) from None
    sc = scene.replace(fd_star=fd)
    counter = [0]
    tw = dimensional_twins(_solve(sc, counter), scales, sc)
    keys = (
        "fd_star",
        "fd_star_m_s",
        "fd_star_mm_h",
        "max_s_theta",
        "max_s_theta_err",
        "max_s_theta_pa",
        "max_s_theta_kpa",
        "max_s_theta_err_pa",
        "max_s_theta_err_kpa",
        "t_crossover",
        "t_crossover_err",
        "t_crossover_s",
        "t_crossover_h",
        "t_crossover_err_s",
        "t_crossover_err_h",
        "tau_s",
        "stress_scale_pa",
        "status",
        "message",
    )
    out = {k: tw.get(k) for k in keys}
    out["rate_m_s"] = out.pop("fd_star_m_s")
    out["rate_mm_h"] = out.pop("fd_star_mm_h")
    out["solves"] = counter[0]
    out["wall_s"] = time.perf_counter() - t0
    return out
