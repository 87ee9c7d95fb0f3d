"""Measure the study layer on the cheap million-scene study and smaller cuts of it (docs/scaling.md).

    .venv/bin/python docs/measure_scaling.py OUTDIR N [N ...]      # N in 1e3 1e4 1e5 1e6

For each N: a cut of studies/million_cheap.toml with N scenes (fewer values per axis), run as
``python -m sweep run CUT --out OUTDIR/cutN.nc --workers 2 --quiet --restart`` in a fresh process
whose own peak RSS (getrusage RUSAGE_SELF: the client, with the dask scheduler it hosts, not the
workers) and CPU time are printed with the wall time, one line of JSON per N.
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
from sweep.cli import main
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


def main():
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    for arg in sys.argv[2:]:
        n = int(float(arg))
        study = cut(n, out)
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-c", CLIENT, "run", str(study), "--out", str(out / f"cut{n}.nc"),
                            "--workers", "2", "--quiet", "--restart"], cwd=REPO, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        line = [x for x in r.stderr.splitlines() if x.startswith("CLIENT")]
        if r.returncode != 0 or not line:
            print(r.stderr, file=sys.stderr)
            sys.exit(1)
        _, rc, inner, rss, cpu = line[-1].split()
        print(json.dumps({"scenes": n, "wall_s": round(wall, 2), "client_peak_rss_mb": round(float(rss), 1),
                          "client_cpu_s": round(float(cpu), 2), "client_cpu_us_per_scene": round(float(cpu) / n * 1e6, 1),
                          "result_mb": round((out / f"cut{n}.nc").stat().st_size / 1e6, 2)}), flush=True)


if __name__ == "__main__":
    main()
