"""The critical drying rate with its uncertainty from fitted parameters (``critical --params FIT.json``).

FIT.json is what ``fit --json`` writes: ``params`` {name: {value, stderr, unit, ...}} in SI,
``correlation`` {name: {name: r}} and, when present, ``covariance`` {name: {name: cov}} (used as it
is; else cov = r_ij stderr_i stderr_j); its ``fixed`` values (e.g. a known dry radius) are used
as exact.  The parameters that set the critical rate are used
(MATERIAL: omega_ratio, chi, alpha, beta into the scene; k0, a_d into the lab scales); the others
(t_offset, an evaporation limit, per-file NAME@each values) do not enter it and are listed in
``params_ignored``.  A parameter that is fitted replaces the scene's or the command line's value.

Method ("linearised", first-order propagation): y = ln(critical rate in m/s) at the fitted values;
its gradient by central differences, each parameter moved by +-STEP_SIGMAS of its standard error
(in ln p for the positive parameters, linearly for chi), every point a full critical-rate root
solve (sweep.analysis.critical); var y = g^T C g; the interval at ``confidence`` is
exp(y +- z sd) with z the two-sided normal quantile, and the safe rate exp(y - z1 sd) with z1 the
one-sided quantile: below it the bead does not crack with probability ``confidence`` (as far as
the linearisation and the normal errors of the fit hold).  The root's own error
(critical_fd_star_err, ~rtol/4) enters the differences; with STEP_SIGMAS = 1 it is below 1e-3 sd
for stderr/value above ~1e-3.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

from sweep.analysis.critical import CriticalError, critical_rate
from sweep.units import Scales

MATERIAL = ("omega_ratio", "chi", "alpha", "beta")
SCALE_PARAMS = ("k0", "a_d")
LINEAR = ("chi",)  # differenced linearly (may be <= 0); the others in ln p
STEP_SIGMAS = 1.0
METHOD = "linearised"


class ParamsError(ValueError):
    """A FIT.json that cannot be used: one line naming the file and what is wrong."""


def read_fit_params(path) -> dict:
    """{names, values, stderr, cov (dict of dicts), ignored, covariance_from} of the usable fitted
    parameters of a ``fit --json`` file."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        raise ParamsError(f"--params {path} does not exist; allowed: the JSON that fit --json writes") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ParamsError(f"--params {path} is not readable JSON ({e}); allowed: the JSON of fit --json") from None
    params = doc.get("params") if isinstance(doc, dict) else None
    if not isinstance(params, dict) or not params:
        raise ParamsError(f"--params {path} has no 'params' object; allowed: the JSON that fit --json writes")
    names, values, stderr, ignored = [], {}, {}, []
    for n, d in params.items():
        if n not in MATERIAL + SCALE_PARAMS:
            ignored.append(n)
            continue
        if not isinstance(d, dict) or not isinstance(d.get("value"), (int, float)):
            raise ParamsError(f"--params {path}: params.{n} has no numeric 'value'")
        v, se = float(d["value"]), d.get("stderr")
        if se is None or not isinstance(se, (int, float)) or not math.isfinite(se) or se < 0:
            raise ParamsError(
                f"--params {path}: params.{n} has no usable stderr ({se!r}): the fit did not determine it; "
                "fix it in the fit or leave it out"
            )
        names.append(n)
        values[n] = v
        stderr[n] = float(se)
    fixed = doc.get("fixed") if isinstance(doc.get("fixed"), dict) else {}
    for n, d in fixed.items():  # the fit's fixed values of the parameters that matter: known, no error
        if n in MATERIAL + SCALE_PARAMS and n not in values and isinstance(d, dict):
            if isinstance(d.get("value"), (int, float)) and not isinstance(d.get("value"), bool):
                values[n] = float(d["value"])
    if not names:
        raise ParamsError(
            f"--params {path} fits none of {', '.join(MATERIAL + SCALE_PARAMS)}: nothing sets the critical "
            "rate's uncertainty"
        )
    cov_doc = doc.get("covariance")
    cov = {}
    if isinstance(cov_doc, dict) and all(isinstance(cov_doc.get(a), dict) for a in names):
        src = "covariance"
        for a in names:
            cov[a] = {b: float(cov_doc[a][b]) for b in names}
    else:
        src = "stderr and correlation"
        corr = doc.get("correlation") or {}
        for a in names:
            cov[a] = {}
            for b in names:
                r = 1.0 if a == b else (corr.get(a) or {}).get(b)
                if r is None:
                    r = 0.0 if a != b else 1.0
                cov[a][b] = float(r) * stderr[a] * stderr[b]
    return {"names": names, "values": values, "stderr": stderr, "cov": cov, "ignored": ignored, "covariance_from": src}


