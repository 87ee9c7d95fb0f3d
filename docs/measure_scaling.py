"""Measure the study layer on the cheap million-scene study and smaller cuts of it (docs/scaling.md).

    .venv/bin/python docs/measure_scaling.py OUTDIR N [N ...]      # N in 1e3 1e4 1e5 1e6

For each N: a cut of studies/million_cheap.toml with N scenes (fewer values per axis), run as
``python -m sweep run CUT --out OUTDIR/cutN.nc --workers 2 --quiet --restart`` in a fresh process
whose own peak RSS (getrusage RUSAGE_SELF: the client, with the dask scheduler it hosts, not the
workers) and CPU time are printed with the wall time, one line of JSON per N.

    .venv/bin/python docs/measure_scaling.py --parts OUTDIR [N]   # the client's work per scene, by part
    .venv/bin/python docs/measure_scaling.py --kill OUTDIR N      # SIGKILL at ~50 %, then --resume

``--kill`` runs the cut of N scenes, kills the client's whole process group with SIGKILL once
the checkpoint holds half of them, reruns with ``--resume`` and compares the result with
OUTDIR/cutN.nc (an uninterrupted run of the same cut, from the first form) variable by variable.
"""

import json
import re
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
NUMS = {1000: (10, 10, 10), 10_000: (100, 10, 10), 100_000: (100, 100, 10), 1_000_000: (100, 100, 100)}
CLIENT = """
import resource, sys, time
t0 = time.perf_counter()
from sweep.cli.commands import main
rc = main(sys.argv[1:])
ru = resource.getrusage(resource.RUSAGE_SELF)
print("CLIENT", rc, time.perf_counter() - t0, ru.ru_maxrss / 1024, ru.ru_utime + ru.ru_stime, file=sys.stderr)
"""


def cut(n: int, out: Path) -> Path:
    text = (REPO / "studies" / "million_cheap.toml").read_text()
    nums = iter(NUMS[n])
    text = re.sub(r"num = 100", lambda m: f"num = {next(nums)}", text)
    p = out / f"cut{n}.toml"
    p.write_text(text)
    return p


def _client(args, **kw):
    return subprocess.Popen(
        [sys.executable, "-c", CLIENT, *map(str, args)], cwd=REPO, stderr=subprocess.PIPE, text=True, **kw
    )


def kill_resume(out: Path, n: int):
    import os
    import signal

    import numpy as np
    import xarray as xr

    sys.path.insert(0, str(REPO))
    from sweep.pipeline.checkpoint import peek

    study = cut(n, out)
    res = out / f"killed{n}.nc"
    argv = ["run", study, "--out", res, "--workers", "2", "--quiet", "--restart"]
    t0 = time.perf_counter()
    p = _client(argv, start_new_session=True)
    while p.poll() is None and peek(res)[1] < n // 2:
        time.sleep(0.2)
    os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    first = time.perf_counter() - t0
    saved = peek(res)[1]
    t0 = time.perf_counter()
    p = _client(["run", study, "--out", res, "--workers", "2", "--quiet", "--resume"])
    _, err = p.communicate()
    wall = time.perf_counter() - t0
    line = [x for x in err.splitlines() if x.startswith("CLIENT")]
    reused = [x for x in err.splitlines() if x.startswith("reused")]
    _, rc, _, rss, cpu = line[-1].split()
    same = None
    ref = out / f"cut{n}.nc"
    if ref.exists():
        with xr.open_dataset(res, chunks={}) as a, xr.open_dataset(ref, chunks={}) as b:
            names = [v for v in a.data_vars if v not in ("wall_s",) and a[v].dtype.kind in "fiub"]
            same = all(
                bool(
                    (
                        (a[v] == b[v]) | (np.isnan(a[v]) & np.isnan(b[v])) if a[v].dtype.kind == "f" else (a[v] == b[v])
                    ).all()
                )
                for v in names
            )
            same = same and bool((a["message"] == b["message"]).all())
    print(
        json.dumps(
            {
                "scenes": n,
                "killed_after_s": round(first, 1),
                "saved_at_kill": saved,
                "resume": reused[0] if reused else None,
                "resume_rc": int(rc),
                "resume_wall_s": round(wall, 1),
                "resume_client_peak_rss_mb": round(float(rss), 1),
                "resume_client_cpu_s": round(float(cpu), 1),
                "equals_uninterrupted": same,
            }
        ),
        flush=True,
    )


