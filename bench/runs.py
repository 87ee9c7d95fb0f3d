"""The timed runs: the work-precision ladders, compile times and the fracture-map throughput.

Everything here measures and returns plain data (dicts and lists of JSON types); bench.report
turns that data into documents.  Walls are medians of repeated in-process runs, compile excluded
(a warm-up call first); compile and cache load are measured apart in fresh subprocesses.
"""

from __future__ import annotations

import collections
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .config import (
    COMPILE_BASE,
    COMPILE_REPEATS,
    CRITICAL_QUICK_REPEATS,
    CRITICAL_QUICK_STRESSES,
    CRITICAL_REPEATS,
    CRITICAL_STRESSES,
    FIELDS_PAIRS,
    FIELDS_QUICK_PAIRS,
    FIELDS_QUICK_SCENES,
    FIELDS_SCENES,
    FIELDS_TIMES,
    FM_BATCH,
    FM_BETA,
    FM_FD,
    FM_REPEATS,
    FM_WORKERS,
    PEER_WALL_BUDGET,
    PROTOCOL_A_D,
    PROTOCOL_QUICK_STRESSES,
    PROTOCOL_STRESSES,
    ROOT,
    SCENES,
    STEP_BUDGET,
    STUDY,
    STUDY_TIMEOUT,
    ladder,
    make_scene,
)
from .report import fmt_e


# ----------------------------------------------------------------------------- environment
def versions() -> dict:
    import numba
    import numpy
    import scipy

    return {
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
    }


def machine() -> dict:
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "system": f"{platform.system()} {platform.release()}",
        "machine": platform.machine(),
    }


def available_methods() -> list:
    """The compiled methods at fixed grids, the SciPy peer, and "auto" (the default settings) last."""
    from sweep.scene import METHODS

    return [m for m in METHODS if m != "auto"] + ["scipy-bdf", "auto"]


# ----------------------------------------------------------------------------- one run
def run_budgeted(scene, max_steps: int) -> dict:
    """``run_scene(scene)`` with a budget of ``max_steps`` steps per grid instead of the solver's own.

    The one place where the benchmark changes a solver setting: the budget is a field of the
    numerics policy (solver.policy), passed to this call only.  A run that exhausts it gets
    status "budget": the benchmark's budget, not the solver's default.
    """
    from dataclasses import replace

    from solver.policy import DEFAULT_POLICY
    from sweep.scene import run_scene

    r = run_scene(scene, policy=replace(DEFAULT_POLICY, max_steps=max_steps)).to_dict()
    if r["status"] == "max_steps":
        r["status"] = "budget"
    return r


def one_run(method: str, name: str, cells, tol: float) -> dict:
    if method == "auto":  # the DEFAULT settings: Scene(..., rtol=tol), cells=None, the solver's own budget
        from sweep.scene import run_scene

        return run_scene(make_scene(name, rtol=tol)).to_dict()
    if method == "scipy-bdf":
        from solver.schemes import solve_reference

        return solve_reference(make_scene(name), cells=cells, rtol=tol, atol=tol * 1e-3, max_wall=PEER_WALL_BUDGET)
    return run_budgeted(make_scene(name, cells=cells, rtol=tol, method=method), STEP_BUDGET)


def timed(method: str, name: str, cells, tol: float):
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


def warm_up(methods) -> None:
    """Compile (or load) every method's kernels on a tiny scene, outside the timing."""
    for m in methods:
        if m != "auto":
            one_run(m, "small_swell", 20, 1e-3)


# ----------------------------------------------------------------------------- errors
def _rel(x, ref):
    if ref is None:
        return None if x is None else math.inf  # a crossover where the reference has none
    if x is None or not math.isfinite(x):
        return math.inf
    return abs(x - ref) / abs(ref)


