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

Methods: the compiled ones at fixed (cells, rtol) ladders, the SciPy BDF peer, and "auto" = the DEFAULT
`Scene(..., rtol=R)` (cells=None: grid ladder with Richardson extrapolation) for R in AUTO_RTOLS, whose
own error estimates are compared with the true error.  Also: fracture-map throughput (in-process on
one core, and `python -m sweep run studies/fracture_map.toml` on 2 workers), and an extra reference
level for the scenes in CHECKS (docs/bench_reference_check.json; none at present: dry_1e6's peak
reference comes from the skin grid, REF_SKIN).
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
# Scenes whose three reference levels must be finer (the observed order at 200/400/800 was 1.3-1.7:
# not yet asymptotic; the default ladder itself goes to 1408 cells there).
REF_LEVELS = {"dry_1e6": (400, 800, 1600)}
# Scenes whose max_s_theta and t_crossover come from the skin grid (kernels.grid.skin_faces, r_skin
# of sweep.scene.skin_radius): on the clustered grid they converge at order ~1.3 up to 3200 cells
# at F_d* = 1e6 (the last session's check: reference uncertain to ~7e-4), on the skin grid at ~2.
REF_SKIN = {"dry_1e6": (400, 800, 1600)}
QUICK_REF_SETTINGS = dict(levels=(100, 200, 400), rtol=1e-9, atol_over_rtol=1e-3, grid="clustered", settle=1e-5)
REF_SOURCES = ("kernels/fv.py", "kernels/laws.py", "kernels/grid.py", "kernels/observe.py", "kernels/reference.py",
               "kernels/vecmath.py")

