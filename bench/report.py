"""Documents from the saved data of a run: docs/benchmarks.md, the png, the README headline.

A run is the dict that bench.run saves as docs/bench_runs.json (``meta``, ``scenes``, ``methods``,
``rows``, ``throughput``, ``compile``, ``references``, ``headline``, ``history``); everything here
is a pure function of it, so a saved run re-renders as measured (the settings a text quotes come
from ``meta.config`` of the run, not from today's bench.config).  The README's "Speed" headline is
the block between HEADLINE_START and HEADLINE_END, rendered from the ``headline`` of the last full
run and the ``history`` of the runs before it (tests/bench/test_bench_headline.py compares).
"""

from __future__ import annotations

import json
import math
import textwrap

from . import coverage
from .config import HEADLINE_SCENES, HISTORY_SHOWN, METHOD_LABELS

HEADLINE_START = "<!-- bench-headline:start: written by `python -m bench.run` from docs/bench_runs.json -->"
HEADLINE_END = "<!-- bench-headline:end -->"


# ----------------------------------------------------------------------------- data
def load_run(path) -> dict:
    return json.loads(path.read_text())


def dump_run(run: dict) -> str:
    return json.dumps(run, indent=1, default=float)


def with_history(run: dict, previous: dict | None) -> dict:
    """``run`` with the history of ``previous`` (the file it replaces) plus ``previous``'s own headline."""
    history = []
    if previous:
        history = list(previous.get("history", []))
        if previous.get("headline"):
            history.append(previous["headline"])
    return dict(run, history=history)


# ----------------------------------------------------------------------------- formatting
def table(header, rows) -> list:
    """A markdown table: one header row, the separator, one line per row (cells already strings)."""
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + ["| " + " | ".join(r) + " |" for r in rows]


def _section(title: str, intro: str, header, row, entries) -> list:
    """A section of the report: its heading, the paragraph that says what was measured and how, and a
    table of one row per entry (``row(entry)``: the cells, already strings); no entries (a part of
    the run that was skipped): no section."""
    rows = [row(e) for e in entries]
    return [f"## {title}\n", intro] + table(header, rows) + [""] if rows else []


def fmt_e(e) -> str:
    if e is None:
        return "-"
    if not math.isfinite(e):
        return "inf"
    return f"{e:.1e}"


def _f7(x):
    return "-" if x is None else f"{x:.7g}"


def _g2(x):
    return "-" if x is None else f"{x:.2g}"


def _x(r) -> str:
    return "-" if r is None else f"{r:.2g}x"


def best_at(rows, scene, method, target, key="target"):
    """The fastest ok run of ``method`` on ``scene`` whose ``key`` error is at most ``target``."""
    ok = [
        r
        for r in rows
        if r["scene"] == scene
        and r["method"] == method
        and r["status"] == "ok"
        and r["err"][key] is not None
        and r["err"][key] <= target
    ]
    return min(ok, key=lambda r: r["wall_s"]) if ok else None


def ratio(peer, b):
    """Peer's wall / the run's wall (None if either is missing)."""
    return None if (peer is None or b is None or not b["wall_s"] > 0) else peer["wall_s"] / b["wall_s"]


def _bound(est, err):
    """Is the ladder's estimate an upper bound of the true error?"""
    if err is None:
        return "-"
    if est is None:
        return "no estimate"
    if err <= est or err == 0.0:
        return "yes"
    return f"no ({err / est:.2g}x)" if est > 0 else "no (est 0)"


def _grids(r):
    if r.get("used") == "quasi-static":
        return "quasi-static"
    g = "/".join(map(str, r.get("levels") or []))
    if str(r.get("grid", "")).startswith("skin"):
        g = "skin " + g
    if r.get("time_levels"):
        g += " (t: " + "/".join(map(str, r["time_levels"])) + ")"
    return g


def _status(r):
    return r["status"] + (" (unresolved)" if r.get("resolved") == 0 else "")


def _cells_label(r):
    if r.get("used") == "quasi-static":
        return "auto: quasi-static"
    if r["method"] == "auto":
        return "auto " + "/".join(map(str, r.get("levels") or [])) if r.get("levels") else "auto"
    return str(r["cells"])


def _peer_cell(peer):
    return (
        "none in ladder"
        if peer is None
        else f"{1e3 * peer['wall_s']:.1f} ms ({peer['cells']}, {peer['tol']:g}; err {fmt_e(peer['err']['target'])})"
    )


def _fixed(run):
    return [m for m in run["methods"] if m != "auto"]


def _default_rows(run):
    target = run["meta"]["config"]["target"]
    return {r["scene"]: r for r in run["rows"] if r["method"] == "auto" and r["tol"] == target}


def _meets(r, target):
    # an unresolved run counts: status ok with the target error within the target
    return r["status"] == "ok" and r["err"]["target"] is not None and r["err"]["target"] <= target


# ----------------------------------------------------------------------------- benchmarks.md
def _header(run):
    meta, m, v = run["meta"], run["meta"]["machine"], run["meta"]["versions"]
    return [
        "# Work-precision benchmark of the scene solvers\n",
        f"Generated by `python -m bench.run{' --quick' if meta['quick'] else ''}` on {meta['date']} "
        f"(commit {meta['commit']}); total benchmark time {meta['total_s']:.0f} s.\n",
        f"Machine: {m['cpu']}, {m['cores']} cores, {m['system']} {m['machine']}; one process, one core per run. "
        f"Python {v['python']}, numba {v['numba']}, numpy {v['numpy']}, scipy {v['scipy']}.\n",
    ]


