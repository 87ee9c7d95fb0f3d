"""Coverage of the error estimates: on every case of config.COVERAGE_CASES, is each reported
``<key>_err`` at least the true error (against the scene's own reference, bench.reference)?

A case is (scene, cells, rtol): the default grid ladder (cells None) or one fixed grid.  Per key
with an estimate (max_s_theta, t_max_s_theta, t_crossover, t50, t90, t99, and a(t) at each of the
scene's times relative to |a0 - a_eq|) the ratio

    |x - x_ref| / (x_err + u_ref)

(u_ref the reference's own uncertainty, bench.reference.richardson; 0 for an error at round-off,
ROUNDOFF) is <= 1 where the estimate
covers the error.  Coverage per key: the share of cases with ratio <= 1 and the worst ratio, the
calibration scenes (config.CALIBRATION_SCENES: solver.policy's error-estimate constants and
rules were set on them) and the held-out ones apart.
"""

from __future__ import annotations

import math

from .config import CALIBRATION_SCENES, COVERAGE_CASES, REF_KEYS, make_scene

KEYS = REF_KEYS + ("a_at",)
# Round-off: an error within ROUNDOFF of the value's scale counts as covered (the quasi-static
# shortcut's a(t) = a0 - F_d* t is exact, its estimate 0; the reference agrees to ~5e-16).
ROUNDOFF = 1e-13


def _ratio(err: float, den: float, scale: float) -> float:
    """|x - x_ref| / (x_err + u_ref), 0 for an error at round-off of the scale."""
    if err <= ROUNDOFF * scale:
        return 0.0
    return err / den if den > 0 else math.inf


def _case_label(name, cells, rtol) -> str:
    return f"{name} " + (f"{cells} cells" if cells else "ladder") + f" rtol {rtol:g}"


def case_ratios(r: dict, ref: dict) -> dict:
    """key -> list of (error, estimate, reference uncertainty, ratio) of one result (relative
    to |x_ref| for the scalars, to |a0 - a_eq| for a(t)); keys without an estimate are left out."""
    out = {}
    for k in REF_KEYS:
        x, est, xr, u = r.get(k), r.get(k + "_err"), ref.get(k), ref.get(k + "_unc") or 0.0
        if est is None or x is None or xr is None or xr == 0.0:
            continue
        err = abs(x - xr)
        den = est + u
        out[k] = [(err / abs(xr), est / abs(xr), u / abs(xr), _ratio(err, den, abs(xr)))]
    span = abs(ref["a0"] - ref["a_eq"])
    rows = []
    for x, est, xr, u in zip(r.get("a_at") or [], r.get("a_at_err") or [], ref["a_at"], ref.get("a_at_unc") or []):
        if x is None or est is None or xr is None:
            continue
        u = u or 0.0
        err = abs(x - xr)
        den = est + u
        rows.append((err / span, est / span, u / span, _ratio(err, den, span)))
    if rows:
        out["a_at"] = rows
    return out


def run_cases(refs: dict, log, cases=COVERAGE_CASES) -> list:
    """One row per case: scene, cells, rtol, status, resolved, levels, and the per-key ratios."""
    from sweep.scene import run_scene

    rows = []
    for name, cells, rtol in cases:
        if name not in refs:
            continue
        r = run_scene(make_scene(name, rtol=rtol, cells=cells))
        ratios = case_ratios(r, refs[name])
        rows.append(
            dict(
                scene=name,
                cells=cells,
                rtol=rtol,
                status=r["status"],
                resolved=r.get("resolved"),
                levels=list(r.get("levels") or []),
                time_levels=list(r.get("time_levels") or []),
                method=r.get("method"),
                calibration=name in CALIBRATION_SCENES,
                ratios=ratios,
            )
        )
        worst = max((x[3] for v in ratios.values() for x in v), default=None)
        log(
            f"coverage {_case_label(name, cells, rtol):36s} {r['status']:9s} "
            + ("/".join(map(str, rows[-1]["levels"])) or r.get("method", ""))
            + (f" worst ratio {worst:.2g}" if worst is not None else " no estimate")
        )
    return rows


def summary(rows: list) -> dict:
    """(group, key) -> dict(n, covered, worst, worst_case) for group in calibration, held-out."""
    out = {}
    for row in rows:
        group = "calibration" if row["calibration"] else "held-out"
        for k, vals in row["ratios"].items():
            s = out.setdefault(f"{group}|{k}", dict(n=0, covered=0, worst=0.0, worst_case=None))
            for v in vals:
                s["n"] += 1
                s["covered"] += v[3] <= 1.0
                if v[3] >= s["worst"]:
                    s["worst"], s["worst_case"] = v[3], _case_label(row["scene"], row["cells"], row["rtol"])
    return out


def render(cov: dict) -> list:
    """The coverage section of the report (markdown lines)."""
    rows, summ = cov.get("rows", []), cov.get("summary", {})
    if not rows:
        return []
    scenes = sorted({r["scene"] for r in rows})
    calib = sorted({r["scene"] for r in rows if r["calibration"]})
    held = sorted({r["scene"] for r in rows if not r["calibration"]})
    L = [
        "### Coverage of the error estimates\n",
        f"{len(rows)} cases ({len(scenes)} scenes, each with its own reference; the default ladder at rtol "
        "1e-2, 1e-3, 1e-4 and a few fixed grids). Per key with an estimate: the share of values with "
        "|x - x_ref| <= x_err + u_ref (u_ref the reference's own uncertainty) and the worst ratio "
        "|x - x_ref| / (x_err + u_ref); a(t) counts each requested time, relative to |a0 - a_eq|.\n",
        f"- Calibration scenes ({len(calib)}; solver.policy's error-estimate constants and rules were set on them): "
        + ", ".join(calib)
        + ".",
        f"- Held-out scenes ({len(held)}; not used for any calibration): " + ", ".join(held) + ".\n",
    ]
    if cov.get("missing"):
        L.insert(-2, f"- Scenes of the set without a reference in this run: {', '.join(cov['missing'])}.")
    body = []
    for k in KEYS:
        cells = []
        for g in ("calibration", "held-out"):
            s = summ.get(f"{g}|{k}")
            if not s or not s["n"]:
                cells += ["-", "-", "-"]
                continue
            cells += [
                f"{s['covered']}/{s['n']} ({100.0 * s['covered'] / s['n']:.0f} %)",
                f"{s['worst']:.2g}",
                s["worst_case"] or "-",
            ]
        body.append([k, *cells])
    L.append("| key | calibration: covered | worst ratio | worst case | held-out: covered | worst ratio | worst case |")
    L.append("|---|---|---|---|---|---|---|")
    L += ["| " + " | ".join(b) + " |" for b in body]
    bad = [(r, k, v) for r in rows for k, vals in r["ratios"].items() for v in vals if v[3] > 1.0]
    L.append("")
    if bad:
        L.append(f"Values not covered ({len(bad)}):\n")
        for r, k, v in bad:
            L.append(
                f"- {_case_label(r['scene'], r['cells'], r['rtol'])}, {k}: error {v[0]:.2g}, estimate {v[1]:.2g}, "
                f"reference uncertainty {v[2]:.2g} (ratio {v[3]:.2g})"
            )
    else:
        L.append("Every value is covered (worst ratio <= 1 on every key, calibration and held-out).")
    return L + [""]
