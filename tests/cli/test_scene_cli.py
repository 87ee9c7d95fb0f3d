"""`gelsweep scene`: argument parsing, errors, JSON output."""

import json
import math
import subprocess
from pathlib import Path

import pytest
from support import REPO, sweep_cmd

from sweep import scene as scene_mod
from sweep.cli import commands as cli

FAST = ["--fd-star", "1e4", "--cells", "24", "--rtol", "1e-2"]


def run_main(capsys, argv):
    rc = cli.main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def strict_json(text):
    def bad(c):
        raise AssertionError(f"non-standard JSON constant {c}")

    return json.loads(text, parse_constant=bad)


def test_join_negative_values():
    assert cli.join_negative_values(["scene", "--mu", "-5e3", "--mu0=-1", "--beta", "1.5"]) == [
        "scene",
        "--mu=-5e3",
        "--mu0=-1",
        "--beta",
        "1.5",
    ]
    # a following option is not swallowed
    assert cli.join_negative_values(["scene", "--json", "--mu", "--json"]) == ["scene", "--json", "--mu", "--json"]


@pytest.mark.parametrize("form", [["--mu", "-4.3e3", "--mu0", "-0"], ["--mu=-4.3e3", "--mu0=-0"]])
def test_negative_numbers_both_forms(capsys, form):
    rc, out, err = run_main(capsys, ["scene", *form, *FAST, "--json"])
    assert rc == 0, err
    r = strict_json(out)
    # paper anchor: mu* = -4.3e3 gives a_eq = 1.078 (the default -5e3 gives 1.067)
    assert r["a_eq"] == pytest.approx(1.078, abs=1e-3)
    assert r["a_eq"] != pytest.approx(1.067, abs=1e-3)


def test_both_forms_give_identical_output(capsys):
    outs = []
    for form in (["--mu", "-4.3e3"], ["--mu=-4.3e3"]):
        rc, out, _ = run_main(capsys, ["scene", *form, *FAST, "--json"])
        assert rc == 0
        r = strict_json(out)
        r.pop("wall_s")
        r.pop("startup_s")
        outs.append(r)
    assert outs[0] == outs[1]


def test_json_encodes_none_and_inf(capsys):
    rc, out, _ = run_main(capsys, ["scene", "--fd-star", "inf", "--cells", "24", "--rtol", "1e-2", "--json"])
    assert rc == 0
    r = strict_json(out)
    direct = scene_mod.run_scene(scene_mod.Scene(fd_star=math.inf, cells=24, rtol=1e-2))
    assert set(r) == set(direct) | {"startup_s"}  # the CLI adds its start-up time
    assert r["t_crossover"] is None  # free drying is never evaporation-limited
    assert r["max_s_theta"] == direct["max_s_theta"]  # full precision, bit for bit
    assert cli.jsonable({"x": math.inf, "y": -math.inf, "z": math.nan, "n": None}) == {
        "x": "inf",
        "y": "-inf",
        "z": "nan",
        "n": None,
    }
    assert math.isinf(cli.from_jsonable("inf")) and cli.from_jsonable("-inf") < 0


def test_table_output(capsys):
    rc, out, _ = run_main(capsys, ["scene", *FAST])
    assert rc == 0
    assert "max_s_theta" in out and "t_crossover" in out
    with pytest.raises(json.JSONDecodeError):
        json.loads(out)