def _how(run):
    c = run["meta"]["config"]
    return [
        "## How it is measured\n",
        "- **Error** is relative to the tight reference (below): `max_s_theta`, `t_crossover`, `t99` relative "
        "errors; `a(t)` is max |a - a_ref| over the scene's three times divided by |a0 - a_eq| (the total change). "
        "**target** = max(error of max_s_theta, error of t_crossover), the accuracy the issue asks for (1e-3).\n"
        "- **Wall** is the median of 5 in-process runs of the whole call (`run_scene` or `solve_reference`, "
        "setup included), 3 runs if one run takes over 1 s, 1 run over 5 s (column `n`); compilation is "
        "excluded by a warm-up call and reported separately.\n"
        f"- Budgets: fixed-grid compiled runs get a step budget of {c['step_budget']} steps "
        "(`bench.runs.run_budgeted`; the default-settings runs keep the solver's own), the SciPy peer a wall budget "
        f"of {c['peer_wall_budget_s']:.0f} s; a run that exhausts it is listed "
        "with status `budget` (skipped: budget) and the error it had reached; it is never counted as meeting a "
        "target.\n"
        "- **scipy-bdf** is the peer: `solver.schemes.solve_reference`, SciPy's BDF on the same compiled RHS "
        "with the tridiagonal `jac_sparsity`, atol = rtol*1e-3, events on dense output.\n",
    ]


def _reference(run):
    s, c, refs = run["meta"]["ref_settings"], run["meta"]["config"], run["references"]
    L = [
        "## Tight reference\n",
        f"SciPy BDF at rtol {s['rtol']:g} on clustered grids of {', '.join(map(str, s['levels']))} cells "
        + "".join(f"({k}: {', '.join(map(str, v))}) " for k, v in c["ref_levels"].items())
        + ", "
        "Richardson-extrapolated (p = 2) where the observed order p_obs is in (1.5, 2.6), else the finest grid; "
        "`unc` is the size of the last correction (|d|/3 if extrapolated, |d| otherwise), a conservative "
        "bound on the reference's own error; "
        + "".join(
            f"{k}: `max_s_theta` and `t_crossover` on the skin grid ({', '.join(map(str, v))} cells, "
            "section *Skin-grid reference* below); "
            for k, v in c["ref_skin"].items()
        )
        + "cached in `docs/bench_reference.json`.\n",
    ]
    L += table(
        ["scene", "max_s_theta", "unc", "p_obs", "t_crossover", "unc", "p_obs", "t99", "unc"],
        [
            [name]
            + [
                f(refs[name][k + sfx])
                for k in ("max_s_theta", "t_crossover", "t99")
                for sfx, f in (("", _f7), ("_unc", _g2), ("_order", _g2))
                if k != "t99" or sfx != "_order"
            ]
            for name in run["scenes"]
        ],
    )
    return L + [""]


def _compile(run):
    comp = run.get("compile") or {}
    L = ["## Compile and cache load\n"]
    if not comp:
        L.append("- not measured in this run (`--no-compile`).")
    cb = comp.get("cold_build")
    if cb:
        L.append(_cold_build_line(cb))
    for label in ("cold", "warm") if comp else ():
        c = comp.get(label, {})
        if "error" in c:
            L.append(f"- {label}: failed: `{c['error'][-300:]}`")
            continue
        parts = ", ".join(f"{k} {c[k]:.2f} s" for k in c if k not in ("process_s", "total_s", "import_s"))
        L.append(
            f"- {label} ({'empty' if label == 'cold' else 'filled'} NUMBA_CACHE_DIR): "
            f"import {c['import_s']:.2f} s; "
            f"first 20-cell scene per method: {parts}; whole process {c['process_s']:.2f} s."
        )
    return L + [""]


def _cold_build_line(cb) -> str:
    """The cold-compile A/B of the default build (bench.runs.cold_build) as one line."""
    if "error" in cb:
        return f"- cold compile of the default build: not measured ({cb['error'][-300:]})"

    def side(k):
        runs = [r for r in cb[k] if "error" not in r]
        cpus = ", ".join(f"{r['cpu_s']:.1f}" for r in runs)
        med = cb[k + "_median_cpu_s"]
        return f"{med:.1f} s CPU (median of {cpus})" if med is not None else "failed"

    ratio = f"{cb['ratio']:.2f}" if cb.get("ratio") is not None else "-"
    return (
        f"- cold compile of the default build (`python -m sweep.warm`, an empty cache each, CPU seconds "
        f"of the process): A = commit {cb['base']} {side('A')}; B = this tree {side('B')}; B/A = {ratio}."
    )


# The error columns of the default settings' tables: the true error of max_s_theta and t_crossover,
# each with the ladder's estimate and whether the estimate bounds it, then the errors of t99 and a(t).
ERR_HEADER = ["err max_s_theta", "est", "bound", "err t_c", "est", "bound", "err t99", "err a(t)"]


