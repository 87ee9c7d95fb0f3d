"""Bad input to `python -m sweep run` (real CLI processes).

Specified for every row: exit status 2, exactly one line on stderr naming what is wrong (the
expected text), no traceback, nothing on stdout, and the working directory byte for byte as
before (nothing written, nothing overwritten; an existing result and a foreign file survive).
Tests run as root, so permission bits stop nothing: unwritable places are a path under a regular
file, sysfs (read-only for root too) and, where the filesystem allows it, an immutable directory.
"""

import hashlib
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from support import sweep_cmd, write_study

from sweep.cli import commands as cli

OTHER_AXES = "fd_star = [1e4, inf]\nbeta = [1.6]"


def snapshot(root: Path) -> dict:
    """Every file and directory under root -> its kind and content hash (directories: '/')."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for d in dirnames:
            out[os.path.relpath(os.path.join(dirpath, d), root)] = "/"
        for f in filenames:
            p = os.path.join(dirpath, f)
            out[os.path.relpath(p, root)] = hashlib.sha256(Path(p).read_bytes()).hexdigest()
    return out


def refused(argv, expected, cwd, watch):
    """Run the CLI; assert the refusal contract (module docstring); returns the stderr line."""
    before = snapshot(watch)
    r = subprocess.run(sweep_cmd(*argv), cwd=cwd, capture_output=True, text=True, timeout=120)
    lines = r.stderr.splitlines()
    assert r.returncode == 2, (argv, r.returncode, r.stderr)
    assert len(lines) == 1, (argv, r.stderr)
    assert lines[0].startswith("python -m sweep run: error: "), lines
    assert expected in lines[0], (expected, lines[0])
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert snapshot(watch) == before, argv
    return lines[0]


@pytest.fixture(scope="module")
def place(tmp_path_factory):
    """A directory with a study, a result of it, a result of another study and some traps."""
    d = tmp_path_factory.mktemp("badrun")
    study = write_study(d / "study.toml", axes="fd_star = [1e4, inf]\nbeta = [1.5]")
    other = write_study(d / "other.toml", axes=OTHER_AXES)
    assert cli.main(["run", str(study), "--out", str(d / "done.nc"), "--workers", "0", "--quiet"]) == 0
    assert cli.main(["run", str(other), "--out", str(d / "other.nc"), "--workers", "0", "--quiet"]) == 0
    (d / "plain.txt").write_text("not a directory\n")
    (d / "notes.nc").write_text("my notes, not netCDF\n")
    (d / "adir.nc").mkdir()
    (d / "not_toml.toml").write_text("[study\ntitle = \n")
    (d / "trap.nc.partial").write_text("a file where the checkpoint directory would go\n")
    return d


ROWS = [
    # (argv after `run`, expected text in the message)
    (["study.toml", "--out", "plain.txt/sub/x.nc", "--workers", "0"], "is a file, not a directory"),
    (["study.toml", "--out", "plain.txt/x.nc", "--workers", "0"], "is a file, not a directory"),
    (["study.toml", "--out", "result.txt", "--workers", "0"], "ending in .nc"),
    (["study.toml", "--out", "adir.nc", "--workers", "0"], "is a directory"),
    (["missing.toml", "--out", "x.nc", "--workers", "0"], "cannot read study file"),
    (["adir.nc", "--out", "x.nc", "--workers", "0"], "cannot read study file"),
    (["not_toml.toml", "--out", "x.nc", "--workers", "0"], "not valid TOML"),
    (["study.toml", "--out", "x.nc", "--workers", "-1"], "--workers must be a whole number >= 0"),
    (["study.toml", "--out", "x.nc", "--batch", "0"], "--batch must be a whole number in [1, 1024]"),
    (["study.toml", "--out", "x.nc", "--batch", "5000"], "--batch must be a whole number in [1, 1024]"),
    (["study.toml", "--out", "x.nc", "--resume", "--restart"], "--resume and --restart exclude each other"),
    (
        ["study.toml", "--out", "x.nc", "--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"],
        "--workers and --scheduler exclude each other",
    ),
    (["study.toml", "--out", "x.nc", "--scheduler", "localhost"], "is not a scheduler address"),
    (["study.toml", "--out", "x.nc", "--scheduler", "http://127.0.0.1:8786"], "is not a scheduler address"),
    (["study.toml", "--out", "x.nc", "--scheduler", "tcp://127.0.0.1:99999"], "is not a scheduler address"),
    (["study.toml", "--out", "done.nc", "--workers", "0"], "already holds the result of this study"),
    (["study.toml", "--out", "other.nc", "--workers", "0"], "holds the result of a different study"),
    (["study.toml", "--out", "other.nc", "--workers", "0", "--resume"], "holds the result of a different study"),
    (["study.toml", "--out", "notes.nc", "--workers", "0", "--restart"], "is not a netCDF file"),
    (["study.toml", "--out", "trap.nc", "--workers", "0"], "exists and is not a directory"),
]


@pytest.mark.parametrize("argv, expected", ROWS, ids=[" ".join(a) for a, _ in ROWS])
def test_refused_before_any_work(place, argv, expected):
    refused(["run", *argv], expected, cwd=place, watch=place)


def test_different_study_message_names_both(place):
    line = refused(["run", "study.toml", "--out", "other.nc", "--workers", "0"], "different study", place, place)
    from sweep.pipeline.study import load_study

    old, new = load_study(place / "other.toml"), load_study(place / "study.toml")
    assert old.hash in line and new.hash in line and "other.toml" in line and "--restart" in line


def test_read_only_filesystem(place):
    """sysfs refuses file creation even to root (EACCES): the check really tries, it does not read
    permission bits."""
    if not Path("/sys/kernel").is_dir():
        pytest.skip("no sysfs")
    refused(
        ["run", place / "study.toml", "--out", "/sys/kernel/x.nc", "--workers", "0"],
        "cannot write in /sys/kernel",
        cwd=place,
        watch=place,
    )


def test_immutable_directory(place):
    """A directory made immutable with chattr +i (which stops root) is refused up front."""
    d = place.parent / (place.name + "_immutable")
    d.mkdir()
    if shutil.which("chattr") is None or subprocess.run(["chattr", "+i", str(d)], capture_output=True).returncode:
        d.rmdir()
        pytest.skip("chattr +i is not available here")
    try:
        refused(
            ["run", place / "study.toml", "--out", d / "x.nc", "--workers", "0"],
            "cannot write in",
            cwd=place,
            watch=place,
        )
        assert list(d.iterdir()) == []
    finally:
        subprocess.run(["chattr", "-i", str(d)], check=True)
        d.rmdir()