def errors(r: dict, ref: dict) -> dict:
    """Errors of a result against the reference: relative for the scalars, a(t) relative to |a0 - a_eq|;
    ``target`` = max over max_s_theta and t_crossover (the issue's accuracy), ``all`` = max of the four."""
    e = {
        "max_s_theta": _rel(r["max_s_theta"], ref["max_s_theta"]),
        "t_crossover": _rel(r["t_crossover"], ref["t_crossover"]),
        "t99": _rel(r["t99"], ref["t99"]),
    }
    span = abs(ref["a0"] - ref["a_eq"])  # a(t) error relative to the total change of radius
    ea = 0.0
    for x, y in zip(r["a_at"], ref["a_at"]):
        ea = max(ea, math.inf if x is None else abs(x - y) / span)
    e["a_at"] = ea
    e["target"] = max(v for k, v in e.items() if k in ("max_s_theta", "t_crossover") and v is not None)
    e["all"] = max(v for v in e.values() if v is not None)
    return e


def estimates(r: dict) -> dict:
    """The grid ladder's own error estimates (absolute in the result) as relative errors."""
    out = {}
    for k in ("max_s_theta", "t_crossover"):
        e, x = r.get(k + "_err"), r.get(k)
        out[k] = None if (e is None or x is None or x == 0.0) else abs(e) / abs(x)
    return out


def work_precision(scenes, methods, refs: dict, quick: bool, log) -> list:
    """One row per (scene, method, cells, rtol) of the ladders: status, median wall, errors, work."""
    rows = []
    for name in scenes:
        for mm in methods:
            for cells, tol in ladder(mm, quick):
                try:
                    r, wall, reps = timed(mm, name, cells, tol)
                except Exception as exc:  # a failing run is a result, not the end of the benchmark
                    log(f"{name} {mm} {cells} {tol:g}: {type(exc).__name__}: {exc}")
                    r = {k: None for k in ("max_s_theta", "t_crossover", "t99")}
                    r.update(
                        a_at=[None] * len(SCENES[name][1]),
                        status=f"error: {type(exc).__name__}",
                        steps=0,
                        rhs_evals=0,
                        levels=[],
                    )
                    wall, reps = math.nan, 0
                err = errors(r, refs[name])
                row = dict(
                    scene=name,
                    method=mm,
                    cells=cells,
                    tol=tol,
                    status=r["status"],
                    wall_s=wall,
                    reps=reps,
                    err=err,
                    steps=r["steps"],
                    rhs_evals=r["rhs_evals"],
                )
                if mm == "auto":
                    row.update(
                        levels=list(r.get("levels") or []),
                        time_levels=list(r.get("time_levels") or []),
                        grid=r.get("grid"),
                        extrapolated=bool(r.get("extrapolated")),
                        est=estimates(r),
                        resolved=r.get("resolved"),
                        used=r.get("method"),
                    )
                rows.append(row)
                cl = "-".join(map(str, row.get("levels", []))) if mm == "auto" else f"{cells:4d}"
                log(
                    f"{name:12s} {mm:11s} {cl:>4s} {tol:7.0e} {r['status']:9s} {1e3 * wall:9.2f} ms (n={reps}) "
                    f"err max {fmt_e(err['max_s_theta'])} tc {fmt_e(err['t_crossover'])} "
                    f"t99 {fmt_e(err['t99'])} a {fmt_e(err['a_at'])}"
                    + (
                        f" est max {fmt_e(row['est']['max_s_theta'])} tc {fmt_e(row['est']['t_crossover'])}"
                        if mm == "auto"
                        else ""
                    )
                )
    return rows


# ----------------------------------------------------------------------------- compile
def compile_times(methods) -> dict:
    """Cold start (empty NUMBA_CACHE_DIR) and warm-cache load, each in a fresh subprocess."""
    compiled = [m for m in methods if m not in ("scipy-bdf", "auto")]
    code = (
        "import time, json; t0 = time.perf_counter()\n"
        "from sweep.scene import Scene, run_scene\n"
        "t1 = time.perf_counter(); out = {'import_s': t1 - t0}\n"
        f"for m in {compiled!r}:\n"
        "    t = time.perf_counter(); run_scene(Scene(mu0=-5e3, mu=-4.3e3, cells=20, method=m))\n"
        "    out[m] = time.perf_counter() - t\n"
        "t = time.perf_counter(); from solver.schemes import solve_reference\n"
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


def _cold_build_cpu(tree: Path) -> dict:
    """CPU seconds (user + system) of ``python -m sweep.warm`` run from the source tree ``tree``
    with an empty numba cache of its own (GELSWEEP_CACHE_DIR, kernels/__init__.py): the cold
    compile of the default build, in a fresh process."""
    with tempfile.TemporaryDirectory(prefix="gelsweep_cold_") as d:
        env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "PYTHONPATH")}
        env.update(GELSWEEP_CACHE_DIR=d, PYTHONPATH=str(tree))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, "-m", "sweep.warm"], cwd=tree, env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if p.returncode != 0:
        return {"error": p.stderr[-2000:], "cpu_s": cpu, "wall_s": wall}
    return {"cpu_s": cpu, "wall_s": wall}