def _err_cells(r) -> list:
    """The ERR_HEADER cells of a default-settings row."""
    e, est = r["err"], r.get("est", {})
    return [
        c for k in ("max_s_theta", "t_crossover") for c in (fmt_e(e[k]), fmt_e(est.get(k)), _bound(est.get(k), e[k]))
    ] + [fmt_e(e["t99"]), fmt_e(e["a_at"])]


def _default(run):
    """The headline for the DEFAULT settings (auto at rtol = target) and the grid ladder's error estimates."""
    rows, scenes, target = run["rows"], run["scenes"], run["meta"]["config"]["target"]
    auto = _default_rows(run)
    if not auto:
        return []
    L = [
        "### Default settings: `Scene(fd_star=..., rtol=1e-3)` (cells=None, method auto)\n",
        "The default scene: the grid ladder N0, 2 N0, ... (N0 from the drying Peclet number and rtol, max "
        "1600 cells) with Richardson extrapolation, ROS34PW2 at time tolerance rtol/4 (rtol for Pe >= 10), the "
        "solver's own step budget; for Pe >= 60 the stress peak and t_c come from runs stopped once final, on "
        "the skin grid (`skin` N0/2N0), and the time course from coarse runs to equilibrium (`t:` grids); "
        "`wall` is everything, the skin grid's two pilot runs (48 cells at rtol 1e-3) included. "
        "`est` is the ladder's own error estimate (`<key>_err` / |value|), `bound` says whether it is at least "
        "the true error. `peer @1e-3` is the fastest SciPy-BDF ladder entry whose target error is <= 1e-3; "
        "`peer @same` the fastest one at least as accurate as the default run (error floor 1e-8).\n",
    ]
    met, missed, ratios, body = [], [], {}, []
    for name in scenes:
        r = auto.get(name)
        if r is None:
            continue
        e = r["err"]
        ok = _meets(r, target)
        (met if ok else missed).append(name)
        peer = best_at(rows, name, "scipy-bdf", target)
        same = best_at(rows, name, "scipy-bdf", max(e["target"] or 0.0, 1e-8)) if ok else None
        ratios[name] = ratio(peer, r) if ok else None
        vs = [_x(ratio(peer, r)), _peer_cell(same), _x(ratio(same, r))] if ok else ["-", "-", "-"]
        body.append(
            [
                name,
                _status(r),
                _grids(r),
                f"{1e3 * r['wall_s']:.1f}",
                *_err_cells(r),
                "yes" if ok else "NO",
                _peer_cell(peer),
                *vs,
            ]
        )
    L += table(
        [
            "scene",
            "status",
            "grids",
            "wall ms",
            *ERR_HEADER,
            "target <= 1e-3",
            "peer @1e-3",
            "vs peer @1e-3",
            "peer @same",
            "vs peer @same",
        ],
        body,
    )
    L.append("")
    L.append(
        f"- The default settings meet the 1e-3 target (max_s_theta and t_crossover vs the reference) on "
        f"**{len(met)} of {len(met) + len(missed)}** benchmark scenes"
        + (f"; missed: {', '.join(missed)}." if missed else ".")
    )
    worst = max((auto[n] for n in met), key=lambda r: r["err"]["target"], default=None)
    if worst:
        L.append(
            f"- Worst achieved target error among them: {fmt_e(worst['err']['target'])} ({worst['scene']}); "
            f"worst over all four observables (incl. t99, a(t)): "
            f"{fmt_e(max(auto[n]['err']['all'] for n in met))}."
        )
    mid = [n for n in HEADLINE_SCENES if n in auto]
    if mid:
        L.append(
            "- Wall of the default run vs the tuned peer at 1e-3, F_d* 1e3..1e5 (issue target >= 10x, aim 30x): "
            + ", ".join(f"{n} {ratios[n]:.2g}x" if ratios.get(n) else f"{n} -" for n in mid)
            + "."
        )
    all_r = [v for v in ratios.values() if v]
    if all_r:
        L.append(f"- Over all scenes where the peer reaches 1e-3: {min(all_r):.2g}x .. {max(all_r):.2g}x.")
    L.append("")
    L.append("### Error estimates of the grid ladder (default settings at three rtol)\n")
    verdict, body = {}, []
    for name in scenes:
        for r in sorted((r for r in rows if r["method"] == "auto" and r["scene"] == name), key=lambda r: -r["tol"]):
            e, est = r["err"], r.get("est", {})
            b1, b2 = _bound(est.get("max_s_theta"), e["max_s_theta"]), _bound(est.get("t_crossover"), e["t_crossover"])
            verdict.setdefault(name, []).extend(
                [(r["tol"], k, b) for k, b in (("max_s_theta", b1), ("t_crossover", b2)) if b != "-"]
            )
            body.append(
                [
                    name,
                    f"{r['tol']:g}",
                    _status(r),
                    _grids(r),
                    f"{1e3 * r['wall_s']:.1f}",
                    *_err_cells(r),
                ]
            )
    L += table(["scene", "rtol", "status", "grids", "wall ms", *ERR_HEADER], body)
    L.append("")
    L.append("Is the estimate an upper bound of the true error? Per scene (over the rtol above):\n")
    for name in scenes:
        v = verdict.get(name, [])
        if not v:
            continue
        bad = [f"{k} at rtol {t:g}: {b}" for t, k, b in v if b != "yes"]
        L.append(
            f"- {name}: " + ("yes, at every rtol and observable." if not bad else "not always; " + "; ".join(bad) + ".")
        )
    return L + [""]


