"""The built wheel, installed into a fresh virtual environment, works from any directory.

Slow (a venv, dependencies from pip's cache, a cold compile of the kernels): marked ``wheel``,
deselected from ``make test`` and run by ``make test-wheel`` (``.ci/run`` runs it after the suite).

One test, in steps that build on each other:
- the wheel is built (``pip wheel --no-deps``) from a copy of the source tree (so no stale
  ``build/`` of the checkout leaks into it, and the checkout gets none), and its file list is
  exactly the source's packages: every ``.py`` of kernels/, solver/ and sweep/, the shipped
  studies as ``sweep/studies/*.toml``, the example data and ``sweep/variables.toml``, nothing
  else (no tests, bench, caches);
- it is installed into a new venv (no system site-packages) and, from an empty directory with a
  private ``XDG_CACHE_HOME`` and no ``PYTHONPATH``/``NUMBA_CACHE_DIR``/``GELSWEEP_CACHE_DIR``, the
  installed ``gelsweep`` runs ``--version``, ``warm``, ``scene --json``, ``studies``,
  ``run smoke --out s.nc`` and ``python -c "import sweep.paper_figures"``, each checked on its output;
- numba's cache is in ``$XDG_CACHE_HOME/gelsweep`` and no cache file is under site-packages.
The wall time of each step and the CPU time of all its processes are printed (``make test-wheel``
shows them).
"""

from __future__ import annotations

import json
import os
import resource
import shutil
import subprocess
import sys
import time
import tomllib
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.wheel

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("kernels", "solver", "sweep")
CACHE_SUFFIXES = (".nbi", ".nbc")  # numba's cache index and data files
SKIP = shutil.ignore_patterns(
    ".git", ".venv", ".numba-cache", "__pycache__", "*.pyc", "build", "dist", "*.egg-info", "results", ".pytest_cache"
)