def cold_build(base: str = COMPILE_BASE, repeats: int = COMPILE_REPEATS, log=print) -> dict:
    """Cold compile of the default build (``python -m sweep.warm``, fresh caches each) as CPU
    seconds: A = the commit ``base`` (checked out into a temporary ``git worktree``), B = this
    working tree; ``repeats`` alternating runs of each, their medians and the ratio B/A."""
    out = {"base": base, "repeats": repeats, "A": [], "B": []}
    with tempfile.TemporaryDirectory(prefix="gelsweep_base_") as d:
        tree = Path(d) / "tree"
        git = ["git", "-C", str(ROOT)]
        try:
            subprocess.run(
                git + ["worktree", "add", "--detach", str(tree), base], capture_output=True, text=True, check=True
            )
        except (OSError, subprocess.CalledProcessError) as exc:
            return {"base": base, "error": f"git worktree add {base}: {getattr(exc, 'stderr', b'') or exc}"}
        try:
            for i in range(repeats):
                for side, where in (("A", tree), ("B", ROOT)):
                    r = _cold_build_cpu(where)
                    out[side].append(r)
                    log(f"cold build {side} ({base if side == 'A' else 'working tree'}) {i + 1}/{repeats}: {r}")
        finally:
            subprocess.run(git + ["worktree", "remove", "--force", str(tree)], capture_output=True)
    for side in ("A", "B"):
        ok = [r["cpu_s"] for r in out[side] if "error" not in r]
        out[side + "_median_cpu_s"] = statistics.median(ok) if ok else None
    a, b = out["A_median_cpu_s"], out["B_median_cpu_s"]
    out["ratio"] = b / a if a and b else None
    return out


# ----------------------------------------------------------------------------- fracture-map throughput
def fracture_map_scenes(quick: bool = False) -> list:
    """The issue's throughput workload at the DEFAULT settings: fd_star 1e2..1e6, 6 per decade, x beta."""
    from sweep.pipeline.study import expand_axis
    from sweep.scene import Scene

    fds = expand_axis("fd_star", FM_FD)
    if quick:
        fds = fds[::6]
    return [Scene(fd_star=f, beta=b) for f in fds for b in FM_BETA]


def _status_word(r: dict) -> str:
    return r.get("status", "?") + (" unresolved" if r.get("resolved") == 0 else "")


def fracture_map_in_process(log, quick: bool = False) -> dict:
    """The workload in one process, one core, scenes one after the other (sweep.pipeline.execute.run_scenes,
    what a task of run_study solves its scenes with), each timed."""
    from sweep.pipeline.execute import run_scenes
    from sweep.scene import Scene, run_scene

    scenes = fracture_map_scenes(quick)
    run_scene(Scene(mu0=-5e3, mu=-4.3e3, cells=20))  # compile outside the timing
    per = []
    t0 = time.perf_counter()
    for sc in scenes:
        t1 = time.perf_counter()
        r = run_scenes([sc])[0]
        per.append(
            dict(
                fd_star=sc.fd_star,
                beta=sc.beta,
                wall_s=time.perf_counter() - t1,
                status=_status_word(r),
                finest=r["levels"][-1] if r.get("levels") else r.get("method"),
            )
        )
    wall = time.perf_counter() - t0
    by_decade = collections.defaultdict(float)
    for p in per:
        by_decade[int(math.floor(math.log10(p["fd_star"]) + 1e-9))] += p["wall_s"]
    out = dict(
        scenes=len(scenes),
        wall_s=wall,
        scenes_per_s=len(scenes) / wall,
        status=dict(collections.Counter(p["status"] for p in per)),
        finest=dict(collections.Counter(str(p["finest"]) for p in per)),
        wall_by_decade={f"1e{k}": v for k, v in sorted(by_decade.items())},
        slowest=sorted(per, key=lambda p: -p["wall_s"])[:5],
    )
    log(
        f"fracture map in-process: {len(scenes)} scenes in {wall:.1f} s = {out['scenes_per_s']:.2f} scenes/s; "
        f"status {out['status']}; finest grid {out['finest']}"
    )
    return out