def _tuned(run):
    rows, scenes, fixed, target = run["rows"], run["scenes"], _fixed(run), run["meta"]["config"]["target"]
    others = [m for m in fixed if m != "scipy-bdf"]
    L = [
        f"### Tuned fixed grid: fastest ladder entry with target error <= {target:g}, and ratio to the peer\n",
        "Per scene and method, the fastest ladder entry whose target error (max_s_theta and t_crossover) is "
        "at most 1e-3; `vs peer` = peer's wall / method's wall at that matched accuracy. The last columns do the "
        "same with all four observables (max_s_theta, t_crossover, t99, a(t)) within 1e-3.\n",
    ]
    vs = [f"{mm} vs peer" for mm in others]
    header = ["scene"] + [f"{mm} (cells, tol): wall, error" for mm in fixed] + vs + ["all-4 " + vs[0]] + vs[1:]
    body = []
    for name in scenes:
        cells = []
        for mm in fixed:
            b = best_at(rows, name, mm, target)
            cells.append(
                "none meets 1e-3"
                if b is None
                else f"({b['cells']}, {b['tol']:g}): {1e3 * b['wall_s']:.1f} ms, {fmt_e(b['err']['target'])}"
            )
        peer, peer_all = best_at(rows, name, "scipy-bdf", target), best_at(rows, name, "scipy-bdf", target, key="all")
        body.append(
            [name]
            + cells
            + [_x(ratio(peer, best_at(rows, name, mm, target))) for mm in others]
            + [_x(ratio(peer_all, best_at(rows, name, mm, target, key="all"))) for mm in others]
        )
    L += table(header, body)
    L.append("")
    for mm in others:
        parts = [
            f"{name} {_x(ratio(best_at(rows, name, 'scipy-bdf', target), best_at(rows, name, mm, target)))}"
            for name in HEADLINE_SCENES
            if name in scenes
        ]
        if parts:
            L.append(f"- {mm} on its best fixed grid vs the peer at 1e-3, F_d* 1e3..1e5: " + ", ".join(parts) + ".")
    return L + [""]


def _throughput(run):
    thr = run.get("throughput") or {}
    if not thr:
        return []
    L = ["## Fracture-map throughput (default settings)\n"]
    ip = thr.get("in_process")
    if ip:
        L.append(
            f"- **In-process, 1 core**: the fracture-map workload ({run['meta']['config']['fracture_map']}: "
            f"{ip['scenes']} scenes, "
            f"`Scene(fd_star=..., beta=...)` defaults, rtol 1e-3, "
            f"`sweep.scene.run_batch`) took {ip['wall_s']:.1f} s: **{ip['scenes_per_s']:.2f} scenes/s** "
            f"(~{2 * ip['scenes_per_s']:.1f} scenes/s on two cores if it scaled perfectly; issue target >= 20 "
            f"on two cores). Status {ip['status']}; finest grid of the ladder {ip['finest']}."
        )
        L.append(
            "- Wall by decade of fd_star, [10^k, 10^(k+1)) (s): "
            + ", ".join(f"{k}: {v:.1f}" for k, v in ip["wall_by_decade"].items())
            + "; slowest: "
            + ", ".join(
                f"fd {p['fd_star']:.3g}/beta {p['beta']}: {p['wall_s']:.1f} s ({p['finest']} cells)"
                for p in ip["slowest"][:3]
            )
            + "."
        )
    tw = thr.get("two_workers")
    if tw:
        L.append(
            f"- **Two cores** (the issue's measure): the same {tw['scenes']} scenes on a LocalCluster of "
            f"{tw['workers']} worker processes (`sweep.pipeline.execute.Dask` + `{tw.get('path', 'fan_out')}`"
            + (", the task path of `run_study`" if tw.get("path") else "")
            + ", 4 scenes per task, longest "
            f"first; workers started and warm, timed from the first submit to the last result, median of "
            f"{len(tw['walls_s'])}: " + ", ".join(f"{w:.2f}" for w in tw["walls_s"]) + f" s): "
            f"**{tw['scenes_per_s']:.1f} scenes/s** (issue target >= 20); status {tw['status']}."
        )
    st = thr.get("study")
    if st:
        if st.get("scenes_per_s"):
            L.append(
                f"- **`{st['command']}`** (the larger study file: fd_star 1e1..1e7 + inf x 3 beta = "
                f"{st['scenes']} scenes, LocalCluster of 2 worker processes, wall from process start incl. "
                f"cluster start-up, compile-cache load and writing the NetCDF): {st['wall_s']:.1f} s = "
                f"**{st['scenes_per_s']:.2f} scenes/s**; status {st['status']}."
            )
        else:
            L.append(
                f"- `{st['command']}`: did not finish normally (rc {st['rc']}) after {st['wall_s']:.0f} s "
                f"(timeout {run['meta']['config']['study_timeout_s']:.0f} s): `{st.get('tail', '')[-300:]}`"
            )
    if "error" in thr:
        L.append(f"- failed: `{thr['error']}`")
    return L + [""]