CELLS = (50, 100, 200, 400)
AUTO_RTOLS = (1e-2, 1e-3, 1e-4)
LADDERS = {  # methods of sweep.scene.METHODS without a ladder here get DEFAULT_LADDER
    "rosenbrock": [(c, t) for c in CELLS for t in (1e-2, 1e-3, 1e-4, 1e-5)],
    # RKC2 costs ~N^2 (stages ~ sqrt(rho) ~ N): at 400 cells one run takes 1-50 s (measured: dry_1e1 50 s,
    # dry_1e6 20 s, dry_inf 19 s at rtol 1e-2) against 0.01-0.5 s for rosenbrock on the same grid with the
    # same spatial error, and rtol 1e-5 adds 3x more; those entries are dominated and not run.
    # rtol 1e-4 only shrinks a time error already below the grid error at these cells: dominated, not run.
    "rkc": [(c, t) for c in (50, 100, 200) for t in (1e-2, 1e-3)],
    # the DEFAULT Scene(rtol=R): cells=None (grid ladder + Richardson), method auto, solver's own step budget
    "auto": [(None, t) for t in AUTO_RTOLS],
    "ros2": [(c, t) for c in CELLS for t in (1e-2, 1e-3, 1e-4)],
    "explicit": [(c, 1e-3) for c in (25, 50, 100)],
    "scipy-bdf": [(c, t) for c in CELLS for t in (1e-3, 1e-4, 1e-5, 1e-6)],
}
DEFAULT_LADDER = [(c, t) for c in CELLS for t in (1e-2, 1e-3, 1e-4, 1e-5)]
QUICK_DEFAULT_LADDER = [(c, t) for c in (50, 100) for t in (1e-2, 1e-3, 1e-4)]
QUICK_LADDERS = {
    "rosenbrock": [(c, t) for c in (50, 100) for t in (1e-2, 1e-3, 1e-4)],
    "rkc": [(c, t) for c in (50, 100) for t in (1e-2, 1e-3)],
    "auto": [(None, t) for t in (1e-2, 1e-3)],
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
    if settings.get("skin_levels"):
        # the stress peak and t_c from the skin grid; the clustered values are kept for comparison
        from sweep.scene import resolve, skin_radius

        r_skin = skin_radius(sc, resolve(sc)[2])[0]
        skin = []
        for cells in settings["skin_levels"]:
            t0 = time.perf_counter()
            r = solve_reference(sc, cells=cells, rtol=settings["rtol"], atol=settings["rtol"] * settings["atol_over_rtol"],
                                settle=settings["settle"], r_skin=r_skin)
            log(f"  reference {name:12s} {cells:4d} skin cells (r_skin {r_skin:.4f}): {time.perf_counter() - t0:6.1f} s, "
                f"status {r['status']}, max_s_theta {r['max_s_theta']:.7g}, t_c {r['t_crossover']}")
            if r["status"] != "ok":
                raise RuntimeError(f"skin reference for {name} at {cells} cells failed: {r['message']}")
            skin.append(dict(cells=cells, wall_s=r["wall_s"], max_s_theta=r["max_s_theta"],
                             t_crossover=r["t_crossover"]))
        out["skin"] = {"r_skin": r_skin, "levels": skin, "clustered": {}}
        for key in ("max_s_theta", "t_crossover"):
            out["skin"]["clustered"][key] = (out[key], out[key + "_unc"], out[key + "_order"])
            v, u, p = _richardson([lv[key] for lv in skin])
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
    entries = cache.get("entries", {})
    refs = {}
    changed = False
    base = settings
    for name in names:
        settings = dict(base, levels=tuple(REF_LEVELS.get(name, base["levels"]))) if base is REF_SETTINGS else base
        if base is REF_SETTINGS and name in REF_SKIN:
            settings["skin_levels"] = tuple(REF_SKIN[name])
        key = json.dumps(settings, sort_keys=True) + "|" + source_hash()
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


def estimates(r):
    """The grid ladder's own error estimates (absolute in the result) as relative errors."""
    out = {}
    for k in ("max_s_theta", "t_crossover"):
        e, x = r.get(k + "_err"), r.get(k)
        out[k] = None if (e is None or x is None or x == 0.0) else abs(e) / abs(x)
    return out


# ----------------------------------------------------------------------------- fracture-map throughput
FM_FD = dict(start=1e2, stop=1e6, per_decade=6)
FM_BETA = (1.5, 1.75, 1.85)
STUDY_TIMEOUT = 900.0


def fracture_map_in_process(log, quick=False):
    """The fracture-map workload (fd_star 1e2..1e6, 6 per decade, x beta) at the DEFAULT settings,
    one process, one core, scenes one after the other (sweep.scene.run_batch)."""
    import collections

    from sweep.scene import Scene, run_batch, run_scene
    from sweep.study import expand_axis

    fds = expand_axis("fd_star", FM_FD)
    if quick:
        fds = fds[::6]
    scenes = [Scene(fd_star=f, beta=b) for f in fds for b in FM_BETA]
    run_scene(Scene(mu0=-5e3, mu=-4.3e3, cells=20))  # compile outside the timing
    per = []
    t0 = time.perf_counter()
    for sc in scenes:
        t1 = time.perf_counter()
        r = run_batch([sc])[0]
        per.append(dict(fd_star=sc.fd_star, beta=sc.beta, wall_s=time.perf_counter() - t1,
                        status=r["status"] + (" unresolved" if r.get("resolved") == 0 else ""),
                        finest=r["levels"][-1] if r.get("levels") else r.get("method")))
    wall = time.perf_counter() - t0
    by_decade = collections.defaultdict(float)
    for p in per:
        by_decade[int(math.floor(math.log10(p["fd_star"]) + 1e-9))] += p["wall_s"]
    out = dict(scenes=len(scenes), wall_s=wall, scenes_per_s=len(scenes) / wall,
               status=dict(collections.Counter(p["status"] for p in per)),
               finest=dict(collections.Counter(str(p["finest"]) for p in per)),
               wall_by_decade={f"1e{k}": v for k, v in sorted(by_decade.items())},
               slowest=sorted(per, key=lambda p: -p["wall_s"])[:5])
    log(f"fracture map in-process: {len(scenes)} scenes in {wall:.1f} s = {out['scenes_per_s']:.2f} scenes/s; "
        f"status {out['status']}; finest grid {out['finest']}")
    return out


def fracture_map_two_workers(log, workers=2, repeats=3):
    """The same workload on a LocalCluster of 2 worker processes (sweep.execute.Dask, run_study,
    batches of 4, longest first), timed from the first submit to the last result with the
    workers started and warm; median of ``repeats`` passes."""
    import statistics

    from sweep.execute import Dask, run_study, warm
    from sweep.scene import Scene
    from sweep.study import expand_axis

    fds = expand_axis("fd_star", FM_FD)
    scenes = [Scene(fd_star=f, beta=b) for f in fds for b in FM_BETA]
    ex = Dask(workers=workers)
    try:
        ex.client.run(warm, scenes[:1])  # load the compile cache in every worker
        walls, status = [], {}
        for _ in range(repeats):
            got = []
            t0 = time.perf_counter()
            lost = run_study(scenes, list(range(len(scenes))), 4, ex, got.extend)
            walls.append(time.perf_counter() - t0)
            status = {}
            for _, r in got:
                key = r.get("status", "?") + (" unresolved" if r.get("resolved") == 0 else "")
                status[key] = status.get(key, 0) + 1
            if lost:
                status["lost"] = len(lost)
    finally:
        ex.close()
    wall = statistics.median(walls)
    out = dict(scenes=len(scenes), workers=workers, walls_s=walls, wall_s=wall, scenes_per_s=len(scenes) / wall,
               status=status)
    log(f"fracture map on {workers} workers: {len(scenes)} scenes, median {wall:.2f} s of {repeats} = "
        f"{out['scenes_per_s']:.2f} scenes/s; status {status}")
    return out


def fracture_map_study(log, workers=2, study=ROOT / "studies" / "fracture_map.toml"):
    """`python -m sweep run studies/fracture_map.toml` on a LocalCluster of 2 workers, timed from outside."""
    with tempfile.TemporaryDirectory(prefix="bench_study_") as d:
        out = Path(d) / "fracture_map.nc"
        cmd = [sys.executable, "-m", "sweep", "run", str(study), "--out", str(out), "--workers", str(workers),
               "--quiet"]
        t0 = time.perf_counter()
        try:
            p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=STUDY_TIMEOUT)
            rc, tail = p.returncode, (p.stdout + p.stderr)[-1500:]
        except subprocess.TimeoutExpired as exc:
            rc, tail = "timeout", str(exc)[-500:]
        wall = time.perf_counter() - t0
        n, status = None, {}
        if out.exists():
            try:
                import collections

                import xarray as xr

                ds = xr.open_dataset(out)
                if "status" in ds:
                    st = ds["status"]
                    words = dict(zip((int(v) for v in np.atleast_1d(st.attrs.get("flag_values", []))),
                                     str(st.attrs.get("flag_meanings", "")).split()))
                    codes = np.asarray(st).ravel()
                    n = int(codes.size)
                    status = dict(collections.Counter(words.get(int(v), str(int(v))) for v in codes))
                ds.close()
            except Exception as exc:  # the timing stands without the status counts
                tail += f"\n(reading the result: {type(exc).__name__}: {exc})"
    from sweep.study import load_study

    total = len(load_study(study).scenes)
    res = dict(command=f"python -m sweep run {study.relative_to(ROOT)} --workers {workers}", rc=rc, wall_s=wall,
               scenes=total, scenes_per_s=(total / wall if (total and rc == 0) else None), status=status,
               tail=tail if rc != 0 else "")
    log(f"fracture map study on {workers} workers: rc {rc}, {total} scenes in {wall:.1f} s "
        f"({res['scenes_per_s'] and round(res['scenes_per_s'], 2)} scenes/s); status {status}")
    return res


