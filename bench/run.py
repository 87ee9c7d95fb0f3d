"""Work-precision benchmark in the style of the SciML benchmarks.

For each scene and each method at a ladder of (cells, tolerance): the error of max_s_theta,
t_crossover, t99 and a(t) against a tight reference, against wall time (median of repeated
in-process runs, compile excluded).  Compile time of a cold start and the warm-cache load are
measured apart, in subprocesses with their own NUMBA_CACHE_DIR.

Reference: kernels.reference.solve_reference (SciPy BDF on the same compiled RHS) at rtol 1e-10
on three clustered grids (200, 400, 800 cells), Richardson-extrapolated with the observed order
when that order is ~2 (else the finest grid).  Cached in docs/bench_reference.json together with
the settings and a hash of the kernel sources that define the model; recomputed when either changes.

    python -m bench.run            # full run (~15-20 min on the 2-core machine, reference included)
    python -m bench.run --quick    # subset, writes docs/benchmarks_quick.md and *_quick.png
"""
from __future__ import annotations

import argparse
import datetime as _dt
import hashlib
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
REF_PATH = DOCS / "bench_reference.json"
INF = math.inf

# name: (Scene keyword arguments, times for a(t)); times ~ (t50/5, t50, t90) of each scene.
SCENES = {
    "dry_1e1": (dict(fd_star=1e1), (0.05, 0.2, 0.4)),
    "dry_1e2": (dict(fd_star=1e2), (5e-3, 2e-2, 4e-2)),
    "dry_1e3": (dict(fd_star=1e3), (5e-4, 2e-3, 4e-3)),
    "dry_1e4": (dict(fd_star=1e4), (5e-5, 2e-4, 4e-4)),
    "dry_1e5": (dict(fd_star=1e5), (5e-6, 2e-5, 8e-5)),
    "dry_1e6": (dict(fd_star=1e6), (2e-6, 1e-5, 6e-5)),
    "dry_inf": (dict(fd_star=INF), (2e-6, 1e-5, 6e-5)),
    "swell": (dict(mu0=-5e3, mu=0.0), (4e-4, 2e-3, 1e-2)),
    "small_swell": (dict(mu0=-5e3, mu=-4.3e3), (1e-6, 6e-6, 4e-5)),
    "small_dry": (dict(mu0=-4.3e3, mu=-5e3), (1e-6, 6e-6, 3e-5)),
}
QUICK_SCENES = ("dry_1e3", "dry_1e4", "small_swell")

REF_SETTINGS = dict(levels=(200, 400, 800), rtol=1e-10, atol_over_rtol=1e-3, grid="clustered", settle=1e-5)
QUICK_REF_SETTINGS = dict(levels=(100, 200, 400), rtol=1e-9, atol_over_rtol=1e-3, grid="clustered", settle=1e-5)
REF_SOURCES = ("kernels/fv.py", "kernels/laws.py", "kernels/grid.py", "kernels/observe.py", "kernels/reference.py")

CELLS = (50, 100, 200, 400)
LADDERS = {  # methods of sweep.scene.METHODS without a ladder here get DEFAULT_LADDER
    "rosenbrock": [(c, t) for c in CELLS for t in (1e-2, 1e-3, 1e-4, 1e-5)],
    "rkc": [(c, t) for c in CELLS for t in (1e-2, 1e-3, 1e-4, 1e-5)],
    "ros2": [(c, t) for c in CELLS for t in (1e-2, 1e-3, 1e-4)],
    "explicit": [(c, 1e-3) for c in (25, 50, 100)],
    "scipy-bdf": [(c, t) for c in CELLS for t in (1e-3, 1e-4, 1e-5, 1e-6)],
}
DEFAULT_LADDER = [(c, t) for c in CELLS for t in (1e-2, 1e-3, 1e-4, 1e-5)]
QUICK_DEFAULT_LADDER = [(c, t) for c in (50, 100) for t in (1e-2, 1e-3, 1e-4)]
QUICK_LADDERS = {
    "rosenbrock": [(c, t) for c in (50, 100) for t in (1e-2, 1e-3, 1e-4)],
    "rkc": [(c, t) for c in (50, 100) for t in (1e-2, 1e-3, 1e-4)],
    "explicit": [(50, 1e-3)],
    "scipy-bdf": [(c, t) for c in (50, 100) for t in (1e-4, 1e-5)],
}
# per-run budgets: compiled runs get a step budget (sweep.scene.MAX_STEPS, set for the benchmark
# only), the SciPy peer a wall-time budget; a run that exhausts it is recorded, not timed as a success
STEP_BUDGET = 60_000
PEER_WALL_BUDGET = 30.0
TARGET = 1e-3