def _fields(run):
    fc = run.get("fields") or {}
    cfg = run["meta"]["config"]
    target = cfg.get("fields_target", 1.5)

    def row(item):
        name, r = item
        lo, hi = r["ratio_range"]
        return [
            name,
            f"{r['plain_s'] * 1e3:.1f}",
            f"{r['fields_s'] * 1e3:.1f}",
            f"{r['fields_solve_s'] * 1e3:.1f}",
            f"**{r['ratio']:.2f}x** [{lo:.2f}, {hi:.2f}]",
            "yes" if r["ratio"] <= target else "no",
            f"{r['plain_grid']} {r['plain_levels']}",
            f"{r['fields_levels']}",
            f"{r['nbytes'] / 1e6:.2f}",
        ]

    return _section(
        "Fields cost",
        f"`scene_fields(scene, T)` with {cfg.get('fields_times', 50)} times (t = 0 and log-spaced over "
        "[t_final 1e-6, t_final] of the plain run) against `run_scene(scene)`: whole calls in one process, "
        "alternated pair by pair after a warm-up, medians (ratio: the median of the pairwise ratios, its range "
        f"in brackets). The fields call returns the Dataset (fields of the two finest grids of the ladder, the "
        f"error estimate, isolines, the t_step series); the issue's target: at most {target}x.\n",
        [
            "scene",
            "plain (ms)",
            "with fields (ms)",
            "of which the ladder's solves (ms)",
            "ratio",
            f"<= {target}x",
            "plain ladder",
            "fields ladder",
            "Dataset (MB)",
        ],
        row,
        fc.items(),
    )


def _critical(run):
    cq = run.get("critical") or {}

    def row(r):
        fc, fe = r.get("critical_fd_star"), r.get("critical_fd_star_err")
        return [
            f"{r['fracture_stress']:g}",
            r["verdict"],
            "-" if fc is None else f"{fc:.5g}" + ("" if fe is None else f" +- {fe:.2g}"),
            f"{r['solves']}",
            f"**{r['wall_s']:.2f}**",
            ", ".join(f"{w:.2f}" for w in r["walls_s"]),
            f"{r['warm_wall_s'] * 1e3:.2f} ({r['warm_solves']} solves)",
        ]

    return _section(
        "Critical drying rate queries",
        "`sweep.analysis.critical.critical_rate(Scene(mu0=0, mu=-5e3), s_f)` (`python -m sweep critical`): the paper's "
        "drying scene at the default settings, each fracture stress s_f (units of kB T/Omega_p) from an empty "
        "memo, median of the repeats; then the same query again with the memo warm.\n",
        ["s_f", "verdict", "critical F_d*", "solves", "wall (s)", "repeats (s)", "memo warm (ms)"],
        row,
        cq.values(),
    )


def _protocol(run):
    pq = run.get("protocol") or {}
    f = lambda x: "-" if x is None else f"{x:.4g}"  # noqa: E731

    def row(r):
        return [
            str(r["fracture_stress"]),
            r["verdict"],
            f"**{r['cpu_s']:.1f}**",
            f"{r['wall_s']:.1f}",
            f"{r['solves']} + {r['ladder_runs']} ladders",
            f(r["drying_time_h"]),
            f(r["constant_drying_time_h"]),
            f(r["speedup"]),
            ", ".join(f"{k}: {f(v)}" for k, v in r["staged"].items()) or "-",
        ]

    return _section(
        "Stress-limited schedule queries",
        "`sweep.analysis.schedule.stress_limited_schedule` (`gelsweep protocol --fracture-stress S --a-d 0.76mm`): "
        "the paper's drying scene, one query per fracture stress from an empty memo (the constant critical rate, "
        "the schedule and its 2/3/5-stage recipes); CPU seconds of the query (target: under 30 s on 2 cores) "
        "and wall.\n",
        ["fracture stress", "verdict", "CPU (s)", "wall (s)", "solves", "schedule (h)", "constant (h)", "speedup",
         "recipes (h)"],
        row,
        pq.values(),
    )  # fmt: skip


def _skin(run):
    """The skin-grid peak references beside the clustered-grid ones they replace."""
    refs = run["references"]
    names = [n for n in run["scenes"] if refs[n].get("skin")]
    if not names:
        return []
    L = ["## Skin-grid reference for the stress peak\n"]
    for name in names:
        r, sk = refs[name], refs[name]["skin"]
        L.append(
            f"{name}: `max_s_theta` and `t_crossover` from SciPy BDF on the skin grid (r_skin = "
            f"{sk['r_skin']:.4f}, {'/'.join(str(lv['cells']) for lv in sk['levels'])} cells; "
            f"{sum(lv['wall_s'] for lv in sk['levels']):.0f} s); the clustered-grid reference "
            f"({'/'.join(str(lv['cells']) for lv in r['levels'])} cells) beside it.\n"
        )
        f2 = lambda x: "-" if x is None else f"{x:.2f}"  # noqa: E731
        body = []
        for k in ("max_s_theta", "t_crossover"):
            cv, cu, cp = sk["clustered"][k]
            body.append(
                [
                    k,
                    ", ".join(f"{lv[k]:.7g}" for lv in sk["levels"]),
                    f2(r[k + "_order"]),
                    f"{r[k]:.7g}",
                    f"{r[k + '_unc']:.1e}",
                    ", ".join(f"{lv[k]:.7g}" for lv in r["levels"]),
                    f2(cp),
                    f"{cv:.7g}",
                    f"{cu:.1e}",
                    f"{abs(cv - r[k]) / abs(r[k]):.1e}",
                ]
            )
        L += table(
            [
                "observable",
                "skin levels",
                "p_obs",
                "skin reference",
                "unc",
                "clustered levels",
                "p_obs",
                "clustered reference",
                "unc",
                "clustered vs skin",
            ],
            body,
        )
        L.append("")
    return L