@pytest.mark.parametrize(
    "argv, names",
    [
        (["--beta", "abc"], ["--beta", "[0, 4]"]),
        (["--beta", "nan"], ["--beta", "NaN", "[0, 4]"]),
        (["--beta", "7"], ["beta", "[0, 4]"]),
        (["--mu", "5"], ["mu", "[-1e6, 0]"]),
        (["--mu", "-5e3", "--mu0", "-5e3"], ["mu", "differ"]),
        (["--fd-star", "-1"], ["fd_star", "(0, inf]"]),
        (["--fd-star=0"], ["fd_star", "(0, inf]"]),
        (["--chi", "0.9"], ["chi", "critical"]),
        (["--omega-ratio", "0"], ["omega_ratio", "(1e-7, 0.1]"]),
        (["--cells", "3.5"], ["--cells", "whole"]),
        (["--cells", "4"], ["cells", "[8, 20000]"]),
        (["--rtol", "1"], ["rtol", "[1e-10, 0.1]"]),
        (["--times", "1,x"], ["--times", "not a number"]),
        (["--times=-1"], ["times", ">= 0"]),
        (["--trace-rows", "0", "--trace", "never.csv"], ["--trace-rows", "[1, 2000001]"]),
        (["--trace", "no/such/dir/t.csv"], ["--trace", "does not exist"]),
        (["--method", "euler"], ["method", "rosenbrock"]),
        (["--grid", "hex"], ["grid", "uniform"]),
    ],
)
def test_bad_input_exit_2_before_any_work(capsys, monkeypatch, argv, names):
    def must_not_run(scene):
        raise AssertionError("run_scene called despite bad input")

    monkeypatch.setattr(scene_mod, "run_scene", must_not_run)
    rc, out, err = run_main(capsys, ["scene", *argv])
    assert rc == 2
    assert out == ""
    for n in names:
        assert n in err, (n, err)
    assert "Traceback" not in err