def apply_fit(scene, scales: Scales, values: dict):
    """(scene, scales) with the fitted values of MATERIAL and SCALE_PARAMS in place of theirs."""
    mat = {k: values[k] for k in MATERIAL if k in values}
    sc = scene.replace(**mat) if mat else scene
    over = {k: values[k] for k in SCALE_PARAMS if k in values}
    return sc, (replace(scales, **over) if over else scales)


def _norm_ppf(p: float) -> float:
    from scipy.stats import norm

    return float(norm.ppf(p))


def critical_with_uncertainty(scene, fracture_stress, scales: Scales, fit: dict, confidence: float = 0.95) -> dict:
    """critical_rate at the fitted values plus the interval keys (module docstring).  The fracture
    stress should carry its unit ("100 kPa"): its dimensionless value moves with omega_ratio."""
    if not 0.0 < confidence < 1.0:
        raise CriticalError(f"--confidence {confidence!r} must be in (0, 1), e.g. 0.95")
    sc0, s0 = apply_fit(scene, scales, fit["values"])
    base = critical_rate(sc0, fracture_stress, s0)
    out = dict(base)
    out.update(
        critical_rate_mm_h_interval=None,
        critical_fd_star_interval=None,
        safe_rate_mm_h=None,
        safe_fd_star=None,
        confidence=confidence,
        uncertainty_method=METHOD,
        params_used=list(fit["names"]),
        params_ignored=list(fit["ignored"]),
        covariance_from=fit["covariance_from"],
        rate_sd_ln=None,
    )
    if base["verdict"] != "critical":
        return out
    solves = base["solves"]

    def y_at(values):
        nonlocal solves
        sc, s = apply_fit(scene, scales, values)
        r = critical_rate(sc, fracture_stress, s)
        solves += r["solves"]
        if r["verdict"] != "critical":
            raise CriticalError(
                f"at {values} the verdict is {r['verdict']}: the interval crosses a verdict boundary; "
                "the linearisation does not hold"
            )
        rate = r["critical_fd_star"] * (s.rate_scale(sc.omega_ratio) if s.a_d is not None else 1.0)
        return math.log(rate)

    grad = {}
    for n in fit["names"]:
        se = fit["stderr"][n]
        v = fit["values"][n]
        if se == 0.0:
            grad[n] = 0.0
            continue
        ys = []
        for sign in (1.0, -1.0):
            vals = dict(fit["values"])
            vals[n] = v + sign * STEP_SIGMAS * se if n in LINEAR else v * math.exp(sign * STEP_SIGMAS * se / v)
            ys.append(y_at(vals))
        dx = 2 * STEP_SIGMAS * se if n in LINEAR else 2 * STEP_SIGMAS * se / v
        grad[n] = (ys[0] - ys[1]) / dx  # d y / d p (LINEAR) or d y / d ln p
    var = 0.0
    for a in fit["names"]:
        for b in fit["names"]:
            ja = grad[a] if a in LINEAR else grad[a] / fit["values"][a]
            jb = grad[b] if b in LINEAR else grad[b] / fit["values"][b]
            var += ja * fit["cov"][a][b] * jb
    sd = math.sqrt(max(var, 0.0))
    z2 = _norm_ppf(0.5 + confidence / 2.0)
    z1 = _norm_ppf(confidence)
    fd = base["critical_fd_star"]
    out["critical_fd_star_interval"] = [fd * math.exp(-z2 * sd), fd * math.exp(z2 * sd)]
    out["safe_fd_star"] = fd * math.exp(-z1 * sd)
    if base["critical_rate_mm_h"] is not None:
        r = base["critical_rate_mm_h"]
        out["critical_rate_mm_h_interval"] = [r * math.exp(-z2 * sd), r * math.exp(z2 * sd)]
        out["safe_rate_mm_h"] = r * math.exp(-z1 * sd)
    out["rate_sd_ln"] = sd
    out["gradient_ln_rate"] = grad
    out["solves"] = solves
    out["message"] += (
        f"; {100 * confidence:g} % interval from the fitted parameters ({', '.join(fit['names'])}; "
        f"{METHOD}, covariance from {fit['covariance_from']}): ln-rate sd {sd:.3g}"
    )
    return out