# ----------------------------------------------------------------------------- reference checks
CHECK_PATH = DOCS / "bench_reference_check.json"
CHECKS = {}  # scene -> cells: one more clustered level for references not yet in the asymptotic range
# (dry_1e6 had 3200 until its peak reference moved to the skin grid, REF_SKIN; skin_section compares)


def reference_checks(refs, scenes, log, compute=True):
    """One more reference level (SciPy BDF, same settings, twice the finest cells) for the scenes in
    CHECKS: tests whether the cached reference is converged to well below the 1e-3 target."""
    from kernels.reference import solve_reference

    try:
        cache = json.loads(CHECK_PATH.read_text())
    except (OSError, json.JSONDecodeError):
        cache = {}
    out, changed = {}, False
    s = REF_SETTINGS
    for name, cells in CHECKS.items():
        if name not in scenes:
            continue
        key = json.dumps(s, sort_keys=True) + f"|{cells}|" + source_hash() + "|" + repr(SCENES[name])
        ent = cache.get(name)
        if not (ent and ent.get("key") == key):
            if not compute:
                continue
            t0 = time.perf_counter()
            r = solve_reference(make_scene(name), cells=cells, rtol=s["rtol"], atol=s["rtol"] * s["atol_over_rtol"],
                                grid=s["grid"], settle=s["settle"])
            ent = dict(key=key, cells=cells, compute_s=time.perf_counter() - t0, status=r["status"], **_obs(r))
            cache[name] = ent
            changed = True
        ref = refs[name]
        c = {"cells": ent["cells"], "compute_s": ent["compute_s"],
             "ref_levels": [lv["cells"] for lv in ref["levels"]]}
        for k in ("max_s_theta", "t_crossover"):
            vals = [lv[k] for lv in ref["levels"]] + [ent[k]]
            if any(v is None for v in vals):
                continue
            d1, d2 = vals[-2] - vals[-3], vals[-1] - vals[-2]
            p = math.log2(d1 / d2) if d1 * d2 > 0 else None
            ext2 = vals[-1] + d2 / 3.0
            extp = vals[-1] + d2 / (2.0 ** p - 1.0) if p and p > 0.5 else None
            c[k] = dict(levels=vals, p_obs=p, fine=vals[-1], ext_p2=ext2, ext_pobs=extp, cached=ref[k],
                        cached_vs_ext=max(abs(ref[k] - e) / abs(e) for e in (ext2, extp) if e is not None))
        out[name] = c
        log(f"reference check {name}: {json.dumps(c, default=float)[:300]}")
    if changed:
        CHECK_PATH.write_text(json.dumps(cache, indent=1, default=float) + "\n")
    return out