def _work_precision(run, png_name):
    L = ["## Work-precision table\n", "Every run of the ladder; the achieved error is printed next to every timing.\n"]
    body = []
    for r in run["rows"]:
        e = r["err"]
        body.append(
            [
                r["scene"],
                r["method"],
                _cells_label(r),
                f"{r['tol']:g}",
                r["status"],
                f"{1e3 * r['wall_s']:.2f}",
                str(r["reps"]),
            ]
            + [fmt_e(e[k]) for k in ("max_s_theta", "t_crossover", "t99", "a_at", "target")]
            + [str(r["steps"]), str(r["rhs_evals"])]
        )
    L += table(
        [
            "scene",
            "method",
            "cells",
            "tol",
            "status",
            "wall ms",
            "n",
            "err max_s_theta",
            "err t_c",
            "err t99",
            "err a(t)",
            "target",
            "steps",
            "RHS",
        ],
        body,
    )
    skipped = [r for r in run["rows"] if r["status"] != "ok"]
    L.append("")
    if skipped:
        L.append(f"{len(skipped)} runs did not finish normally (budget or failure): listed above with their status.\n")
    L.append(f"![work-precision]({png_name})\n")
    L.append(
        "The plot shows the largest relative error of the four observables (max_s_theta, t_crossover, t99, "
        "a(t)); the headline table uses max_s_theta and t_crossover (the issue's target) and, separately, "
        "all four.\n"
    )
    return L


def render_report(run: dict, png_name: str) -> str:
    """docs/benchmarks.md of ``run``; ``png_name`` is the work-precision plot beside it."""
    L = _header(run) + _how(run) + _reference(run) + _compile(run) + ["## Headline\n"]
    L += (
        _default(run)
        + coverage.render(run.get("coverage") or {})
        + _tuned(run)
        + _throughput(run)
        + _fields(run)
        + _critical(run)
        + _protocol(run)
        + _skin(run)
        + _work_precision(run, png_name)
    )
    return "\n".join(L) + "\n"


# ----------------------------------------------------------------------------- README headline
def headline(run: dict) -> dict:
    """The README's numbers of a run, as data: default settings vs the peer, best fixed grids,
    fracture-map throughput, the study file, compile times."""
    rows, target, scenes = run["rows"], run["meta"]["config"]["target"], run["scenes"]
    auto = _default_rows(run)
    met = [n for n in scenes if n in auto and _meets(auto[n], target)]
    worst = max(met, key=lambda n: auto[n]["err"]["target"], default=None)
    out = {
        "date": run["meta"]["date"],
        "commit": run["meta"]["commit"],
        "target": target,
        "step_budget": run["meta"]["config"]["step_budget"],
    }
    peer = {n: best_at(rows, n, "scipy-bdf", target) for n in HEADLINE_SCENES if n in scenes}
    if auto:
        out["default"] = {
            "scenes": len(auto),
            "met": len(met),
            "missed": [n for n in scenes if n in auto and n not in met],
            "worst_scene": worst,
            "worst_target": auto[worst]["err"]["target"] if worst else None,
            "worst_all": max((auto[n]["err"]["all"] for n in met), default=None),
            "vs_peer": {n: ratio(p, auto.get(n)) if n in met else None for n, p in peer.items()},
        }
    drying = [n for n in scenes if n.startswith("dry_")]
    out["fixed"] = {
        m: {
            "vs_peer": {n: ratio(p, best_at(rows, n, m, target)) for n, p in peer.items()},
            "drying_met": sum(best_at(rows, n, m, target) is not None for n in drying),
            "drying": len(drying),
        }
        for m in _fixed(run)
        if m != "scipy-bdf"
    }
    thr = run.get("throughput") or {}
    ip, tw, st = thr.get("in_process"), thr.get("two_workers"), thr.get("study")
    if ip or tw:
        out["fracture_map"] = {
            "workload": run["meta"]["config"]["fracture_map"],
            "scenes": (tw or ip)["scenes"],
            "in_process": ip and ip["scenes_per_s"],
            "two_workers": tw and tw["scenes_per_s"],
            "workers": tw and tw["workers"],
            "repeats": tw and len(tw["walls_s"]),
        }
    if st:
        out["study"] = {k: st.get(k) for k in ("command", "rc", "scenes", "wall_s", "status")}
    fc = run.get("fields") or {}
    if fc:
        out["fields"] = {
            "times": next(iter(fc.values()))["times"],
            "ratio": {n: r["ratio"] for n, r in fc.items()},
            "target": run["meta"]["config"].get("fields_target", 1.5),
        }
    cq = run.get("critical") or {}
    if cq:
        out["critical"] = {
            "walls": {k: r["wall_s"] for k, r in cq.items()},
            "solves": {k: r["solves"] for k, r in cq.items()},
        }
    comp = run.get("compile") or {}
    if "import_s" in comp.get("cold", {}) and "process_s" in comp.get("warm", {}):
        out["compile"] = {
            "cold": {m: comp["cold"][m] for m in _fixed(run) if m != "scipy-bdf" and m in comp["cold"]},
            "warm_process_s": comp["warm"]["process_s"],
        }
    cb = comp.get("cold_build") or {}
    if cb.get("ratio") is not None:
        out.setdefault("compile", {})["cold_build"] = {
            "base": cb["base"],
            "A_cpu_s": cb["A_median_cpu_s"],
            "B_cpu_s": cb["B_median_cpu_s"],
            "ratio": cb["ratio"],
        }
    return out


