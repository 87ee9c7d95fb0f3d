"""`gelsweep plot` refuses bad input (issue #9, item 2), through the real CLI process.

Each row: exit status 2, exactly one stderr line `gelsweep plot: error: ...` that names
the offending file, no traceback, and nothing written or overwritten (every file under the
work directory keeps its bytes and mtime; an existing figure given as --out is untouched).
Tests run as root, whom permissions do not stop: an unwritable place is a path under a
regular file.
"""

import subprocess

import pytest
import xarray as xr
from support import fail_one_scene, sweep_cmd, write_study

from sweep.cli import commands as cli

PREFIX = "gelsweep plot: error: "


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """Two real results (a fracture map and a max-stress curve) and assorted non-results."""
    w = tmp_path_factory.mktemp("badplot")
    fm = write_study(w / "map.toml")
    assert cli.main(["run", str(fm), "--out", str(w / "map.nc"), "--workers", "0", "--quiet"]) == 0
    curve = write_study(w / "curve.toml", kind="max_stress_curve", axes="fd_star = [1e4, 1e5, inf]")
    assert cli.main(["run", str(curve), "--out", str(w / "curve.nc"), "--workers", "0", "--quiet"]) == 0
    (w / "notes.txt").write_text("not a result\n")
    (w / "empty.nc").write_bytes(b"")
    (w / "adir").mkdir()
    xr.Dataset({"x": ("n", [1.0, 2.0])}, attrs={"title": "someone else's"}).to_netcdf(w / "foreign.nc")
    (w / "old.png").write_bytes(b"sentinel figure")  # an existing figure: must survive bad input
    for p in w.glob("*.toml"):
        p.unlink()
    return w


def snapshot(root):
    return {
        p.relative_to(root): (p.stat().st_mtime_ns, p.read_bytes() if p.is_file() else None)
        for p in sorted(root.rglob("*"))
    }


def refused(work, args, names):
    """Run `plot` with ``args`` (relative to ``work``): exit 2, one line naming ``names``, no trace, no write."""
    before = snapshot(work)
    r = subprocess.run(sweep_cmd("plot", *args), cwd=work, capture_output=True, text=True, timeout=120)
    lines = r.stderr.splitlines()
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert len(lines) == 1 and lines[0].startswith(PREFIX), r.stderr
    assert "Traceback" not in r.stderr and r.stdout == ""
    for n in names:
        assert n in lines[0], (n, lines[0])
    assert snapshot(work) == before
    return lines[0]


ROWS = [
    # (arguments, text the message must contain)
    (["notes.txt", "--out", "old.png"], ["notes.txt", "not a netCDF file"]),
    (["foreign.nc", "--out", "old.png"], ["foreign.nc", "not a gelsweep result"]),
    (["empty.nc"], ["empty.nc", "is empty"]),
    (["adir", "--out", "old.png"], ["adir", "is a directory"]),
    (["missing.nc"], ["missing.nc", "no such file"]),
    (["map.nc", "--out", "notes.txt/fig.png"], ["notes.txt/fig.png", "is a file, not a directory"]),
    (["map.nc", "--out", "notes.txt/sub/fig.png"], ["notes.txt/sub/fig.png", "is a file, not a directory"]),
    (["map.nc", "--out", "nowhere/fig.png"], ["nowhere/fig.png", "does not exist"]),
    (["map.nc", "--out", "map.nc"], ["map.nc", "not a figure format", ".png", ".pdf", ".svg"]),
    (["map.nc", "--out", "fig"], ["fig", "no suffix", ".png"]),
    (["map.nc", "--out", "adir"], ["adir", "no suffix"]),
    (["curve.nc", "--compare", "notes.txt", "--out", "old.png"], ["--compare notes.txt", "not a netCDF file"]),
    (
        ["curve.nc", "--compare", "map.nc", "--out", "old.png"],
        ["--compare map.nc", "'fracture_map'", "max_stress_curve"],
    ),
    (["curve.nc", "--compare", "missing.nc"], ["--compare missing.nc", "no such file"]),
    (["map.nc", "--compare", "curve.nc", "--out", "old.png"], ["map.nc", "--compare overlays max-stress curves"]),
]


@pytest.mark.parametrize("args, names", ROWS, ids=[" ".join(a) for a, _ in ROWS])
def test_bad_plot_input_is_refused(work, args, names):
    refused(work, args, names)


def test_an_existing_directory_as_out_is_refused(work):
    (work / "figs.png").mkdir()
    try:
        refused(work, ["map.nc", "--out", "figs.png"], ["figs.png", "is a directory"])
    finally:
        (work / "figs.png").rmdir()


def test_good_input_still_plots_and_replaces_the_figure(work):
    """The control: the same files and --out that the rows above refuse are fine when correct."""
    r = subprocess.run(
        sweep_cmd("plot", "curve.nc", "--compare", "curve.nc", "--out", "old.png"),
        cwd=work,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert (work / "old.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in work.iterdir() if ".tmp" in p.name]  # the temp file was renamed away
    (work / "old.png").write_bytes(b"sentinel figure")  # restore for the other tests


def test_a_result_with_failed_scenes_plots_without_them_and_exits_3(work, tmp_path, monkeypatch):
    """Exit-status policy: 3 = the work ran but some scene(s) failed; the figure is still written."""
    fail_one_scene(monkeypatch)
    study = write_study(tmp_path / "flaky.toml")
    cli.main(["run", str(study), "--out", str(tmp_path / "flaky.nc"), "--workers", "0", "--quiet"])
    r = subprocess.run(
        sweep_cmd("plot", "flaky.nc", "--out", "flaky.png"), cwd=tmp_path, capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 3, r.stderr
    assert (tmp_path / "flaky.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "1 of 6 scenes failed" in r.stderr and "Traceback" not in r.stderr