# ----------------------------------------------------------------------------- runs
def available_methods():
    from sweep.scene import METHODS

    return [m for m in METHODS if m != "auto"] + ["scipy-bdf", "auto"]


SOLVER_MAX_STEPS = None  # sweep.scene.MAX_STEPS before the benchmark's budget (set in main)


def one_run(method, name, cells, tol):
    if method == "auto":  # the DEFAULT settings: Scene(..., rtol=tol), cells=None, the solver's own budget
        import sweep.scene as scene_mod

        saved = scene_mod.MAX_STEPS
        scene_mod.MAX_STEPS = SOLVER_MAX_STEPS or saved
        try:
            return scene_mod.run_scene(make_scene(name, rtol=tol))
        finally:
            scene_mod.MAX_STEPS = saved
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
    if r["status"] in ("ok", "unresolved"):
        reps = 5 if walls[0] < 1.0 else (3 if walls[0] < 5.0 else 1)
        for _ in range(reps - 1):
            t0 = time.perf_counter()
            one_run(method, name, cells, tol)
            walls.append(time.perf_counter() - t0)
    return r, statistics.median(walls), len(walls)


def warm_up(methods):
    from sweep.scene import run_scene

    for m in methods:
        if m == "auto":
            continue
        if m == "scipy-bdf":
            one_run(m, "small_swell", 20, 1e-3)
        else:
            run_scene(make_scene("small_swell", cells=20, rtol=1e-3, method=m))


def compile_times(methods):
    """Cold start (empty NUMBA_CACHE_DIR) and warm-cache load, each in a fresh subprocess."""
    compiled = [m for m in methods if m not in ("scipy-bdf", "auto")]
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


def _ratio(peer, b):
    return "-" if (peer is None or b is None or not b["wall_s"] > 0) else f"{peer['wall_s'] / b['wall_s']:.2g}x"


def _peer_cell(peer):
    return "none in ladder" if peer is None else \
        f"{1e3 * peer['wall_s']:.1f} ms ({peer['cells']}, {peer['tol']:g}; err {_fmt_e(peer['err']['target'])})"