def test_bad_input_subprocess_has_no_traceback():
    p = subprocess.run(sweep_cmd("scene", "--mu", "-abc"), capture_output=True, text=True, cwd=REPO, timeout=120)
    assert p.returncode == 2
    assert "--mu" in p.stderr and "[-1e6, 0]" in p.stderr
    assert "Traceback" not in p.stderr
    p = subprocess.run(sweep_cmd("scene", "--no-such-option"), capture_output=True, text=True, cwd=REPO, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr


def test_trace_csv_is_the_time_series_of_the_scene(capsys, tmp_path):
    import numpy as np

    path = tmp_path / "trace.csv"
    rc, out, err = run_main(capsys, ["scene", "--fd-star", "1e3", "--cells", "24", "--trace", str(path), "--json"])
    assert rc == 0, err
    r = strict_json(out)
    tr = np.loadtxt(path, delimiter=",", skiprows=1)
    assert path.read_text().splitlines()[0] == cli.TRACE_HEADER
    t, a, fd, phi_s, smax, mu_s, capped = tr.T
    assert len(tr) == r["steps"] + 1 and t[0] == 0.0 and np.all(np.diff(t) > 0)
    assert a[0] == pytest.approx(r["a0"]) and a[-1] == pytest.approx(r["a_final"])
    assert np.all(np.diff(a) < 0)  # drying: the radius only shrinks
    assert np.all((phi_s > 0) & (phi_s < 1))
    lim = capped > 0.5
    assert lim[0] and not lim[-1]  # limited first, free at the end
    assert np.allclose(fd[lim], 1e3, rtol=1e-9)  # the plateau of the flux at F_d*
    assert t[lim][-1] <= r["t_crossover"] <= t[~lim][0]
    assert smax.max() <= r["max_s_theta"] * (1 + 1e-12)  # the overall max includes between-step samples


# --- exit status, trace writing, what the CLI says before a long solve, timing (issue #9) ---


def test_a_scene_whose_status_is_not_ok_exits_3_and_still_prints_its_result(capsys, monkeypatch):
    """Exit status 3: the work ran, the scene failed (here: a real solve out of step budget, a
    policy of 20 steps handed to the CLI's run_scene)."""
    from dataclasses import replace

    from solver.policy import DEFAULT_POLICY

    real = scene_mod.run_scene
    budget = replace(DEFAULT_POLICY, max_steps=20)
    monkeypatch.setattr(scene_mod, "run_scene", lambda scene, trace_rows=0: real(scene, trace_rows, policy=budget))
    rc, out, err = run_main(capsys, ["scene", *FAST, "--json"])
    r = strict_json(out)
    assert r["status"] == "max_steps" and r["status_code"] != 0
    assert rc == 3
    monkeypatch.undo()
    rc, out, _ = run_main(capsys, ["scene", *FAST, "--json"])
    assert rc == 0 and strict_json(out)["status"] == "ok"


def test_a_failed_trace_write_leaves_no_partial_file_and_keeps_the_old_one(capsys, monkeypatch, tmp_path):
    import numpy as np

    old = tmp_path / "t.csv"
    old.write_text("old\n")

    def full_disk(path, *a, **k):
        Path(path).write_text("partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savetxt", full_disk)
    rc, out, err = run_main(capsys, ["scene", *FAST, "--trace", str(old), "--json"])
    assert rc == 1  # not bad input: the path was fine before the solve
    assert strict_json(out)["status"] == "ok"  # the result is printed before the trace is written
    lines = err.splitlines()  # (a fixed grid also warns that rtol is not checked: the result's own warning)
    assert lines[-1] == f"gelsweep scene: error: cannot write the trace {old}: No space left on device"
    assert all(ln.startswith("warning: rtol = ") for ln in lines[:-1])
    assert old.read_text() == "old\n" and sorted(p.name for p in tmp_path.iterdir()) == ["t.csv"]


def _first_stderr_line(argv, env=None, timeout=60.0):
    """Start the CLI, return (its first stderr line, seconds until it came, stdout so far); the
    process is killed (by its pid) once the line is there."""
    import os
    import time

    p = subprocess.Popen(
        sweep_cmd(*argv),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
        env=dict(os.environ, **(env or {})),
    )
    t0 = time.monotonic()
    try:
        line = p.stderr.readline()
        dt = time.monotonic() - t0
    finally:
        p.kill()
        out, _ = p.communicate(timeout=timeout)
    return line.rstrip("\n"), dt, out


def test_a_cold_cache_is_announced_before_compiling(tmp_path):
    """With an empty numba cache the first stderr line, within seconds of the start and before any
    output, says the kernels are being compiled (first run only, with the expected time)."""
    line, dt, out = _first_stderr_line(["scene", *FAST], env={"GELSWEEP_CACHE_DIR": str(tmp_path / "cache")})
    assert line.startswith("gelsweep scene: compiling kernels (first run only: the solver, ~20 s")
    assert dt < 15.0, dt  # 1.2-1.4 s measured (validation compiles the small equilibrium kernels)
    assert out == ""


def test_a_warm_cache_says_nothing_and_a_small_scene_gets_no_warning():
    scene_mod.run_scene(scene_mod.Scene(fd_star=1e4, cells=24, rtol=1e-2))  # fills the cache (if cold)
    p = subprocess.run(sweep_cmd("scene", *FAST), capture_output=True, text=True, cwd=REPO, timeout=120)
    # nothing but the result's own tolerance warning (a fixed grid: rtol not checked); no compile line
    assert p.returncode == 0
    assert all(ln.startswith("warning: rtol = ") and "is not checked" in ln for ln in p.stderr.splitlines())
    assert cli.cold_solver(scene_mod.Scene(fd_star=1e4, cells=24, rtol=1e-2)) is None


def test_very_large_work_is_warned_about_before_the_solve():
    line, dt, out = _first_stderr_line(["scene", "--cells", "20000", "--rtol", "1e-10"])
    assert line.startswith("gelsweep scene: warning: this scene may take ")
    assert "20000 cells, rtol 1e-10, method rosenbrock" in line and "estimated" in line
    assert dt < 15.0 and out == ""


def test_the_work_estimate_is_the_measured_wall_within_3x():
    """The estimate behind the warning, against a measured solve (free drying, 400 cells, rtol
    1e-6: ~0.8 s here); and a default scene is far below the warning threshold.  The solve is
    measured in this process's CPU time: the estimate is of one core's work, and wall time on a
    shared machine also counts the other processes (measured 3.4 s wall against 0.9 s estimated
    with four test runs on the two cores)."""
    import time

    s = scene_mod.Scene(cells=400, rtol=1e-6)
    scene_mod.run_scene(s.replace(cells=24))
    t0 = time.process_time()
    scene_mod.run_scene(s)
    work = time.process_time() - t0
    est, what = cli.estimated_seconds(s)
    assert 1 / 3 <= est / work <= 3, (est, work)
    assert what == "400 cells, rtol 1e-6, method rosenbrock"
    assert cli.estimated_seconds(scene_mod.Scene(fd_star=1e4))[0] < cli.WARN_SECONDS / 100
    assert cli.estimated_seconds(scene_mod.Scene(cells=20000, rtol=1e-10))[0] > 1800  # ran > 250 s here


def test_one_shot_wall_s_is_the_steady_state_solve_and_startup_s_the_rest():
    """`scene --json` in a fresh process: wall_s is the solve as in a warm process (not the first
    call's cache loading, 24-34 ms against 2.2 ms at F_d* = 1e3); startup_s is the rest of the
    process's time before it."""
    import time

    s = scene_mod.Scene(fd_star=1e3)
    scene_mod.run_scene(s)
    steady = min(scene_mod.run_scene(s)["wall_s"] for _ in range(3))
    t0 = time.monotonic()
    p = subprocess.run(
        sweep_cmd("scene", "--fd-star", "1e3", "--json"), capture_output=True, text=True, cwd=REPO, timeout=120
    )
    elapsed = time.monotonic() - t0
    assert p.returncode == 0, p.stderr
    r = strict_json(p.stdout)
    assert r["wall_s"] <= 3 * steady + 3e-3, (r["wall_s"], steady)
    assert 0.5 * elapsed < r["startup_s"] < elapsed, (r["startup_s"], elapsed)


def test_an_unwritable_trace_directory_is_refused_before_any_work(capsys, monkeypatch, tmp_path):
    """os.access says no (the tests run as root, where a chmod would not stop a write)."""
    import os

    def must_not_run(*a, **k):
        raise AssertionError("solved despite an unwritable trace directory")

    monkeypatch.setattr(scene_mod, "run_scene", must_not_run)
    monkeypatch.setattr(os, "access", lambda path, mode: Path(path) != tmp_path)
    rc, out, err = run_main(capsys, ["scene", *FAST, "--trace", str(tmp_path / "t.csv")])
    assert rc == 2 and out == ""
    assert err.splitlines() == [
        f"gelsweep scene: error: --trace {tmp_path / 't.csv'}: directory "
        f"'{tmp_path}' is not writable; allowed: a file path in an existing, writable directory"
    ]
    assert list(tmp_path.iterdir()) == []


def test_abbreviated_option_takes_a_negative_value_as_the_full_name_does():
    """argparse accepts unambiguous abbreviations (--fd for --fd-star); a negative value after
    one is joined as after the full name, so it reaches the same range check, not "expected
    one argument"."""
    assert cli.join_negative_values(["scene", "--fd", "-1e4", "--mu", "-1"]) == ["scene", "--fd=-1e4", "--mu=-1"]
    p = subprocess.run(sweep_cmd("scene", "--fd", "-1e4"), capture_output=True, text=True, cwd=REPO, timeout=120)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "fd_star = -10000 is at or below 0" in p.stderr, p.stderr


def test_a_reader_that_closes_the_pipe_gets_no_traceback():
    """`gelsweep scene --json | true`: the reader is gone before the result is written;
    the command ends without a traceback, with the status of a process ended by SIGPIPE (141)."""
    p = subprocess.Popen(
        sweep_cmd("scene", "--json", "--rtol", "1e-2", "--cells", "16"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        cwd=REPO,
    )
    p.stdout.close()  # the reader leaves before anything is written
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == 141
    assert "Traceback" not in err and "BrokenPipe" not in err, err
