"""One name, a version, the shipped studies by name and ``warm``: ``gelsweep`` as real processes.

- ``gelsweep --version`` (the installed script) and ``python -m sweep --version`` print
  ``gelsweep VERSION``, VERSION from pyproject.toml; help and error lines say ``gelsweep``;
- ``studies`` lists every shipped study in one line (name, scenes, title);
- ``run NAME`` runs a shipped study by name; a file of that name wins; a name that is neither is
  one line listing the shipped names, exit 2, nothing written; the result's ``history`` says
  ``gelsweep run ...`` (and a fields file's ``gelsweep fields ...``);
- ``warm`` compiles ahead (here: finds the kernels in the cache) and ``--quiet`` prints nothing.
"""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import xarray as xr
from support import REPO, assert_bad_input, sweep_cmd, write_study

VERSION = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
SHIPPED = sorted(p.stem for p in (REPO / "studies").glob("*.toml"))


def cli(*argv, cwd=None, timeout=300):
    return subprocess.run(sweep_cmd(*argv), cwd=cwd, capture_output=True, text=True, timeout=timeout)


def test_version_from_the_script_and_the_module():
    script = Path(sys.executable).parent / "gelsweep"
    for argv in ([str(script), "--version"], sweep_cmd("--version")):
        p = subprocess.run(argv, capture_output=True, text=True, timeout=60)
        assert (p.returncode, p.stdout, p.stderr) == (0, f"gelsweep {VERSION}\n", ""), argv


def test_help_says_gelsweep():
    top = cli("--help").stdout
    assert top.startswith("usage: gelsweep ") and "python -m sweep" not in top
    for command in ("scene", "run", "plot", "critical", "fit", "fields", "cluster-script", "studies", "warm"):
        p = cli(command, "--help")
        assert p.returncode == 0 and p.stdout.startswith(f"usage: gelsweep {command} "), (command, p.stdout[:200])
        assert "python -m sweep" not in p.stdout, command


def test_studies_lists_each_shipped_study_in_one_line():
    p = cli("studies")
    assert p.returncode == 0 and p.stderr == "", p.stderr
    lines = p.stdout.splitlines()
    assert [ln.split()[0] for ln in lines] == SHIPPED
    for ln, name in zip(lines, SHIPPED):
        doc = tomllib.loads((REPO / "studies" / f"{name}.toml").read_text())
        assert ln.endswith("  " + doc["study"]["title"]), ln
    smoke = lines[SHIPPED.index("smoke")].split()
    assert smoke[1:3] == ["12", "scenes"]
    big = lines[SHIPPED.index("million_cheap")].split()
    assert big[1:3] == ["1,000,000", "scenes"]


def test_run_a_shipped_study_by_name(tmp_path):
    p = cli("run", "smoke", "--out", "s.nc", "--workers", "0", "--quiet", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    with xr.open_dataset(tmp_path / "s.nc") as ds:
        assert (ds.sizes["fd_star"], ds.sizes["beta"]) == (4, 3)
        assert Path(ds.attrs["study_file"]).resolve() == (REPO / "studies" / "smoke.toml").resolve()
        assert ds.attrs["history"].endswith(" gelsweep run smoke --out s.nc --workers 0 --quiet"), ds.attrs["history"]
        assert ds.attrs["package_version"] == VERSION


def test_a_file_of_that_name_wins(tmp_path):
    write_study(tmp_path / "smoke", axes="fd_star = [1e4, inf]\nbeta = [1.5]")
    p = cli("run", "smoke", "--out", "s.nc", "--workers", "0", "--quiet", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    with xr.open_dataset(tmp_path / "s.nc") as ds:
        assert (ds.sizes["fd_star"], ds.sizes["beta"]) == (2, 1) and ds.attrs["title"] == "test study"


def test_a_name_that_is_neither_lists_the_shipped_studies(tmp_path):
    for command in ("run", "cluster-script"):
        extra = ["--out", "x.nc"] if command == "run" else []
        line = assert_bad_input([command, "smok", *extra], "nor a shipped study", tmp_path)
        assert line.startswith(f"gelsweep {command}: error: smok: ")
        assert line.endswith("allowed: a study file, or a shipped study: " + ", ".join(SHIPPED)), line
    line = assert_bad_input(["run", "nowhere/s.toml", "--out", "x.nc"], "cannot read study file", tmp_path)
    assert line.endswith(", ".join(SHIPPED))


def test_fields_history_names_the_command(tmp_path):
    argv = ["fields", "--fd-star", "1e4", "--cells", "16", "--times", "0,1e-3", "--out", "f.nc"]
    p = cli(*argv, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    with xr.open_dataset(tmp_path / "f.nc") as ds:
        assert ds.attrs["history"] == "gelsweep " + " ".join(argv)


def test_warm_finds_the_kernels_compiled():
    p = cli("warm")
    assert p.returncode == 0 and p.stdout == "", p.stderr
    assert p.stderr.startswith("kernels already in numba's cache ("), p.stderr
    p = cli("warm", "--quiet")
    assert (p.returncode, p.stdout, p.stderr) == (0, "", "")
    p = subprocess.run([sys.executable, "-m", "sweep.warm", "--bogus"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stderr.startswith("gelsweep warm: error: unknown argument '--bogus'"), p.stderr


def test_the_script_and_the_module_end_quietly_on_a_closed_pipe():
    """`gelsweep scene --json | true` with the installed script as with ``python -m sweep``: no
    traceback, the status of a process ended by SIGPIPE (141)."""
    script = Path(sys.executable).parent / "gelsweep"
    scene = ["scene", "--json", "--rtol", "1e-2", "--cells", "16"]
    for argv in ([str(script), *scene], sweep_cmd(*scene)):
        p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        p.stdout.close()  # the reader leaves before anything is written
        err = p.stderr.read().decode()
        assert p.wait(timeout=300) == 141, (argv, err)
        assert "Traceback" not in err and "BrokenPipe" not in err, err
