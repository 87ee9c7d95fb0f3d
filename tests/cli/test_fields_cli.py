"""``gelsweep fields`` and ``gelsweep plot SCENE.nc`` as real processes (issue #12).

Specified: a fields file is written with the requested times and plots as the six-panel profile
figure (exit 0); bad input is one line on stderr, exit status 2, nothing written, an existing
file that is not a fields file never overwritten.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import xarray as xr

ROOT = Path(__file__).resolve().parents[2]
SWELL = ["--mu0", "-5e3", "--mu", "0", "--rtol", "1e-2"]


def sweep(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "sweep", *args], capture_output=True, text=True, cwd=cwd or ROOT, timeout=600
    )


def test_fields_file_and_its_profile_figure(tmp_path):
    out = tmp_path / "swell.nc"
    p = sweep("fields", *SWELL, "--log-times", "1e-6,1e-2,3", "--out", str(out))
    assert p.returncode == 0, p.stderr
    with xr.open_dataset(out) as ds:
        assert ds.attrs["plot_kind"] == "profiles"
        assert ds["time"].values.tolist() == [0.0, 1e-6, 1e-4, 1e-2]
        assert ds["phi_f"].dims == ("time", "R")
    png = tmp_path / "swell.png"
    q = sweep("plot", str(out), "--out", str(png))
    assert q.returncode == 0, q.stderr
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize(
    "args, words",
    [
        (["--times", "0,-1"], "--times: times = -1 is not finite and >= 0"),
        ([], "give exactly one of --times"),
        (["--times", "1", "--log-times", "1,2,3"], "give exactly one of --times"),
        (["--log-times", "1,0.5,3"], "0 < A < B"),
        (["--log-times", "1e-3,1,x"], "must be numbers"),
        (["--times", "1", "--grid", "paper"], "--grid paper has no fields"),
        (["--times", "1", "--rtol", "5"], "--rtol"),
    ],
)
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, args, words):
    out = tmp_path / "x.nc"
    p = sweep("fields", *args, "--out", str(out))
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gelsweep fields: error: ") and words in lines[0], p.stderr
    assert "Traceback" not in p.stderr
    assert list(tmp_path.iterdir()) == []


def test_an_existing_file_that_is_not_a_fields_file_is_not_overwritten(tmp_path):
    out = tmp_path / "notes.nc"
    out.write_text("my notes")
    p = sweep("fields", *SWELL, "--times", "1e-3", "--out", str(out))
    assert p.returncode == 2 and "will not be overwritten" in p.stderr
    assert out.read_text() == "my notes"


@pytest.mark.parametrize("name, words", [("x.txt", "ending in .nc"), ("missing/x.nc", "does not exist")])
def test_bad_out_is_refused(tmp_path, name, words):
    p = sweep("fields", *SWELL, "--times", "1e-3", "--out", str(tmp_path / name))
    assert p.returncode == 2 and words in p.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_fields_build_is_warmed_and_then_no_compile_notice(tmp_path):
    """sweep.warm (run by `make venv`) compiles what a fields run needs (the solver's one build and
    the snapshot kernel, kernels.observe.snapshot_rows): afterwards numba's cache index holds them
    and a first `fields` process starts without the compile notice."""
    from kernels import observe, solve
    from sweep.pipeline.execute import compiled_kinds, fields_compiled, fields_kind, warm_fields

    warm_fields("auto")
    assert fields_kind("auto") in compiled_kinds(solve.solve_scene)
    assert compiled_kinds(observe.snapshot_rows) and fields_compiled("auto") is True
    p = sweep("fields", *SWELL, "--times", "0,1e-3", "--out", str(tmp_path / "f.nc"))
    assert p.returncode == 0, p.stderr
    assert "compiling" not in p.stderr, p.stderr