def fracture_map_study_object():
    """The workload as a study (kind "grid", the Scene defaults, the FM_FD x FM_BETA axes): its
    scenes equal fracture_map_scenes(), in the same order."""
    from sweep.pipeline.study import parse_study

    doc = {
        "study": {"title": "benchmark fracture-map workload", "kind": "grid", "batch": FM_BATCH},
        "axes": {"fd_star": dict(FM_FD), "beta": list(FM_BETA)},
    }
    return parse_study(doc, path="<bench.config FM_FD x FM_BETA>")


def _batch_status_words(b) -> list:
    """The status word of every scene of a checkpoint.Batch, as _status_word gives it from a dict."""
    codes, resolved = b.cols["status_code"], b.cols["resolved"]
    from sweep import meta

    words = {**meta.STATUS_WORDS, **b.words}
    return [words.get(int(c), str(int(c))) + (" unresolved" if int(r) == 0 else "") for c, r in zip(codes, resolved)]


def fracture_map_two_workers(log, workers: int = FM_WORKERS, repeats: int = FM_REPEATS) -> dict:
    """The same workload on a LocalCluster of worker processes through the task path of run_study
    (sweep.pipeline.execute.Dask + fan_out_study: tasks of FM_BATCH flat indices of the study,
    longest first, each a checkpoint.Batch back), timed from the first submit to the last result
    with the workers started and warm; median of ``repeats`` passes.  What run_study adds around
    it (the checkpoint, the netCDF file) is in the study line (fracture_map_study)."""
    import numpy as np

    from sweep.pipeline import stages
    from sweep.pipeline.execute import Dask, fan_out_study, representatives, warm

    study = fracture_map_study_object()
    scenes, schema = study.scenes, stages.schema(study)
    ex = Dask(workers=workers)
    try:
        ex.client.run(warm, representatives(scenes.kinds()))  # load the compile cache in every worker
        walls, status = [], {}
        for _ in range(repeats):
            got = []
            t0 = time.perf_counter()
            lost = fan_out_study(scenes, np.arange(len(scenes)), FM_BATCH, ex, schema, got.append)
            walls.append(time.perf_counter() - t0)
            status = dict(collections.Counter(w for b in got for w in _batch_status_words(b)))
            if lost:
                status["lost"] = len(lost)
    finally:
        ex.close()
    wall = statistics.median(walls)
    out = dict(
        scenes=len(scenes),
        workers=workers,
        walls_s=walls,
        wall_s=wall,
        scenes_per_s=len(scenes) / wall,
        status=status,
        path="fan_out_study",
    )
    log(
        f"fracture map on {workers} workers: {len(scenes)} scenes, median {wall:.2f} s of {repeats} = "
        f"{out['scenes_per_s']:.2f} scenes/s; status {status}"
    )
    return out


def _study_status(path: Path) -> dict:
    """Status word -> count of a study's NetCDF result."""
    import numpy as np
    import xarray as xr

    with xr.open_dataset(path) as ds:
        if "status" not in ds:
            return {}
        st = ds["status"]
        words = dict(
            zip(
                (int(v) for v in np.atleast_1d(st.attrs.get("flag_values", []))),
                str(st.attrs.get("flag_meanings", "")).split(),
            )
        )
        return dict(collections.Counter(words.get(int(v), str(int(v))) for v in st.values.ravel()))