# ----------------------------------------------------------------------------- helpers
def make_scene(name, **over):
    from sweep.scene import Scene

    kw, times = SCENES[name]
    return Scene(**kw, times=times, **over)


def source_hash():
    h = hashlib.sha256()
    for p in REF_SOURCES:
        h.update((ROOT / p).read_bytes())
    return h.hexdigest()[:16]


def versions():
    import numba
    import scipy

    return {"python": platform.python_version(), "numba": numba.__version__, "numpy": np.__version__,
            "scipy": scipy.__version__}


def machine():
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "system": f"{platform.system()} {platform.release()}",
            "machine": platform.machine()}


def git_commit():
    """Short HEAD, plus the solver files that differ from it (the benchmark runs the working tree)."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "kernels", "sweep/scene.py"], cwd=ROOT,
                               capture_output=True, text=True, check=True).stdout.split("\n")
        dirty = [ln[3:] for ln in dirty if ln.strip()]
        return head + (f" + uncommitted changes in {', '.join(dirty)}" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _obs(r):
    """The benchmarked observables of a result dict."""
    return {"max_s_theta": r["max_s_theta"], "t_crossover": r["t_crossover"], "t99": r["t99"],
            "a_at": list(r["a_at"])}


# ----------------------------------------------------------------------------- reference
def _richardson(vals):
    """Extrapolate three levels (h, h/2, h/4) of one quantity.  Returns (value, uncertainty, p)."""
    if any(v is None for v in vals):
        return (vals[-1], None, None)
    l1, l2, l3 = vals
    d1, d2 = l2 - l1, l3 - l2
    if d2 == 0.0:
        return (l3, 0.0, None)
    p = math.log2(d1 / d2) if d1 * d2 > 0 else None
    if p is not None and 1.5 < p < 2.6:
        # second-order spatial error: correction d2/3; its own error is well below the correction
        return (l3 + d2 / 3.0, abs(d2) / 3.0, p)
    return (l3, abs(d2), p)


def compute_reference(name, settings, log):
    from kernels.reference import solve_reference

    sc = make_scene(name)
    levels = []
    for cells in settings["levels"]:
        t0 = time.perf_counter()
        r = solve_reference(sc, cells=cells, rtol=settings["rtol"], atol=settings["rtol"] * settings["atol_over_rtol"],
                            grid=settings["grid"], settle=settings["settle"])
        log(f"  reference {name:12s} {cells:4d} cells: {time.perf_counter() - t0:6.1f} s, status {r['status']}, "
            f"max_s_theta {r['max_s_theta']:.7g}, t_c {r['t_crossover']}, t99 {r['t99']}")
        if r["status"] != "ok":
            raise RuntimeError(f"reference for {name} at {cells} cells failed: {r['message']}")
        levels.append(dict(cells=cells, wall_s=r["wall_s"], steps=r["steps"], **_obs(r), a0=r["a0"], a_eq=r["a_eq"]))
    out = {"levels": levels, "a0": levels[0]["a0"], "a_eq": levels[0]["a_eq"], "times": list(SCENES[name][1])}
    for key in ("max_s_theta", "t_crossover", "t99"):
        v, u, p = _richardson([lv[key] for lv in levels])
        out[key] = v
        out[key + "_unc"] = u
        out[key + "_order"] = p
    a_ext = [_richardson([lv["a_at"][i] for lv in levels]) for i in range(len(out["times"]))]
    out["a_at"] = [x[0] for x in a_ext]
    out["a_at_unc"] = [x[1] for x in a_ext]
    return out


def load_references(names, settings, log, recompute=False):
    cache = {}
    if REF_PATH.exists() and not recompute:
        try:
            cache = json.loads(REF_PATH.read_text())
        except json.JSONDecodeError:
            cache = {}
    key = json.dumps(settings, sort_keys=True) + "|" + source_hash()
    entries = cache.get("entries", {})
    refs = {}
    changed = False
    for name in names:
        ent = entries.get(name)
        ok = ent and ent.get("key") == key and ent.get("scene") == repr(SCENES[name])
        if not ok:
            t0 = time.perf_counter()
            ref = compute_reference(name, settings, log)
            ent = {"key": key, "scene": repr(SCENES[name]), "settings": settings, "source_hash": source_hash(),
                   "computed": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
                   "compute_s": time.perf_counter() - t0, "versions": versions(), "reference": ref}
            entries[name] = ent
            changed = True
        refs[name] = ent["reference"]
    if changed:
        DOCS.mkdir(exist_ok=True)
        cache = {"description": "Tight references for bench/run.py: SciPy BDF (kernels/reference.py) on three "
                                "clustered grids, Richardson-extrapolated in the cell count where the observed "
                                "order is ~2 (see bench/run.py).",
                 "entries": entries}
        REF_PATH.write_text(json.dumps(cache, indent=1, default=float) + "\n")
    return refs


# ----------------------------------------------------------------------------- errors
def _rel(x, ref):
    if ref is None:
        return None if x is None else math.inf  # a crossover where the reference has none
    if x is None or not math.isfinite(x):
        return math.inf
    return abs(x - ref) / abs(ref)


def errors(r, ref):
    e = {"max_s_theta": _rel(r["max_s_theta"], ref["max_s_theta"]),
         "t_crossover": _rel(r["t_crossover"], ref["t_crossover"]),
         "t99": _rel(r["t99"], ref["t99"])}
    span = abs(ref["a0"] - ref["a_eq"])  # a(t) error relative to the total change of radius
    ea = 0.0
    for x, y in zip(r["a_at"], ref["a_at"]):
        ea = max(ea, math.inf if x is None else abs(x - y) / span)
    e["a_at"] = ea
    tgt = [v for k, v in e.items() if k in ("max_s_theta", "t_crossover") and v is not None]
    e["target"] = max(tgt)
    e["all"] = max(v for v in e.values() if v is not None)
    return e


# ----------------------------------------------------------------------------- runs
def available_methods():
    from sweep.scene import METHODS

    return [m for m in METHODS if m != "auto"] + ["scipy-bdf"]


def one_run(method, name, cells, tol):
    if method == "scipy-bdf":
        from kernels.reference import solve_reference

        sc = make_scene(name)
        return solve_reference(sc, cells=cells, rtol=tol, atol=tol * 1e-3, max_wall=PEER_WALL_BUDGET)
    from sweep.scene import run_scene

    return run_scene(make_scene(name, cells=cells, rtol=tol, method=method))


def timed(method, name, cells, tol):
    """(result, median wall, repeats): 5 repeats under 1 s per run, 3 under 5 s, else 1."""
    t0 = time.perf_counter()
    r = one_run(method, name, cells, tol)
    walls = [time.perf_counter() - t0]
    if r["status"] == "ok":
        reps = 5 if walls[0] < 1.0 else (3 if walls[0] < 5.0 else 1)
        for _ in range(reps - 1):
            t0 = time.perf_counter()
            one_run(method, name, cells, tol)
            walls.append(time.perf_counter() - t0)
    return r, statistics.median(walls), len(walls)


def warm_up(methods):
    from sweep.scene import run_scene

    for m in methods:
        if m == "scipy-bdf":
            one_run(m, "small_swell", 20, 1e-3)
        else:
            run_scene(make_scene("small_swell", cells=20, rtol=1e-3, method=m))


def compile_times(methods):
    """Cold start (empty NUMBA_CACHE_DIR) and warm-cache load, each in a fresh subprocess."""
    compiled = [m for m in methods if m != "scipy-bdf"]
    code = (
        "import time, json; t0 = time.perf_counter()\n"
        "from sweep.scene import Scene, run_scene\n"
        "t1 = time.perf_counter(); out = {'import_s': t1 - t0}\n"
        f"for m in {compiled!r}:\n"
        "    t = time.perf_counter(); run_scene(Scene(mu0=-5e3, mu=-4.3e3, cells=20, method=m))\n"
        "    out[m] = time.perf_counter() - t\n"
        "t = time.perf_counter(); from kernels.reference import solve_reference\n"
        "solve_reference(Scene(mu0=-5e3, mu=-4.3e3), cells=20, rtol=1e-3); out['scipy-bdf'] = time.perf_counter() - t\n"
        "out['total_s'] = time.perf_counter() - t0\n"
        "print(json.dumps(out))\n"
    )
    res = {}
    with tempfile.TemporaryDirectory(prefix="numba_cache_") as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        for label in ("cold", "warm"):
            t0 = time.perf_counter()
            p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            if p.returncode != 0:
                res[label] = {"error": p.stderr[-2000:], "process_s": wall}
            else:
                res[label] = dict(json.loads(p.stdout.strip().splitlines()[-1]), process_s=wall)
    return res


# ----------------------------------------------------------------------------- report
def _fmt_e(e):
    if e is None:
        return "-"
    if not math.isfinite(e):
        return "inf"
    return f"{e:.1e}"


def best_at(rows, scene, method, key="target", target=TARGET):
    ok = [r for r in rows if r["scene"] == scene and r["method"] == method and r["status"] == "ok"
          and r["err"][key] is not None and r["err"][key] <= target]
    return min(ok, key=lambda r: r["wall_s"]) if ok else None


def write_report(rows, refs, methods, comp, meta, md_path, png_path, scenes):
    L = []
    L.append("# Work-precision benchmark of the scene solvers\n")
    L.append(f"Generated by `python -m bench.run{' --quick' if meta['quick'] else ''}` on {meta['date']} "
             f"(commit {meta['commit']}); total benchmark time {meta['total_s']:.0f} s.\n")
    m = meta["machine"]
    v = meta["versions"]
    L.append(f"Machine: {m['cpu']}, {m['cores']} cores, {m['system']} {m['machine']}; one process, one core per run. "
             f"Python {v['python']}, numba {v['numba']}, numpy {v['numpy']}, scipy {v['scipy']}.\n")
    L.append("## How it is measured\n")
    L.append(
        "- **Error** is relative to the tight reference (below): `max_s_theta`, `t_crossover`, `t99` relative "
        "errors; `a(t)` is max |a - a_ref| over the scene's three times divided by |a0 - a_eq| (the total change). "
        "**target** = max(error of max_s_theta, error of t_crossover), the accuracy the issue asks for (1e-3).\n"
        "- **Wall** is the median of 5 in-process runs of the whole call (`run_scene` or `solve_reference`, "
        "setup included), 3 runs if one run takes over 1 s, 1 run over 5 s (column `n`); compilation is "
        "excluded by a warm-up call and reported separately.\n"
        f"- Budgets: compiled runs get a step budget of {STEP_BUDGET} steps (`sweep.scene.MAX_STEPS` set for the "
        f"benchmark only), the SciPy peer a wall budget of {PEER_WALL_BUDGET:.0f} s; a run that exhausts it is listed "
        "with status `budget` (skipped: budget) and the error it had reached; it is never counted as meeting a target.\n"
        "- **scipy-bdf** is the peer: `kernels.reference.solve_reference`, SciPy's BDF on the same compiled RHS "
        "with the tridiagonal `jac_sparsity`, atol = rtol*1e-3, events on dense output.\n")
    L.append("## Tight reference\n")
    s = meta["ref_settings"]
    L.append(f"SciPy BDF at rtol {s['rtol']:g} on clustered grids of {', '.join(map(str, s['levels']))} cells, "
             "Richardson-extrapolated (p = 2) where the observed order p_obs is in (1.5, 2.6), else the finest grid; "
             "`unc` is the size of the last correction (|d|/3 if extrapolated, |d| otherwise), a conservative "
             "bound on the reference's own error. Cached in `docs/bench_reference.json`.\n")
    L.append("| scene | max_s_theta | unc | p_obs | t_crossover | unc | p_obs | t99 | unc |")
    L.append("|---|---|---|---|---|---|---|---|---|")
    for name in scenes:
        r = refs[name]
        f = lambda x: "-" if x is None else f"{x:.7g}"  # noqa: E731
        g = lambda x: "-" if x is None else f"{x:.2g}"  # noqa: E731
        L.append(f"| {name} | {f(r['max_s_theta'])} | {g(r['max_s_theta_unc'])} | {g(r['max_s_theta_order'])} | "
                 f"{f(r['t_crossover'])} | {g(r['t_crossover_unc'])} | {g(r['t_crossover_order'])} | "
                 f"{f(r['t99'])} | {g(r['t99_unc'])} |")
    L.append("")
    L.append("## Compile and cache load\n")
    if not comp:
        L.append("- not measured in this run (`--no-compile`).")
    for label in ("cold", "warm") if comp else ():
        c = comp.get(label, {})
        if "error" in c:
            L.append(f"- {label}: failed: `{c['error'][-300:]}`")
            continue
        parts = ", ".join(f"{k} {c[k]:.2f} s" for k in c if k not in ("process_s", "total_s", "import_s"))
        L.append(f"- {label} ({'empty' if label == 'cold' else 'filled'} NUMBA_CACHE_DIR): import {c['import_s']:.2f} s; "
                 f"first 20-cell scene per method: {parts}; whole process {c['process_s']:.2f} s.")
    L.append("")
    L.append(f"## Headline: fastest run with target error <= {TARGET:g}, and ratio to the peer\n")
    L.append("Per scene and method, the fastest ladder entry whose target error (max_s_theta and t_crossover) is "
             "at most 1e-3; `vs peer` = peer's wall / method's wall at that matched accuracy. The last columns do the "
             "same with all four observables (max_s_theta, t_crossover, t99, a(t)) within 1e-3.\n")
    hdr = "| scene | " + " | ".join(f"{mm} (cells, tol): wall, error" for mm in methods) + " | " + \
        " | ".join(f"{mm} vs peer" for mm in methods if mm != "scipy-bdf") + " | all-4 " + \
        " | ".join(f"{mm} vs peer" for mm in methods if mm != "scipy-bdf") + " |"
    L.append(hdr)
    L.append("|" + "---|" * (1 + len(methods) + 2 * (len(methods) - 1)))
    for name in scenes:
        cells_ = []
        ratios = []
        ratios_all = []
        peer = best_at(rows, name, "scipy-bdf")
        peer_all = best_at(rows, name, "scipy-bdf", key="all")
        for mm in methods:
            b = best_at(rows, name, mm)
            cells_.append("none meets 1e-3" if b is None else
                          f"({b['cells']}, {b['tol']:g}): {1e3 * b['wall_s']:.1f} ms, {_fmt_e(b['err']['target'])}")
            if mm != "scipy-bdf":
                ratios.append("-" if (b is None or peer is None) else f"{peer['wall_s'] / b['wall_s']:.2g}x")
                ba = best_at(rows, name, mm, key="all")
                ratios_all.append("-" if (ba is None or peer_all is None) else f"{peer_all['wall_s'] / ba['wall_s']:.2g}x")
        L.append(f"| {name} | " + " | ".join(cells_) + " | " + " | ".join(ratios) + " | " + " | ".join(ratios_all) + " |")
    L.append("")
    L.append("## Work-precision table\n")
    L.append("Every run of the ladder; the achieved error is printed next to every timing.\n")
    L.append("| scene | method | cells | tol | status | wall ms | n | err max_s_theta | err t_c | err t99 | err a(t) | target | steps | RHS |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        e = r["err"]
        L.append(f"| {r['scene']} | {r['method']} | {r['cells']} | {r['tol']:g} | {r['status']} | "
                 f"{1e3 * r['wall_s']:.2f} | {r['reps']} | {_fmt_e(e['max_s_theta'])} | {_fmt_e(e['t_crossover'])} | "
                 f"{_fmt_e(e['t99'])} | {_fmt_e(e['a_at'])} | {_fmt_e(e['target'])} | {r['steps']} | {r['rhs_evals']} |")
    skipped = [r for r in rows if r["status"] != "ok"]
    L.append("")
    if skipped:
        L.append(f"{len(skipped)} runs did not finish normally (budget or failure): listed above with their status.\n")
    L.append(f"![work-precision]({png_path.name})\n")
    L.append("The plot shows the largest relative error of the four observables (max_s_theta, t_crossover, t99, "
             "a(t)); the headline table uses max_s_theta and t_crossover (the issue's target) and, separately, all four.\n")
    md_path.write_text("\n".join(L) + "\n")


def plot(rows, methods, scenes, png_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ncol = min(5, len(scenes))
    nrow = math.ceil(len(scenes) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 3.2 * nrow), squeeze=False)
    colours = {"rosenbrock": "C0", "rkc": "C2", "explicit": "C3", "scipy-bdf": "C1", "ros2": "C4"}
    markers = {25: "v", 50: "o", 100: "s", 200: "^", 400: "D"}
    for ax, name in zip(axes.flat, scenes):
        for mm in methods:
            for c in sorted({r["cells"] for r in rows if r["method"] == mm}):
                pts = sorted((r["wall_s"], max(r["err"]["all"], 1e-9)) for r in rows
                             if r["scene"] == name and r["method"] == mm and r["cells"] == c and r["status"] == "ok"
                             and math.isfinite(r["err"]["all"]))
                if pts:
                    x, y = zip(*pts)
                    ax.plot(x, y, marker=markers.get(c, "x"), color=colours.get(mm, "k"), ms=4, lw=0.8,
                            label=f"{mm} {c}")
        ax.axhline(TARGET, color="0.6", ls="--", lw=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("wall time [s] (median)", fontsize=8)
        ax.set_ylabel("max error of max_s_theta, t_c, t99, a(t)", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(scenes):]:
        ax.axis("off")
    h, lab = [], []
    for ax in axes.flat:
        for hh, ll in zip(*ax.get_legend_handles_labels()):
            if ll not in lab:
                h.append(hh)
                lab.append(ll)
    fig.legend(h, lab, loc="lower center", ncol=min(8, max(1, len(lab))), fontsize=7)
    fig.suptitle("Work-precision: largest error of the four observables vs wall time "
                 "(markers: cells; lines: tolerance ladder; floor 1e-9)", fontsize=10)
    fig.tight_layout(rect=(0, 0.08, 1, 0.96))
    fig.savefig(png_path, dpi=110)
    plt.close(fig)


# ----------------------------------------------------------------------------- main
def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m bench.run", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a fast subset (3 scenes, short ladders)")
    ap.add_argument("--recompute-reference", action="store_true", help="ignore the cached reference")
    ap.add_argument("--scenes", nargs="*", help="restrict to these scene names")
    ap.add_argument("--no-compile", action="store_true", help="skip the cold/warm compile measurement")
    args = ap.parse_args(argv)
    T0 = time.perf_counter()
    log = lambda s: print(s, flush=True)  # noqa: E731

    import sweep.scene as scene_mod

    scenes = list(QUICK_SCENES if args.quick else SCENES)
    if args.scenes:
        scenes = [s for s in args.scenes if s in SCENES]
    ladders = QUICK_LADDERS if args.quick else LADDERS
    methods = available_methods()
    log(f"methods: {', '.join(methods)}; scenes: {', '.join(scenes)}")

    settings = REF_SETTINGS
    if args.quick:  # use the full reference when it is cached, else a cheaper one
        try:
            cache = json.loads(REF_PATH.read_text())
            full_key = json.dumps(REF_SETTINGS, sort_keys=True) + "|" + source_hash()
            if not all(cache["entries"].get(n, {}).get("key") == full_key for n in scenes):
                settings = QUICK_REF_SETTINGS
        except (OSError, KeyError, json.JSONDecodeError):
            settings = QUICK_REF_SETTINGS
    log(f"reference settings: {settings}")
    refs = load_references(scenes, settings, log, recompute=args.recompute_reference)

    comp = {} if args.no_compile else compile_times(methods)
    if comp:
        log(f"compile: {json.dumps(comp)[:400]}")
    warm_up(methods)
    old_budget = scene_mod.MAX_STEPS
    scene_mod.MAX_STEPS = STEP_BUDGET
    rows = []
    try:
        for name in scenes:
            for mm in methods:
                for cells, tol in ladders.get(mm, QUICK_DEFAULT_LADDER if args.quick else DEFAULT_LADDER):
                    try:
                        r, wall, reps = timed(mm, name, cells, tol)
                    except Exception as exc:  # a failing run is a result, not the end of the benchmark
                        log(f"{name} {mm} {cells} {tol:g}: {type(exc).__name__}: {exc}")
                        r = {k: None for k in ("max_s_theta", "t_crossover", "t99")}
                        r.update(a_at=[None] * len(SCENES[name][1]), status=f"error: {type(exc).__name__}",
                                 steps=0, rhs_evals=0)
                        wall, reps = math.nan, 0
                    if mm != "scipy-bdf" and r["status"] == "max_steps":
                        r["status"] = "budget"  # the benchmark's step budget, not the solver's default
                    err = errors(r, refs[name])
                    row = dict(scene=name, method=mm, cells=cells, tol=tol, status=r["status"], wall_s=wall,
                               reps=reps, err=err, steps=r["steps"], rhs_evals=r["rhs_evals"])
                    rows.append(row)
                    log(f"{name:12s} {mm:11s} {cells:4d} {tol:7.0e} {r['status']:9s} {1e3 * wall:9.2f} ms (n={reps}) "
                        f"err max {_fmt_e(err['max_s_theta'])} tc {_fmt_e(err['t_crossover'])} "
                        f"t99 {_fmt_e(err['t99'])} a {_fmt_e(err['a_at'])}")
    finally:
        scene_mod.MAX_STEPS = old_budget
    meta = dict(quick=args.quick, date=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                commit=git_commit(), machine=machine(), versions=versions(), ref_settings=settings,
                total_s=time.perf_counter() - T0)
    DOCS.mkdir(exist_ok=True)
    suffix = "_quick" if args.quick else ""
    md = DOCS / f"benchmarks{suffix}.md"
    png = DOCS / f"work_precision{suffix}.png"
    plot(rows, methods, scenes, png)
    write_report(rows, refs, methods, comp, meta, md, png, scenes)
    (DOCS / f"bench_runs{suffix}.json").write_text(json.dumps(dict(meta=meta, rows=rows), indent=1, default=float))
    log(f"wrote {md.relative_to(ROOT)}, {png.relative_to(ROOT)} in {meta['total_s']:.0f} s")


if __name__ == "__main__":
    main()