def default_section(rows, refs, scenes, checks):
    """The headline for the DEFAULT settings (auto at rtol 1e-3) and the grid ladder's error estimates."""
    L = []
    auto = {r["scene"]: r for r in rows if r["method"] == "auto" and r["tol"] == TARGET}
    if not auto:
        return L
    L.append(f"### Default settings: `Scene(fd_star=..., rtol=1e-3)` (cells=None, method auto)\n")
    L.append("The default scene: the grid ladder N0, 2 N0, ... (N0 from the drying Peclet number and rtol, max "
             "1600 cells) with Richardson extrapolation, ROS34PW2 at time tolerance rtol/4 (rtol for Pe >= 10), the "
             "solver's own step budget; for Pe >= 60 the stress peak and t_c come from runs stopped once final, on "
             "the skin grid (`skin` N0/2N0), and the time course from coarse runs to equilibrium (`t:` grids); "
             "`wall` is everything, the skin grid's two pilot runs (48 cells at rtol 1e-3) included. "
             "`est` is the ladder's own error estimate (`<key>_err` / |value|), `bound` says whether it is at least "
             "the true error. `peer @1e-3` is the fastest SciPy-BDF ladder entry whose target error is <= 1e-3; "
             "`peer @same` the fastest one at least as accurate as the default run (error floor 1e-8).\n")
    L.append("| scene | status | grids | wall ms | err max_s_theta | est | bound | err t_c | est | bound | err t99 | "
             "err a(t) | target <= 1e-3 | peer @1e-3 | vs peer @1e-3 | peer @same | vs peer @same |")
    L.append("|" + "---|" * 17)
    met, missed, ratios = [], [], {}
    for name in scenes:
        r = auto.get(name)
        if r is None:
            continue
        e, est = r["err"], r.get("est", {})
        ok = r["status"] == "ok" and e["target"] is not None and e["target"] <= TARGET  # an unresolved run counts
        (met if ok else missed).append(name)
        peer = best_at(rows, name, "scipy-bdf")
        same = best_at(rows, name, "scipy-bdf", target=max(e["target"] or 0.0, 1e-8)) if ok else None
        ratios[name] = (peer["wall_s"] / r["wall_s"]) if (peer and ok) else None
        L.append(f"| {name} | {_status(r)} | {_grids(r)} | {1e3 * r['wall_s']:.1f} | "
                 f"{_fmt_e(e['max_s_theta'])} | {_fmt_e(est.get('max_s_theta'))} | "
                 f"{_bound(est.get('max_s_theta'), e['max_s_theta'])} | {_fmt_e(e['t_crossover'])} | "
                 f"{_fmt_e(est.get('t_crossover'))} | {_bound(est.get('t_crossover'), e['t_crossover'])} | "
                 f"{_fmt_e(e['t99'])} | {_fmt_e(e['a_at'])} | {'yes' if ok else 'NO'} | {_peer_cell(peer)} | "
                 f"{_ratio(peer, r) if ok else '-'} | {_peer_cell(same) if ok else '-'} | {_ratio(same, r) if ok else '-'} |")
    L.append("")
    L.append(f"- The default settings meet the 1e-3 target (max_s_theta and t_crossover vs the reference) on "
             f"**{len(met)} of {len(met) + len(missed)}** benchmark scenes"
             + (f"; missed: {', '.join(missed)}." if missed else "."))
    worst = max((auto[n] for n in met), key=lambda r: r["err"]["target"], default=None)
    if worst:
        L.append(f"- Worst achieved target error among them: {_fmt_e(worst['err']['target'])} ({worst['scene']}); "
                 f"worst over all four observables (incl. t99, a(t)): "
                 f"{_fmt_e(max(auto[n]['err']['all'] for n in met))}.")
    mid = [n for n in ("dry_1e3", "dry_1e4", "dry_1e5") if n in auto]
    if mid:
        L.append("- Wall of the default run vs the tuned peer at 1e-3, F_d* 1e3..1e5 (issue target >= 10x, aim 30x): "
                 + ", ".join(f"{n} {ratios[n]:.2g}x" if ratios.get(n) else f"{n} -" for n in mid) + ".")
    all_r = [v for v in ratios.values() if v]
    if all_r:
        L.append(f"- Over all scenes where the peer reaches 1e-3: {min(all_r):.2g}x .. {max(all_r):.2g}x.")
    for name, c in (checks or {}).items():
        if name in auto and "t_crossover" in c:
            L.append(f"- {name}: the cached reference differs from the extrapolations with one more level "
                     f"({c['cells']} cells) by up to "
                     f"{max(c[k]['cached_vs_ext'] for k in ('max_s_theta', 't_crossover') if k in c):.1g} (relative; "
                     "see *Reference check* below): errors below that are agreement with the reference, not "
                     "verified errors.")
    L.append("")
    L.append("### Error estimates of the grid ladder (default settings at three rtol)\n")
    L.append("| scene | rtol | status | grids | wall ms | err max_s_theta | est | bound | err t_c | est | bound | "
             "err t99 | err a(t) |")
    L.append("|" + "---|" * 13)
    verdict = {}
    for name in scenes:
        for r in sorted((r for r in rows if r["method"] == "auto" and r["scene"] == name), key=lambda r: -r["tol"]):
            e, est = r["err"], r.get("est", {})
            b1, b2 = _bound(est.get("max_s_theta"), e["max_s_theta"]), _bound(est.get("t_crossover"), e["t_crossover"])
            verdict.setdefault(name, []).extend(
                [(r["tol"], k, b) for k, b in (("max_s_theta", b1), ("t_crossover", b2)) if b not in ("-",)])
            L.append(f"| {name} | {r['tol']:g} | {_status(r)} | {_grids(r)} | "
                     f"{1e3 * r['wall_s']:.1f} | {_fmt_e(e['max_s_theta'])} | {_fmt_e(est.get('max_s_theta'))} | {b1} | "
                     f"{_fmt_e(e['t_crossover'])} | {_fmt_e(est.get('t_crossover'))} | {b2} | {_fmt_e(e['t99'])} | "
                     f"{_fmt_e(e['a_at'])} |")
    L.append("")
    L.append("Is the estimate an upper bound of the true error? Per scene (over the rtol above):\n")
    for name in scenes:
        v = verdict.get(name, [])
        if not v:
            continue
        bad = [f"{k} at rtol {t:g}: {b}" for t, k, b in v if b != "yes"]
        L.append(f"- {name}: " + ("yes, at every rtol and observable." if not bad else "not always; " + "; ".join(bad)
                                   + "."))
    L.append("")
    return L