def main():
    if sys.argv[1] == "--kill":
        return kill_resume(Path(sys.argv[2]), int(float(sys.argv[3])))
    if sys.argv[1] == "--parts":
        return parts(Path(sys.argv[2]), int(float(sys.argv[3])) if len(sys.argv) > 3 else 100_000)
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    for arg in sys.argv[2:]:
        n = int(float(arg))
        study = cut(n, out)
        t0 = time.perf_counter()
        r = subprocess.run(
            [
                sys.executable,
                "-c",
                CLIENT,
                "run",
                str(study),
                "--out",
                str(out / f"cut{n}.nc"),
                "--workers",
                "2",
                "--quiet",
                "--restart",
            ],
            cwd=REPO,
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - t0
        line = [x for x in r.stderr.splitlines() if x.startswith("CLIENT")]
        if r.returncode != 0 or not line:
            print(r.stderr, file=sys.stderr)
            sys.exit(1)
        _, rc, inner, rss, cpu = line[-1].split()
        print(
            json.dumps(
                {
                    "scenes": n,
                    "wall_s": round(wall, 2),
                    "client_peak_rss_mb": round(float(rss), 1),
                    "client_cpu_s": round(float(cpu), 2),
                    "client_cpu_us_per_scene": round(float(cpu) / n * 1e6, 1),
                    "result_mb": round((out / f"cut{n}.nc").stat().st_size / 1e6, 2),
                }
            ),
            flush=True,
        )


def parts(out: Path, n: int = 100_000):
    """The client's work per scene, part by part, in this process (cheap scenes of the cut of n)."""
    import pickle

    import numpy as np

    from sweep.pipeline.checkpoint import Checkpoint, record_schema
    from sweep.pipeline.execute import make_tasks, run_task
    from sweep.pipeline.result import dataset_from_reader, write_atomic
    from sweep.pipeline.study import load_study

    out.mkdir(parents=True, exist_ok=True)
    path = cut(n, out)
    load_study(path)  # imports and numba's cache, not timed
    t = time.perf_counter()
    study = load_study(path)
    res = {"validation (load_study)": time.perf_counter() - t}
    t = time.perf_counter()
    tasks = make_tasks(study.scenes, np.arange(n), study.batch)
    res["task packing (make_tasks)"] = time.perf_counter() - t
    schema = record_schema(study)
    t = time.perf_counter()
    blobs = [pickle.dumps((study.scenes, idx, schema)) for idx in tasks]
    res["task serialisation (pickle)"] = time.perf_counter() - t
    t = time.perf_counter()
    batches = [run_task(pickle.loads(b)) for b in blobs]
    worker = time.perf_counter() - t
    t = time.perf_counter()
    got = [pickle.loads(pickle.dumps(b)) for b in batches]
    res["result transfer (pickle of the Batch, both ways)"] = time.perf_counter() - t
    del batches
    header = {"study_hash": study.hash, "scenes": n}
    ck = Checkpoint(out / "parts.nc", header, resume=False, restart=True)
    t = time.perf_counter()
    for b in got:
        ck.append(b)
    ck.sync()
    res["checkpoint append (+ fsync every 1 s)"] = time.perf_counter() - t
    del got
    t = time.perf_counter()
    reader = ck.reader()
    ds = dataset_from_reader(study, reader, {"command": "parts"})
    write_atomic(ds, out / "parts.nc")
    res["assembly + compressed netCDF write"] = time.perf_counter() - t
    reader.close()
    ck.remove()
    for k, v in res.items():
        print(f"{k}: {v / n * 1e6:.2f} us/scene ({v:.2f} s)")
    print(
        f"client total: {sum(res.values()) / n * 1e6:.2f} us/scene; worker (run_task: scenes built, solved, "
        f"packed, one process): {worker / n * 1e6:.1f} us/scene"
    )


if __name__ == "__main__":
    main()