def run(argv, cwd, env=None, timeout=1800):  # a bound against a hang, not a speed check
    p = subprocess.run([str(a) for a in argv], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert p.returncode == 0, f"{argv}: rc {p.returncode}\nstdout: {p.stdout[-3000:]}\nstderr: {p.stderr[-3000:]}"
    return p


def expected_wheel_files() -> set:
    """What the wheel must hold besides its .dist-info: the source's modules, the studies, the
    example data (the tutorial's CSV) and sweep.meta's table of variables."""
    out = {p.relative_to(REPO).as_posix() for pkg in PACKAGES for p in (REPO / pkg).rglob("*.py")}
    out |= {f"sweep/studies/{p.name}" for p in (REPO / "studies").glob("*.toml")}
    out |= {f"sweep/data/{p.name}" for p in (REPO / "sweep" / "data").glob("*.csv")}
    out.add("sweep/variables.toml")
    return out


def test_wheel_installs_and_runs_from_anywhere(tmp_path):
    times = {}
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    src = tmp_path / "src"
    shutil.copytree(REPO, src, ignore=SKIP)
    dist = tmp_path / "dist"
    run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir", dist, src], cwd=tmp_path)
    (whl,) = dist.glob("gelsweep-*.whl")
    times["build the wheel"] = time.perf_counter() - t

    names = set(zipfile.ZipFile(whl).namelist())
    info = {n for n in names if n.split("/")[0].endswith(".dist-info")}
    assert names - info == expected_wheel_files(), {
        "missing": sorted(expected_wheel_files() - names),
        "extra": sorted(names - info - expected_wheel_files()),
    }
    assert {"kernels/eulerian/__init__.py", "sweep/paper_figures/__init__.py", "sweep/studies/smoke.toml"} <= names

    t = time.perf_counter()
    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", venv], cwd=tmp_path)
    py, gelsweep = venv / "bin" / "python", venv / "bin" / "gelsweep"
    run([py, "-m", "pip", "install", "--quiet", whl], cwd=tmp_path)
    times["venv and install"] = time.perf_counter() - t

    home = tmp_path / "anywhere"
    home.mkdir()
    xdg = tmp_path / "xdg-cache"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR", "GELSWEEP_CACHE_DIR")}
    env.update(XDG_CACHE_HOME=str(xdg), PATH=f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}")
    site = Path(run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], home, env).stdout.strip())

    t = time.perf_counter()
    version = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
    assert run([gelsweep, "--version"], home, env).stdout == f"gelsweep {version}\n"
    assert run([py, "-m", "sweep", "--version"], home, env).stdout == f"gelsweep {version}\n"
    where = run([py, "-c", "import sweep, kernels; print(sweep.__file__); print(kernels.__file__)"], home, env).stdout
    assert all(Path(w).is_relative_to(site) for w in where.split()), where  # the installed copy, not the checkout
    times["--version"] = time.perf_counter() - t

    t = time.perf_counter()
    warm = run([gelsweep, "warm"], home, env).stderr
    assert "kernels compiled into numba's cache" in warm and str(xdg / "gelsweep") in warm, warm
    times["warm (cold compile)"] = time.perf_counter() - t

    t = time.perf_counter()
    scene = json.loads(run([gelsweep, "scene", "--json"], home, env).stdout)
    assert scene["status_code"] == 0 and 0.0 < scene["max_s_theta"] < float("inf"), scene
    from sweep.scene import Scene, run_scene  # the checkout's code on the same scene: the same numbers

    mine = run_scene(Scene())
    assert set(scene) == set(mine) | {"startup_s"}
    assert scene["max_s_theta"] == mine["max_s_theta"] and scene["a_final"] == mine["a_final"]
    times["scene --json"] = time.perf_counter() - t

    t = time.perf_counter()
    lines = run([gelsweep, "studies"], home, env).stdout.splitlines()
    shipped = sorted(p.stem for p in (REPO / "studies").glob("*.toml"))
    assert [ln.split()[0] for ln in lines] == shipped, lines
    for ln, name in zip(lines, shipped):
        title = tomllib.loads((REPO / "studies" / f"{name}.toml").read_text())["study"]["title"]
        assert ln.endswith(title) and " scenes " in ln, ln
    times["studies"] = time.perf_counter() - t

    t = time.perf_counter()
    p = run([gelsweep, "run", "smoke", "--out", "s.nc"], home, env)
    assert "wrote s.nc: 12 scenes" in p.stderr, p.stderr
    info = run([py, "-c", SHOW_RESULT, "s.nc"], home, env).stdout
    res = json.loads(info)
    assert res["dims"]["fd_star"] == 4 and res["dims"]["beta"] == 3 and res["failed_scenes"] == 0, res
    assert res["history"].endswith(" gelsweep run smoke --out s.nc"), res
    assert Path(res["study_file"]) == site / "sweep" / "studies" / "smoke.toml", res
    assert res["package_version"] == version, res
    times["run smoke --out s.nc"] = time.perf_counter() - t

    t = time.perf_counter()
    run([py, "-c", "import sweep.paper_figures"], home, env)
    times["import sweep.paper_figures"] = time.perf_counter() - t

    in_site = [p for p in site.rglob("*") if p.suffix in CACHE_SUFFIXES]
    assert in_site == [], in_site[:5]
    in_user = [p for p in (xdg / "gelsweep").rglob("*") if p.suffix in CACHE_SUFFIXES]
    assert len(in_user) > 10, in_user
    assert sorted(os.listdir(home)) == ["s.nc"]  # nothing else written where the user stands

    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime)
    total = sum(times.values())
    report = ", ".join(f"{k} {v:.1f} s" for k, v in times.items())
    print(f"\nwheel test: {total:.0f} s wall, {cpu:.0f} s CPU of its processes ({report})")


SHOW_RESULT = """
import json, sys
import xarray as xr
ds = xr.open_dataset(sys.argv[1])
a = ds.attrs
print(json.dumps({"dims": dict(ds.sizes), "failed_scenes": int(a["failed_scenes"]), "history": a["history"],
                  "study_file": a["study_file"], "package_version": a["package_version"]}))
"""