def throughput_section(thr):
    L = []
    if not thr:
        return L
    L.append("## Fracture-map throughput (default settings)\n")
    ip = thr.get("in_process")
    if ip:
        L.append(f"- **In-process, 1 core**: the fracture-map workload (fd_star 1e2..1e6, 6 per decade, x beta "
                 f"{{1.5, 1.75, 1.85}}: {ip['scenes']} scenes, `Scene(fd_star=..., beta=...)` defaults, rtol 1e-3, "
                 f"`sweep.scene.run_batch`) took {ip['wall_s']:.1f} s: **{ip['scenes_per_s']:.2f} scenes/s** "
                 f"(~{2 * ip['scenes_per_s']:.1f} scenes/s on two cores if it scaled perfectly; issue target >= 20 "
                 f"on two cores). Status {ip['status']}; finest grid of the ladder {ip['finest']}.")
        L.append("- Wall by decade of fd_star, [10^k, 10^(k+1)) (s): " + ", ".join(f"{k}: {v:.1f}" for k, v in ip["wall_by_decade"].items())
                 + "; slowest: " + ", ".join(f"fd {p['fd_star']:.3g}/beta {p['beta']}: {p['wall_s']:.1f} s "
                                             f"({p['finest']} cells)" for p in ip["slowest"][:3]) + ".")
    tw = thr.get("two_workers")
    if tw:
        L.append(f"- **Two cores** (the issue's measure): the same {tw['scenes']} scenes on a LocalCluster of "
                 f"{tw['workers']} worker processes (`sweep.execute.Dask` + `run_study`, 4 scenes per task, longest "
                 f"first; workers started and warm, timed from the first submit to the last result, median of "
                 f"{len(tw['walls_s'])}: " + ", ".join(f"{w:.2f}" for w in tw["walls_s"]) + f" s): "
                 f"**{tw['scenes_per_s']:.1f} scenes/s** (issue target >= 20); status {tw['status']}.")
    st = thr.get("study")
    if st:
        if st.get("scenes_per_s"):
            L.append(f"- **`{st['command']}`** (the larger study file: fd_star 1e1..1e7 + inf x 3 beta = "
                     f"{st['scenes']} scenes, LocalCluster of 2 worker processes, wall from process start incl. "
                     f"cluster start-up, compile-cache load and writing the NetCDF): {st['wall_s']:.1f} s = "
                     f"**{st['scenes_per_s']:.2f} scenes/s**; status {st['status']}.")
        else:
            L.append(f"- `{st['command']}`: did not finish normally (rc {st['rc']}) after {st['wall_s']:.0f} s "
                     f"(timeout {STUDY_TIMEOUT:.0f} s): `{st.get('tail', '')[-300:]}`")
    L.append("")
    return L


def skin_section(refs, scenes):
    """The skin-grid peak references beside the clustered-grid ones they replace."""
    L = []
    names = [n for n in scenes if refs[n].get("skin")]
    if not names:
        return L
    L.append("## Skin-grid reference for the stress peak\n")
    for name in names:
        sk = refs[name]["skin"]
        cl_levels = [lv["cells"] for lv in refs[name]["levels"]]
        L.append(f"{name}: `max_s_theta` and `t_crossover` from SciPy BDF on the skin grid (r_skin = "
                 f"{sk['r_skin']:.4f}, {'/'.join(str(lv['cells']) for lv in sk['levels'])} cells; "
                 f"{sum(lv['wall_s'] for lv in sk['levels']):.0f} s); the clustered-grid reference "
                 f"({'/'.join(map(str, cl_levels))} cells) beside it.\n")
        L.append("| observable | skin levels | p_obs | skin reference | unc | clustered levels | p_obs | "
                 "clustered reference | unc | clustered vs skin |")
        L.append("|---|---|---|---|---|---|---|---|---|---|")
        for k in ("max_s_theta", "t_crossover"):
            cv, cu, cp = sk["clustered"][k]
            r = refs[name]
            f = lambda x: "-" if x is None else f"{x:.2f}"  # noqa: E731
            L.append(f"| {k} | {', '.join(f'{lv[k]:.7g}' for lv in sk['levels'])} | {f(r[k + '_order'])} | "
                     f"{r[k]:.7g} | {r[k + '_unc']:.1e} | "
                     f"{', '.join(f'{lv[k]:.7g}' for lv in refs[name]['levels'])} | {f(cp)} | {cv:.7g} | "
                     f"{cu:.1e} | {abs(cv - r[k]) / abs(r[k]):.1e} |")
        L.append("")
    return L