def _fill(text: str, indent: str = "  ") -> str:
    """One paragraph (or list item: continuation lines indented) wrapped at 100 columns, as the README is."""
    return textwrap.fill(text, width=100, subsequent_indent=indent, break_long_words=False, break_on_hyphens=False)


def _decade(n: str) -> str:
    return n.split("_", 1)[1]  # "dry_1e3" -> "1e3"


def _s(t: float) -> str:
    return f"{t:.1f} s" if t >= 1.0 else f"{t:.2f} s"


def _fixed_phrase(label: str, f: dict, first: bool, budget: int) -> str:
    got = {n: r for n, r in f["vs_peer"].items() if r is not None}
    none = [_decade(n) for n, r in f["vs_peer"].items() if r is None]
    if first:
        parts = [
            f"{_x(r)} ({_decade(n)})" if r is not None else f"no run within 1e-3 ({_decade(n)})"
            for n, r in f["vs_peer"].items()
        ]
        return f"{label} reaches 1e-3 " + ", ".join(parts[:-1]) + " and " + parts[-1] + " faster than the peer"
    if not got and f["drying_met"] == 0:
        return (
            f"{label} reaches 1e-3 on none of the {f['drying']} drying scenes within its step budget ({budget} steps)"
        )
    if not got:
        return (
            f"{label} reaches 1e-3 at none of F_d* {', '.join(none)} (on {f['drying_met']} of the "
            f"{f['drying']} drying scenes)"
        )
    lo, hi = min(got.values()), max(got.values())
    s = f"{label} {lo:.2g}x" if f"{lo:.2g}" == f"{hi:.2g}" else f"{label} {lo:.2g}-{hi:.2g}x"
    return s + (f" (no run within 1e-3 at {', '.join(none)})" if none else "")


def render_headline(run: dict) -> str:
    """The README's Speed headline block (markers included) from the saved runs file."""
    h = run["headline"]
    L = [
        _fill(
            f"Headline of the last full run ({h['date']}, commit {h['commit']}; every number below is from that run):",
            indent="",
        ),
        "",
    ]
    d = h.get("default")
    if d:
        ratios = [_x(r) for r in d["vs_peer"].values()]
        L.append(
            _fill(
                f"- With the **default settings** (`rtol = 1e-3`: grid ladder with Richardson extrapolation and error "
                f"estimates, peak-stopped runs on the skin grid for fast drying) {d['met']} of {d['scenes']} benchmark "
                f"scenes land within 1e-3 on `max_s_theta` and `t_crossover`"
                + (f" (missed: {', '.join(d['missed'])})" if d["missed"] else "")
                + (
                    f" (worst {fmt_e(d['worst_target'])}, {d['worst_scene']}; {fmt_e(d['worst_all'])} over all four "
                    f"observables with `t99` and `a(t)`)"
                    if d["worst_scene"]
                    else ""
                )
                + f", **{', '.join(ratios[:-1])} and {ratios[-1]} faster** than the tuned peer "
                "(SciPy's BDF on the same "
                f"compiled right-hand side with the tridiagonal sparsity) at 1e-3 for F_d* = "
                + ", ".join(_decade(n) for n in d["vs_peer"])
                + "."
            )
        )
    fx = h.get("fixed") or {}
    if fx:
        phrases = [
            _fixed_phrase(METHOD_LABELS.get(m, m), f, i == 0, h["step_budget"]) for i, (m, f) in enumerate(fx.items())
        ]
        L.append(_fill(f"- On its best fixed grid {'; '.join(phrases)}."))
    fm = h.get("fracture_map")
    if fm:
        two = (
            f"**{fm['two_workers']:.1f} scenes/s on {fm['workers']} worker processes** (median of "
            f"{fm['repeats']}; the issue's target is 20)"
            if fm["two_workers"]
            else ""
        )
        one = f"{fm['in_process']:.1f} scenes/s in one process" if fm["in_process"] else ""
        L.append(
            _fill(
                f"- **Fracture-map workload** ({fm['workload']}, {fm['scenes']} scenes, default settings): "
                + " and ".join(p for p in (two, one) if p)
                + "."
            )
        )
    st = h.get("study")
    if st:
        status = ", ".join(f"{v} {k}" for k, v in (st["status"] or {}).items()) or "none read"
        L.append(
            _fill(
                f"- `{st['command']}` ({st['scenes']} scenes): "
                + (
                    f"{st['wall_s']:.1f} s from process start; {status}."
                    if st["rc"] == 0
                    else f"did not finish normally (rc {st['rc']}) after {st['wall_s']:.0f} s."
                )
            )
        )
    fh = h.get("fields")
    if fh:
        L.append(
            _fill(
                f"- **Fields on request** (`scene_fields(scene, T)`, {fh['times']} times, the whole call "
                f"against the scene without; issue target {fh['target']}x): "
                + ", ".join(f"{n} {r:.2f}x" for n, r in fh["ratio"].items())
                + "."
            )
        )
    ch = h.get("critical")
    if ch:
        L.append(
            _fill(
                "- **Critical drying rate** (`python -m sweep critical`, the paper's drying scene, default settings, "
                "from an empty memo): "
                + ", ".join(f"s_f = {k}: {w:.2f} s ({ch['solves'][k]} solves)" for k, w in ch["walls"].items())
                + "."
            )
        )
    c = h.get("compile")
    if c and c.get("cold"):
        (m0, t0), rest = list(c["cold"].items())[0], list(c["cold"].items())[1:]
        L.append(
            _fill(
                f"- Cold start (empty numba cache, fresh process): the first 20-cell scene compiles in "
                f"{_s(t0)} ({METHOD_LABELS.get(m0, m0)})"
                + (
                    "; then " + ", ".join(f"{METHOD_LABELS.get(m, m)} {_s(t)}" for m, t in rest) + " more"
                    if rest
                    else ""
                )
                + f"; a later process loads the cache and runs them all in {_s(c['warm_process_s'])}."
            )
        )
    cb = (c or {}).get("cold_build")
    if cb:
        L.append(
            _fill(
                f"- Cold compile of the default build (`python -m sweep.warm`, CPU seconds, empty caches): "
                f"{cb['B_cpu_s']:.1f} s against {cb['A_cpu_s']:.1f} s at commit {cb['base']} "
                f"({cb['ratio']:.2f}x)."
            )
        )
    hist = list(reversed(run.get("history") or []))[:HISTORY_SHOWN]
    if hist:
        items = []
        for e in hist:
            dv = (e.get("default") or {}).get("vs_peer") or {}
            fm = e.get("fracture_map") or {}
            rates = "/".join("-" if fm.get(k) is None else f"{fm[k]:.1f}" for k in ("two_workers", "in_process"))
            items.append(
                f"{e['date']} (commit {e['commit']}): {'/'.join(_x(r) for r in dv.values())}, {rates} scenes/s"
            )
        L.append(
            _fill(
                "- Earlier runs (newest first; default settings vs the peer at F_d* "
                + "/".join(_decade(n) for n in HEADLINE_SCENES)
                + "; fracture map on two workers / one process): "
                + "; ".join(items)
                + "."
            )
        )
    return "\n".join([HEADLINE_START] + L + [HEADLINE_END])