def fracture_map_study(log, workers: int = FM_WORKERS, study: Path = STUDY) -> dict:
    """`python -m sweep run studies/fracture_map.toml` on a LocalCluster of 2 workers, timed from outside."""
    from sweep.pipeline.study import load_study

    with tempfile.TemporaryDirectory(prefix="bench_study_") as d:
        out = Path(d) / "fracture_map.nc"
        cmd = [
            sys.executable,
            "-m",
            "sweep",
            "run",
            str(study),
            "--out",
            str(out),
            "--workers",
            str(workers),
            "--quiet",
        ]
        t0 = time.perf_counter()
        try:
            p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=STUDY_TIMEOUT)
            rc, tail = p.returncode, (p.stdout + p.stderr)[-1500:]
        except subprocess.TimeoutExpired as exc:
            rc, tail = "timeout", str(exc)[-500:]
        wall = time.perf_counter() - t0
        status = {}
        if out.exists():
            try:
                status = _study_status(out)
            except Exception as exc:  # the timing stands without the status counts
                tail += f"\n(reading the result: {type(exc).__name__}: {exc})"
    total = len(load_study(study).scenes)
    res = dict(
        command=f"python -m sweep run {study.relative_to(ROOT)} --workers {workers}",
        rc=rc,
        wall_s=wall,
        scenes=total,
        scenes_per_s=(total / wall if (total and rc == 0) else None),
        status=status,
        tail=tail if rc != 0 else "",
    )
    log(
        f"fracture map study on {workers} workers: rc {rc}, {total} scenes in {wall:.1f} s "
        f"({res['scenes_per_s'] and round(res['scenes_per_s'], 2)} scenes/s); status {status}"
    )
    return res


def throughput(log, quick: bool, study: bool) -> dict:
    """The fracture-map rates: in one process; on two workers and the study file (full runs only)."""
    thr = {}
    try:
        thr["in_process"] = fracture_map_in_process(log, quick=quick)
        if not quick:
            thr["two_workers"] = fracture_map_two_workers(log)
        if study and not quick:
            thr["study"] = fracture_map_study(log)
    except Exception as exc:  # the benchmark's other results stand
        log(f"throughput: {type(exc).__name__}: {exc}")
        thr["error"] = f"{type(exc).__name__}: {exc}"
    return thr


# ----------------------------------------------------------------------------- fields cost
def fields_cost(log, quick: bool = False) -> dict:
    """A scene with fields at FIELDS_TIMES times against the same scene without: whole
    ``run_scene`` calls (the ladder, the fields of its two finest grids, the Dataset), alternated
    pair by pair after a warm-up of each, medians and the median of the pairwise ratios; the
    fields' own solve (the ladder's wall_s) apart from the rest of the call."""
    from sweep.analysis.fields import log_times, scene_fields
    from sweep.scene import run_scene

    out = {}
    pairs = FIELDS_QUICK_PAIRS if quick else FIELDS_PAIRS
    for name in FIELDS_QUICK_SCENES if quick else FIELDS_SCENES:
        sc = make_scene(name)
        first = run_scene(sc)
        tf = first["t_final"]
        times = log_times(tf * 1e-6, tf, FIELDS_TIMES - 1)
        ds = scene_fields(sc, times)
        plain, fields, ratios, solve = [], [], [], []
        for _ in range(pairs):
            t0 = time.perf_counter()
            run_scene(sc)
            t1 = time.perf_counter()
            ds = scene_fields(sc, times)
            t2 = time.perf_counter()
            plain.append(t1 - t0)
            fields.append(t2 - t1)
            ratios.append((t2 - t1) / (t1 - t0))
            solve.append(float(ds.attrs["wall_s"]))
        out[name] = {
            "times": int(times.size),
            "plain_s": statistics.median(plain),
            "fields_s": statistics.median(fields),
            "fields_solve_s": statistics.median(solve),
            "ratio": statistics.median(ratios),
            "ratio_range": [min(ratios), max(ratios)],
            "pairs": pairs,
            "plain_levels": first.get("levels"),
            "plain_grid": first.get("grid"),
            "fields_levels": json.loads(ds.attrs["levels"]),
            "cells_fields": int(ds.attrs["cells_fields"]),
            "nbytes": int(ds.nbytes),
        }
        r = out[name]
        log(
            f"fields {name}: plain {r['plain_s'] * 1e3:.1f} ms, with {r['times']} field times "
            f"{r['fields_s'] * 1e3:.1f} ms (solve {r['fields_solve_s'] * 1e3:.1f} ms): {r['ratio']:.2f}x"
        )
    return out