def check_section(checks):
    L = []
    if not checks:
        return L
    L.append("## Reference check\n")
    for name, c in checks.items():
        L.append(f"{name}: one more SciPy-BDF level at {c['cells']} cells (same settings, {c['compute_s']:.0f} s).\n")
        L.append("| observable | levels " + "/".join(map(str, c.get("ref_levels", ()))) + "/" + str(c["cells"])
                 + " | p_obs (last three) | "
                 "extrapolated p=2 | extrapolated p_obs | cached reference | cached vs extrapolations |")
        L.append("|---|---|---|---|---|---|---|")
        for k in ("max_s_theta", "t_crossover"):
            if k not in c:
                continue
            x = c[k]
            lv = ", ".join(f"{v:.7g}" for v in x["levels"])
            po = "-" if x["p_obs"] is None else f"{x['p_obs']:.2f}"
            ep = "-" if x["ext_pobs"] is None else f"{x['ext_pobs']:.7g}"
            L.append(f"| {k} | {lv} | {po} | {x['ext_p2']:.7g} | {ep} | {x['cached']:.7g} | "
                     f"up to {x['cached_vs_ext']:.1e} |")
        L.append("")
        L.append("If the observed order is near 2 the cached reference is confirmed to the level in the last "
                 "column; if it falls with refinement (not yet asymptotic), the cached reference is uncertain at "
                 "that level and errors below it cannot be verified here.\n")
    return L