def headline_block(readme: str) -> str:
    """The headline block of README text, markers included; ValueError if it is not there exactly once."""
    if readme.count(HEADLINE_START) != 1 or readme.count(HEADLINE_END) != 1:
        raise ValueError(f"the headline markers {HEADLINE_START} ... {HEADLINE_END} are not there exactly once")
    i = readme.index(HEADLINE_START)
    j = readme.index(HEADLINE_END, i) + len(HEADLINE_END)
    return readme[i:j]


def with_headline(readme: str, block: str) -> str:
    """README text with its headline block replaced by ``block``."""
    return readme.replace(headline_block(readme), block)


# ----------------------------------------------------------------------------- png
def plot(run: dict, png_path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows, methods, scenes, target = run["rows"], run["methods"], run["scenes"], run["meta"]["config"]["target"]
    ncol = min(5, len(scenes))
    nrow = math.ceil(len(scenes) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 3.2 * nrow), squeeze=False)
    colours = {"rosenbrock": "C0", "rkc": "C2", "explicit": "C3", "scipy-bdf": "C1", "ros2": "C4", "auto": "k"}
    markers = {25: "v", 50: "o", 100: "s", 200: "^", 400: "D", None: "*"}
    for ax, name in zip(axes.flat, scenes):
        for mm in methods:
            for c in sorted({r["cells"] for r in rows if r["method"] == mm}, key=lambda c: -1 if c is None else c):
                pts = sorted(
                    (r["wall_s"], max(r["err"]["all"], 1e-9))
                    for r in rows
                    if r["scene"] == name
                    and r["method"] == mm
                    and r["cells"] == c
                    and r["status"] in ("ok", "unresolved")
                    and math.isfinite(r["err"]["all"])
                )
                if pts:
                    x, y = zip(*pts)
                    ax.plot(
                        x,
                        y,
                        marker=markers.get(c, "x"),
                        color=colours.get(mm, "k"),
                        ms=7 if c is None else 4,
                        lw=1.4 if c is None else 0.8,
                        label=f"{mm} (default, rtol ladder)" if c is None else f"{mm} {c}",
                    )
        ax.axhline(target, color="0.6", ls="--", lw=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("wall time [s] (median)", fontsize=8)
        ax.set_ylabel("max error of max_s_theta, t_c, t99, a(t)", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(scenes) :]:
        ax.axis("off")
    h, lab = [], []
    for ax in axes.flat:
        for hh, ll in zip(*ax.get_legend_handles_labels()):
            if ll not in lab:
                h.append(hh)
                lab.append(ll)
    fig.legend(h, lab, loc="lower center", ncol=min(8, max(1, len(lab))), fontsize=7)
    fig.suptitle(
        "Work-precision: largest error of the four observables vs wall time "
        "(markers: cells; lines: tolerance ladder; floor 1e-9)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.08, 1, 0.96))
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