# ----------------------------------------------------------------------------- critical queries
def critical_cost(log, quick: bool = False) -> dict:
    """``sweep.analysis.critical.critical_rate`` on the paper's drying scene for each fracture stress:
    wall from an empty memo (median of repeats), solves, verdict, the critical F_d* and its error;
    then the same query with the memo warm (no solve)."""
    from sweep.analysis.critical import clear_memo, critical_rate
    from sweep.scene import Scene

    scene = Scene(mu0=0.0, mu=-5e3)
    critical_rate(scene, 3.0)  # compile / load the kernels outside the timing
    out = {}
    for s_f in CRITICAL_QUICK_STRESSES if quick else CRITICAL_STRESSES:
        walls = []
        for _ in range(CRITICAL_QUICK_REPEATS if quick else CRITICAL_REPEATS):
            clear_memo()
            t0 = time.perf_counter()
            r = critical_rate(scene, s_f)
            walls.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        again = critical_rate(scene, s_f)
        warm = time.perf_counter() - t0
        out[f"{s_f:g}"] = {
            "fracture_stress": s_f,
            "wall_s": statistics.median(walls),
            "walls_s": walls,
            "solves": r["solves"],
            "verdict": r["verdict"],
            "critical_fd_star": r.get("critical_fd_star"),
            "critical_fd_star_err": r.get("critical_fd_star_err"),
            "warm_wall_s": warm,
            "warm_solves": again["solves"],
        }
        e = out[f"{s_f:g}"]
        log(
            f"critical s_f {s_f:g}: {e['verdict']} F_d* {e['critical_fd_star']} in {e['wall_s']:.2f} s "
            f"({e['solves']} solves); memo warm {e['warm_wall_s'] * 1e3:.1f} ms ({e['warm_solves']} solves)"
        )
    clear_memo()
    return out


# ----------------------------------------------------------------------------- protocol queries
def protocol_cost(log, quick: bool = False) -> dict:
    """``sweep.analysis.schedule.stress_limited_schedule`` (``gelsweep protocol``) on the paper's drying
    scene with a 0.76 mm bead, per fracture stress: CPU and wall seconds of one query from an empty
    memo (the constant critical rate, the schedule, and the 2/3/5-stage recipes), solves, ladder
    runs, drying times and the speedup."""
    from sweep.analysis.critical import clear_memo
    from sweep.analysis.schedule import stress_limited_schedule
    from sweep.scene import Scene
    from sweep.units import Scales

    scene = Scene(mu0=0.0, mu=-5e3)
    scales = Scales(a_d=PROTOCOL_A_D)
    out = {}
    for s_f in PROTOCOL_QUICK_STRESSES if quick else PROTOCOL_STRESSES:
        clear_memo()
        c0, t0 = time.process_time(), time.perf_counter()
        r = stress_limited_schedule(scene, s_f, scales, recipes=() if quick else (2, 3, 5))
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
        out[s_f] = {
            "fracture_stress": s_f,
            "cpu_s": cpu,
            "wall_s": wall,
            "solves": r["solves"],
            "ladder_runs": r["ladder_runs"],
            "verdict": r["verdict"],
            "stages": None if r["schedule"] is None else len(r["schedule"]["t"]),
            "drying_time_h": r["drying_time_h"],
            "constant_drying_time_h": r["constant_drying_time_h"],
            "speedup": r["speedup"],
            "max_s_theta_kpa": r["max_s_theta_kpa"],
            "staged": {str(x["stages"]): x.get("drying_time_h") for x in r["staged"]},
        }
        e = out[s_f]
        log(
            f"protocol {s_f}: {e['verdict']} speedup {e['speedup']} in {e['cpu_s']:.2f} s CPU "
            f"({e['wall_s']:.2f} s wall, {e['solves']} solves, {e['ladder_runs']} ladder runs)"
        )
    clear_memo()
    return out