def write_report(rows, refs, methods, comp, meta, md_path, png_path, scenes, thr=None, checks=None):
    fixed = [m for m in methods if m != "auto"]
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
    L.append(f"SciPy BDF at rtol {s['rtol']:g} on clustered grids of {', '.join(map(str, s['levels']))} cells "
             + "".join(f"({k}: {', '.join(map(str, v))}) " for k, v in REF_LEVELS.items()) + ", "
             "Richardson-extrapolated (p = 2) where the observed order p_obs is in (1.5, 2.6), else the finest grid; "
             "`unc` is the size of the last correction (|d|/3 if extrapolated, |d| otherwise), a conservative "
             "bound on the reference's own error; "
             + "".join(f"{k}: `max_s_theta` and `t_crossover` on the skin grid ({', '.join(map(str, v))} cells, "
                       "section *Skin-grid reference* below); " for k, v in REF_SKIN.items())
             + "cached in `docs/bench_reference.json`.\n")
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
    L.append("## Headline\n")
    L.extend(default_section(rows, refs, scenes, checks))
    L.append(f"### Tuned fixed grid: fastest ladder entry with target error <= {TARGET:g}, and ratio to the peer\n")
    L.append("Per scene and method, the fastest ladder entry whose target error (max_s_theta and t_crossover) is "
             "at most 1e-3; `vs peer` = peer's wall / method's wall at that matched accuracy. The last columns do the "
             "same with all four observables (max_s_theta, t_crossover, t99, a(t)) within 1e-3.\n")
    hdr = "| scene | " + " | ".join(f"{mm} (cells, tol): wall, error" for mm in fixed) + " | " + \
        " | ".join(f"{mm} vs peer" for mm in fixed if mm != "scipy-bdf") + " | all-4 " + \
        " | ".join(f"{mm} vs peer" for mm in fixed if mm != "scipy-bdf") + " |"
    L.append(hdr)
    L.append("|" + "---|" * (1 + len(fixed) + 2 * (len(fixed) - 1)))
    for name in scenes:
        cells_ = []
        ratios = []
        ratios_all = []
        peer = best_at(rows, name, "scipy-bdf")
        peer_all = best_at(rows, name, "scipy-bdf", key="all")
        for mm in fixed:
            b = best_at(rows, name, mm)
            cells_.append("none meets 1e-3" if b is None else
                          f"({b['cells']}, {b['tol']:g}): {1e3 * b['wall_s']:.1f} ms, {_fmt_e(b['err']['target'])}")
            if mm != "scipy-bdf":
                ratios.append("-" if (b is None or peer is None) else f"{peer['wall_s'] / b['wall_s']:.2g}x")
                ba = best_at(rows, name, mm, key="all")
                ratios_all.append("-" if (ba is None or peer_all is None) else f"{peer_all['wall_s'] / ba['wall_s']:.2g}x")
        L.append(f"| {name} | " + " | ".join(cells_) + " | " + " | ".join(ratios) + " | " + " | ".join(ratios_all) + " |")
    L.append("")
    for mm in [m for m in fixed if m != "scipy-bdf"]:
        parts = []
        for name in [n for n in ("dry_1e3", "dry_1e4", "dry_1e5") if n in scenes]:
            b, peer = best_at(rows, name, mm), best_at(rows, name, "scipy-bdf")
            parts.append(f"{name} {_ratio(peer, b)}")
        if parts:
            L.append(f"- {mm} on its best fixed grid vs the peer at 1e-3, F_d* 1e3..1e5: " + ", ".join(parts) + ".")
    L.append("")
    L.extend(throughput_section(thr))
    L.extend(skin_section(refs, scenes))
    L.extend(check_section(checks))
    L.append("## Work-precision table\n")
    L.append("Every run of the ladder; the achieved error is printed next to every timing.\n")
    L.append("| scene | method | cells | tol | status | wall ms | n | err max_s_theta | err t_c | err t99 | err a(t) | target | steps | RHS |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        e = r["err"]
        L.append(f"| {r['scene']} | {r['method']} | {_cells_label(r)} | {r['tol']:g} | {r['status']} | "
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
    colours = {"rosenbrock": "C0", "rkc": "C2", "explicit": "C3", "scipy-bdf": "C1", "ros2": "C4", "auto": "k"}
    markers = {25: "v", 50: "o", 100: "s", 200: "^", 400: "D", None: "*"}
    for ax, name in zip(axes.flat, scenes):
        for mm in methods:
            for c in sorted({r["cells"] for r in rows if r["method"] == mm}, key=lambda c: -1 if c is None else c):
                pts = sorted((r["wall_s"], max(r["err"]["all"], 1e-9)) for r in rows
                             if r["scene"] == name and r["method"] == mm and r["cells"] == c and r["status"] in ("ok", "unresolved")
                             and math.isfinite(r["err"]["all"]))
                if pts:
                    x, y = zip(*pts)
                    ax.plot(x, y, marker=markers.get(c, "x"), color=colours.get(mm, "k"),
                            ms=7 if c is None else 4, lw=1.4 if c is None else 0.8,
                            label=f"{mm} (default, rtol ladder)" if c is None else f"{mm} {c}")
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
    ap.add_argument("--no-throughput", action="store_true", help="skip the fracture-map throughput runs")
    ap.add_argument("--no-study", dest="study", action="store_false",
                    help="skip `python -m sweep run studies/fracture_map.toml` on 2 workers")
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
    global SOLVER_MAX_STEPS
    SOLVER_MAX_STEPS = old_budget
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
                                 steps=0, rhs_evals=0, levels=[])
                        wall, reps = math.nan, 0
                    if mm != "scipy-bdf" and r["status"] == "max_steps":
                        r["status"] = "budget"  # the benchmark's step budget, not the solver's default
                    err = errors(r, refs[name])
                    row = dict(scene=name, method=mm, cells=cells, tol=tol, status=r["status"], wall_s=wall,
                               reps=reps, err=err, steps=r["steps"], rhs_evals=r["rhs_evals"])
                    if mm == "auto":
                        row.update(levels=list(r.get("levels") or []), time_levels=list(r.get("time_levels") or []),
                                   grid=r.get("grid"),
                                   extrapolated=bool(r.get("extrapolated")),
                                   est=estimates(r), resolved=r.get("resolved"), used=r.get("method"))
                    rows.append(row)
                    cl = "-".join(map(str, row.get("levels", []))) if mm == "auto" else f"{cells:4d}"
                    log(f"{name:12s} {mm:11s} {cl:>4s} {tol:7.0e} {r['status']:9s} {1e3 * wall:9.2f} ms (n={reps}) "
                        f"err max {_fmt_e(err['max_s_theta'])} tc {_fmt_e(err['t_crossover'])} "
                        f"t99 {_fmt_e(err['t99'])} a {_fmt_e(err['a_at'])}"
                        + (f" est max {_fmt_e(row['est']['max_s_theta'])} tc {_fmt_e(row['est']['t_crossover'])}"
                           if mm == "auto" else ""))
    finally:
        scene_mod.MAX_STEPS = old_budget
    thr = {}
    if not args.no_throughput:
        try:
            thr["in_process"] = fracture_map_in_process(log, quick=args.quick)
            if not args.quick:
                thr["two_workers"] = fracture_map_two_workers(log)
            if args.study and not args.quick:
                thr["study"] = fracture_map_study(log)
        except Exception as exc:  # the benchmark's other results stand
            log(f"throughput: {type(exc).__name__}: {exc}")
            thr["error"] = f"{type(exc).__name__}: {exc}"
    try:
        checks = reference_checks(refs, scenes, log, compute=not args.quick)
    except Exception as exc:
        log(f"reference check: {type(exc).__name__}: {exc}")
        checks = {}
    meta = dict(quick=args.quick, date=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                commit=git_commit(), machine=machine(), versions=versions(), ref_settings=settings,
                total_s=time.perf_counter() - T0)
    DOCS.mkdir(exist_ok=True)
    suffix = "_quick" if args.quick else ""
    md = DOCS / f"benchmarks{suffix}.md"
    png = DOCS / f"work_precision{suffix}.png"
    plot(rows, methods, scenes, png)
    write_report(rows, refs, methods, comp, meta, md, png, scenes, thr, checks)
    (DOCS / f"bench_runs{suffix}.json").write_text(json.dumps(dict(meta=meta, rows=rows, throughput=thr),
                                                              indent=1, default=float))
    log(f"wrote {md.relative_to(ROOT)}, {png.relative_to(ROOT)} in {meta['total_s']:.0f} s")


if __name__ == "__main__":
    main()
