"""`gelsweep run`: executors agree, checkpoint survives SIGKILL, result format, plots."""

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
from support import (
    REPO,
    SCENE_SCALARS,
    comparable,
    dask_processes,
    fail_one_scene,
    free_port,
    open_result,
    sweep_cmd,
    sweep_run,
    wait_for_saved,
    write_study,
)

from sweep import meta
from sweep import scene as scene_mod
from sweep.cli import commands as cli
from sweep.pipeline.checkpoint import HEAD, LOG, Checkpoint, pack, partial_dir, peek, record_schema
from sweep.pipeline.execute import run_scenes
from sweep.pipeline.result import build_dataset, write_atomic
from sweep.pipeline.study import load_study
from sweep.plot import free_drying_limit

SLOW_AXES = "fd_star = [1e5, inf]\nbeta = [1.5, 1.6, 1.7, 1.85]"  # 8 scenes of ~0.05-0.5 s at 800 cells
SLOW_CELLS = 800  # the study outlasts the signal by seconds (at 96 cells all 8 scenes now take ~0.2 s)


def run(argv, capsys=None):
    rc = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err if capsys is not None else ""
    return rc, err


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("run")


@pytest.fixture(scope="module")
def small(work):
    """6-scene study and its in-process result."""
    study = write_study(work / "small.toml")
    out = work / "small_inproc.nc"
    assert cli.main(["run", str(study), "--out", str(out), "--workers", "0", "--quiet"]) == 0
    return study, open_result(out)


@pytest.fixture(scope="module")
def slow(work):
    """8 slower scenes (one per task) and their uninterrupted in-process result."""
    study = write_study(work / "slow.toml", axes=SLOW_AXES, batch=1, cells=SLOW_CELLS, rtol=1e-3)
    out = work / "slow_ref.nc"
    assert cli.main(["run", str(study), "--out", str(out), "--workers", "0", "--quiet"]) == 0
    return study, open_result(out)


@pytest.fixture(scope="module")
def external(work):
    """A real scheduler and two worker processes (no nanny, so a killed worker stays dead)."""
    with dask_processes(2, nanny=False, log_dir=work) as (address, workers):
        yield address, workers


def test_inprocess_equals_local_cluster(small, work):
    study, ref = small
    out = work / "small_cluster.nc"
    assert cli.main(["run", str(study), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    ds = open_result(out)
    assert "LocalCluster" in ds.attrs["executor"] and ref.attrs["executor"] == "in-process"
    assert (ds.status == 0).all()
    xr.testing.assert_identical(comparable(ds), comparable(ref))


def test_external_scheduler_same_numbers(small, work, external):
    study, ref = small
    address, _ = external
    out = work / "small_external.nc"
    rc = cli.main(["run", str(study), "--out", str(out), "--scheduler", address, "--quiet"])
    assert rc == 0
    ds = open_result(out)
    assert address in ds.attrs["executor"]
    xr.testing.assert_identical(comparable(ds), comparable(ref))


def test_worker_killed_mid_study_loses_nothing(slow, work, external):
    # Kills one of the module's external workers: keep this test after the others using it.
    study, ref = slow
    address, workers = external
    out = work / "slow_killed_worker.nc"
    with sweep_run(study, out, "--scheduler", address, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as p:
        n = wait_for_saved(out, 1, p)
        assert p.poll() is None and n < 8, "study finished before a worker could be killed"
        assert workers[0].poll() is None
        workers[0].send_signal(signal.SIGKILL)
        _, err = p.communicate(timeout=180)
    assert p.returncode == 0, err
    ds = open_result(out)
    assert (ds.status == 0).all()
    xr.testing.assert_identical(comparable(ds), comparable(ref))


def test_sigkill_then_resume_equals_uninterrupted(slow, work):
    study, ref = slow
    out = work / "slow_sigkill.nc"
    with sweep_run(study, out, "--workers", "0", group=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) as p:
        n = wait_for_saved(out, 2, p)
        assert p.poll() is None and n < 8, "study finished before it could be killed"
        os.killpg(p.pid, signal.SIGKILL)  # the whole process group, at an arbitrary moment
        p.wait(30)
    assert not out.exists()
    saved = peek(out)[1]
    assert saved >= 2
    r = subprocess.run(
        sweep_cmd("run", study, "--out", out, "--workers", "0", "--resume"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert r.returncode == 0, r.stderr
    line = next(x for x in r.stderr.splitlines() if x.startswith("reused"))
    k, m = int(line.split()[1]), int(line.split()[3])
    assert m == 8 and 0 < k < m and k >= saved
    assert not partial_dir(out).exists()
    xr.testing.assert_identical(comparable(open_result(out)), comparable(ref))


def test_sigint_stops_cleanly_and_keeps_work(slow, work):
    study, _ = slow
    out = work / "slow_sigint.nc"
    # the child gets the default SIGINT disposition: under a non-interactive `cmd &` (a CI runner,
    # nohup) SIGINT is inherited as ignored, and Python then installs no KeyboardInterrupt handler
    with sweep_run(
        study,
        out,
        "--workers",
        "0",
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    ) as p:
        n = wait_for_saved(out, 1, p)
        assert p.poll() is None and n < 8
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
    assert p.returncode == 130
    assert "Traceback" not in err and "--resume" in err
    assert not out.exists() and peek(out)[1] >= 1


def _one_scene_batch(i, record, keys=("max_s_theta",)):
    from sweep.pipeline.checkpoint import Schema

    return pack([i], [record], Schema([(k, "f8") for k in keys]))


def test_checkpoint_of_another_study_is_refused(work, capsys):
    """A checkpoint of another study is refused with or without --resume (naming its hash and
    suggesting --restart, never --resume, which could not use it); --restart discards it."""
    study = write_study(work / "guard.toml")
    out = work / "guard.nc"
    ck = Checkpoint(out, {"study_hash": "0123456789abcdef", "study_file": "old.toml"}, resume=False, restart=False)
    ck.append(_one_scene_batch(0, {"max_s_theta": 1.0}))
    ck.close()
    rc, err = run(["run", study, "--out", out, "--workers", "0", "--resume"], capsys)
    assert rc == 2 and "different study" in err and "0123456789abcdef" in err
    rc, err = run(["run", study, "--out", out, "--workers", "0"], capsys)
    assert rc == 2 and "different study" in err and "1 finished" in err and "--restart" in err
    assert "--resume" not in err
    assert not out.exists()
    rc, err = run(["run", study, "--out", out, "--workers", "0", "--restart", "--quiet"], capsys)
    assert rc == 0 and out.exists() and not partial_dir(out).exists()


def test_torn_last_record_is_dropped(work):
    """A record cut short by a SIGKILL in the middle of its write is dropped (and truncated away)
    on resume; the records before it come back bit for bit (0.1 + 0.2, inf)."""
    from sweep.pipeline.checkpoint import encode, saved_records

    study = load_study(write_study(work / "torn.toml"))
    out = work / "torn.nc"
    hdr = {"study_hash": study.hash}
    keys = ("max_s_theta", "t_crossover", "x")
    ck = Checkpoint(out, hdr, resume=False, restart=False, total=6)
    ck.append(_one_scene_batch(0, {"max_s_theta": 0.1 + 0.2, "t_crossover": None, "x": math.inf}, keys))
    ck.close()
    log = partial_dir(out) / LOG
    whole = log.stat().st_size
    with open(log, "ab") as f:
        f.write(encode(_one_scene_batch(1, {"max_s_theta": 2.0}))[: HEAD.size + 7])  # SIGKILL mid-write
    ck = Checkpoint(out, hdr, resume=True, restart=False, total=6)
    assert list(ck.done.nonzero()[0]) == [0] and ck.count == 1 and log.stat().st_size == whole
    back = saved_records(out)[0]
    assert back["max_s_theta"] == 0.1 + 0.2 and math.isnan(back["t_crossover"]) and math.isinf(back["x"])
    ck.append(_one_scene_batch(1, {"max_s_theta": 2.0}))
    ck.close()
    ck = Checkpoint(out, hdr, resume=True, restart=False, total=6)
    assert list(ck.done.nonzero()[0]) == [0, 1]
    ck.close()
    ck.remove()


def test_result_format_and_bit_exact_round_trip(work):
    study = load_study(write_study(work / "fmt.toml", tolerance_extra="", axes="fd_star = [1e4, inf]\nbeta = [1.5]"))
    ds = build_dataset(study, dict(enumerate(run_scenes(study.scenes))), {"command": "test", "executor": "test"})
    out = work / "fmt.nc"
    write_atomic(ds, out)
    back = xr.open_dataset(out, engine="netcdf4")  # plain xarray
    back.load()
    xr.testing.assert_identical(back, ds)  # every number and attribute, bit for bit
    assert list(back.max_s_theta.dims) == ["fd_star", "beta"]
    # free drying: a finite stand-in fd_star (plots, CF tools), flagged by free_drying
    assert list(back.free_drying.values) == [False, True]
    assert back.fd_star.values[-1] == back.attrs["free_drying_fd_star"] and np.isfinite(back.fd_star).all()
    for name, v in list(back.data_vars.items()) + list(back.coords.items()):
        assert "long_name" in v.attrs, name
        assert ("units" in v.attrs) == (v.dtype != object), name  # CF: no units on strings
    for name in (
        "max_s_theta",
        "t_max_s_theta",
        "r_max_s_theta",
        "t_crossover",
        "t99",
        "a_final",
        "status",
        "wall_s",
        "max_s_theta_pa",
        "t_crossover_s",
        "message",
    ):
        assert name in back, name
    assert back.max_s_theta_pa.attrs["units"] == "Pa" and back.t99_s.attrs["units"] == "s"
    assert "eq:sigprime" in back.max_s_theta.attrs["paper_equation"]
    # dimensional twins: stress scale kB T w/Omega_f, tau = eta a_d^2 Omega_p/(k0 kB T)
    s = 1.38e-23 * 295.0 * 1.28e-4 / 2.99e-29
    tau = 1e-3 * 0.76e-3**2 * (2.99e-29 / 1.28e-4) / (8.0e-20 * 1.38e-23 * 295.0)
    np.testing.assert_allclose(back.max_s_theta_pa, back.max_s_theta * s, rtol=1e-14)
    np.testing.assert_allclose(back.t99_s, back.t99 * tau, rtol=1e-14)
    assert np.isnan(back.t_crossover.isel(fd_star=back.free_drying)).all()  # free drying: never limited
    assert np.isfinite(back.t_crossover.sel(fd_star=1e4)).all()
    for key in (
        "title",
        "source",
        "history",
        "references",
        "study_file",
        "package_version",
        "git_commit",
        "numba_version",
        "method",
        "tolerance",
        "cells",
        "creation_time",
    ):
        assert key in back.attrs, key
    back.close()


def test_scene_failure_is_recorded_not_fatal(work, capsys, monkeypatch):
    fail_one_scene(monkeypatch)
    study = write_study(work / "flaky.toml")
    out = work / "flaky.nc"
    rc, err = run(["run", study, "--out", out, "--workers", "0", "--quiet"], capsys)
    assert rc == 3 and "1 failed" in err  # exit status 3: the result is written, a scene failed
    ds = open_result(out)
    bad = ds.sel(fd_star=1e5, beta=1.85)
    assert int(bad.status) == meta.STATUS_EXCEPTION and "synthetic failure" in str(bad.message.values)
    assert np.isnan(bad.max_s_theta)
    others = ds.status.where(~((ds.fd_star == 1e5) & (ds.beta == 1.85)), 0)
    assert (others == 0).all() and int((ds.status != 0).sum()) == 1


def test_map_equals_scene_json(small):
    _, ds = small
    r = subprocess.run(
        sweep_cmd(
            "scene",
            "--json",
            "--fd-star",
            "1e5",
            "--beta",
            "1.85",
            "--mu0",
            "0",
            "--mu",
            "-5e3",
            "--cells",
            "24",
            "--rtol",
            "1e-2",
        ),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    one = cli.from_jsonable(json.loads(r.stdout))
    point = ds.sel(fd_star=1e5, beta=1.85)
    compared = 0
    for name in SCENE_SCALARS:
        v = float(point[name])
        want = math.nan if one[name] is None else one[name]
        assert (v == want) or (math.isnan(v) and math.isnan(want)), (name, v, want)
        compared += 1
    assert int(point.steps) == one["steps"] and int(point.rhs_evals) == one["rhs_evals"]
    # the neighbouring point differs: the comparison is not vacuous
    assert float(ds.max_s_theta.sel(fd_star=1e5, beta=1.5)) != one["max_s_theta"]
    assert compared == 13


def test_plots(small, work, capsys):
    study, ds = small
    src = work / "small_inproc.nc"
    png = work / "map.png"
    rc, err = run(["plot", src, "--out", png], capsys)
    assert rc == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    curve = write_study(
        work / "curve.toml", kind="max_stress_curve", axes="fd_star = [1e4, 1e5, inf]", tolerance_extra="refine = true"
    )
    out = work / "curve.nc"
    assert cli.main(["run", str(curve), "--out", str(out), "--workers", "0", "--quiet"]) == 0
    cds = open_result(out)
    assert list(cds.cells.values) == [24, 48]
    free, label = free_drying_limit(cds.max_s_theta.isel(cells=-1))
    assert free == float(cds.max_s_theta.isel(fd_star=cds.free_drying).isel(cells=-1).squeeze()) and "inf" in label
    png2 = work / "curve.png"
    rc, err = run(["plot", out, "--out", png2], capsys)
    assert rc == 0, err
    assert png2.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rc, err = run(["plot", work / "missing.nc"], capsys)
    assert rc == 2 and "no such file" in err


def test_local_cluster_listens_on_localhost_only():
    psutil = pytest.importorskip("psutil")
    from sweep.pipeline.execute import Dask

    me = psutil.Process()
    before = {c.pid for c in me.children(recursive=True)}  # e.g. the module's external cluster
    d = Dask(workers=1)
    try:
        listening = []
        for proc in [me] + [c for c in me.children(recursive=True) if c.pid not in before]:
            try:
                conns = getattr(proc, "net_connections", proc.connections)(kind="inet")
            except (psutil.NoSuchProcess, psutil.AccessDenied):
                continue
            listening += [c.laddr for c in conns if c.status == psutil.CONN_LISTEN]
        assert len(listening) >= 3, listening  # scheduler, its HTTP endpoint, the worker
        assert all(a.ip == "127.0.0.1" for a in listening), listening
        assert 8787 not in {a.port for a in listening}
    finally:
        d.close()


def test_requested_times_become_a_time_dimension(work):
    path = write_study(work / "times.toml", axes="fd_star = [1e4, inf]", kind="grid")
    text = path.read_text().replace("mu = -5e3\n", "mu = -5e3\ntimes = [1e-5, 1e-4, 1e3]\n")
    text = text.replace("batch = 2\n", 'batch = 2\nobservables = ["max_s_theta", "a_at", "a_at_err"]\n')
    path.write_text(text)
    study = load_study(path)
    ds = build_dataset(study, dict(enumerate(run_scenes(study.scenes))), {})
    assert ds.a_at.dims == ("fd_star", "time") and list(ds.time.values) == [1e-5, 1e-4, 1e3]
    assert ds.a_at_m.attrs["units"] == "m" and "t99" not in ds
    direct = scene_mod.run_scene(study.scenes[0])
    assert list(ds.a_at.isel(fd_star=0).values) == direct["a_at"]
    # its error bound alongside, on the same time axis (issue #9)
    assert ds.a_at_err.dims == ("fd_star", "time") and ds.a_at_err_m.attrs["units"] == "m"
    # (one grid, cells = 24: a bound only after settling, at 1e3; NaN where a_at was integrated)
    written = ds.a_at_err.isel(fd_star=0).values
    assert np.isnan(written[:2]).all() and direct["a_at_err"][:2] == [None, None]
    assert written[2] == direct["a_at_err"][2] > 0.0
    assert ds.a_at.isel(fd_star=1, time=0) > ds.a_at.isel(fd_star=1, time=1)  # drying: a shrinks


def test_progress_line():
    import io

    from sweep.pipeline.execute import Progress

    buf = io.StringIO()
    p = Progress(10, done=2, stream=buf)
    p.update(3)
    p.update(5)
    lines = buf.getvalue().splitlines()
    assert lines[0].startswith("[") and "5/10 scenes" in lines[0] and "scenes/s" in lines[0] and "left" in lines[0]
    assert "10/10 scenes" in lines[-1]


def test_paper_grid_comparison_curve(work, capsys):
    """The paper's Eulerian grid as a study axis (grid = "paper"), overlaid on a converged curve.

    On that grid the free-drying flux at t = 0+ is finite, ~396 N: an F_d* above it never binds,
    so the maximum jumps to the free-drying plateau, and where it does so moves with N."""
    paper = write_study(
        work / "paper.toml",
        kind="max_stress_curve",
        cells=None,
        rtol=1e-3,
        axes="fd_star = [1e4, 2.5e4, inf]\ncells = [20, 40]",
        tolerance_extra='grid = "paper"',
    )
    pout = work / "paper.nc"
    assert cli.main(["run", str(paper), "--out", str(pout), "--workers", "0", "--quiet"]) == 0
    pds = open_result(pout)
    assert set(pds.grid_used.values.ravel()) == {"paper"}
    free = float(pds.max_s_theta.isel(fd_star=pds.free_drying).sel(cells=40).squeeze())
    assert free == pytest.approx(28.7407, abs=1e-4)
    # 1e4 lies above the 20-cell grid's F_d(0+) ~ 8e3 (never limited: the plateau) but below the
    # 40-cell grid's ~1.6e4 (limited: far below the plateau)
    assert float(pds.max_s_theta.sel(fd_star=1e4, cells=20)) == pytest.approx(free, rel=1e-9)
    assert float(pds.max_s_theta.sel(fd_star=1e4, cells=40)) < 0.9 * free
    conv = write_study(
        work / "conv.toml", kind="max_stress_curve", axes="fd_star = [1e4, 2.5e4, inf]", cells=None, rtol=1e-2
    )
    cout = work / "conv.nc"
    assert cli.main(["run", str(conv), "--out", str(cout), "--workers", "0", "--quiet"]) == 0
    png = work / "compare.png"
    rc, err = run(["plot", cout, "--compare", pout, "--out", png], capsys)
    assert rc == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rc, err = run(["plot", cout, "--compare", work / "nope.nc"], capsys)
    assert rc == 2 and "no such file" in err


# --- issue #9: run_study, exit statuses, existing results, scheduler failures, batch, progress


def test_run_study_api_same_numbers_as_the_cli(small, work):
    """sweep.run_study is the CLI's code path: in-process and on a LocalCluster it returns (and
    writes) the dataset the CLI wrote, number for number."""
    from sweep import run_study

    study, ref = small
    mem = run_study(study, workers=0, progress=False)  # out=None: nothing written
    xr.testing.assert_identical(comparable(mem), comparable(ref))
    out = work / "api_cluster.nc"
    ds = run_study(str(study), out, workers=2, progress=False)
    assert "LocalCluster" in ds.attrs["executor"] and "sweep.run_study(" in ds.attrs["history"]
    xr.testing.assert_identical(comparable(ds), comparable(ref))
    xr.testing.assert_identical(comparable(open_result(out)), comparable(ref))
    assert not partial_dir(out).exists()


def test_run_study_api_refuses_bad_input(small, work):
    from sweep import run_study
    from sweep.pipeline.runner import RunError

    study, _ = small
    for kw, text in (
        ({"out": work / "x.txt"}, "ending in .nc"),
        ({"workers": -1}, "--workers"),
        ({"batch": 0}, "--batch"),
        ({"resume": True}, "need an output file"),
        ({"scheduler": "nohost"}, "not a scheduler address"),
    ):
        with pytest.raises(RunError, match=text):
            run_study(study, **{"workers": 0, **kw})
    assert not (work / "x.txt").exists()


def test_failed_scene_exits_3_and_the_result_is_written(work):
    """Exit status 3 when a scene fails; the result is still written with status and message per
    scene.  The failure is a real one: at F_d* = 1e-6 drying takes ~1e6 x longer than at 1, and
    the scene does not settle before t_max = 1e6 (status "t_max")."""
    study = write_study(work / "fails.toml", axes="fd_star = [1e-6, inf]\nbeta = [1.5]")
    out = work / "fails.nc"
    r = subprocess.run(
        sweep_cmd("run", study, "--out", out, "--workers", "0", "--quiet"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 3, r.stderr
    assert "1 failed" in r.stderr and "Traceback" not in r.stderr
    ds = open_result(out)
    bad, good = ds.sel(fd_star=1e-6, beta=1.5), ds.isel(fd_star=ds.free_drying.values).sel(beta=1.5).squeeze()
    assert int(bad.status) != 0 and "t_max" in str(bad.message.values) and int(good.status) == 0
    assert int(ds.attrs["failed_scenes"]) == 1 and not partial_dir(out).exists()
    # reusing that result with --resume reports the same state: exit 3, nothing recomputed
    r = subprocess.run(
        sweep_cmd("run", study, "--out", out, "--workers", "0", "--resume"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 3 and "reused 2 of 2 scenes" in r.stderr and "1 of 2 scenes failed" in r.stderr


def test_resume_reuses_a_complete_result_of_the_same_study(small, work, capsys):
    study, _ = small
    out = work / "reuse.nc"
    out.write_bytes((work / "small_inproc.nc").read_bytes())
    before = out.read_bytes()
    rc, err = run(["run", study, "--out", out, "--workers", "0", "--resume"], capsys)
    assert rc == 0 and "reused 6 of 6 scenes" in err and "wrote" not in err
    assert out.read_bytes() == before and not partial_dir(out).exists()
    rc, err = run(["run", study, "--out", out, "--workers", "0"], capsys)  # plain run: refused
    assert rc == 2 and "already holds the result of this study" in err and "--resume" in err
    assert out.read_bytes() == before
    rc, err = run(["run", study, "--out", out, "--workers", "0", "--restart", "--quiet"], capsys)
    assert rc == 0 and "wrote" in err and out.read_bytes() != before  # recomputed


def test_restart_overwrites_a_result_of_another_study(small, work, capsys):
    study, _ = small
    other = write_study(work / "other.toml", axes="fd_star = [1e4, inf]\nbeta = [1.6]")
    out = work / "replace.nc"
    assert run(["run", other, "--out", out, "--workers", "0", "--quiet"], capsys)[0] == 0
    rc, err = run(["run", study, "--out", out, "--workers", "0", "--resume"], capsys)
    assert rc == 2 and "different study" in err and load_study(other).hash in err
    rc, _ = run(["run", study, "--out", out, "--workers", "0", "--restart", "--quiet"], capsys)
    assert rc == 0 and open_result(out).attrs["study_hash"] == load_study(study).hash


def test_resume_continues_the_checkpoint_of_a_restarted_run(small, work, capsys):
    """A result and a checkpoint of the same study: the checkpoint is a newer run (an interrupted
    --restart), so --resume continues it instead of reusing the old result."""
    study, _ = small
    out = work / "rerun.nc"
    out.write_bytes((work / "small_inproc.nc").read_bytes())
    st = load_study(study)
    ck = Checkpoint(
        out, {"study_hash": st.hash, "study_file": str(study)}, resume=False, restart=True, total=len(st.scenes)
    )
    ck.append(pack([0], run_scenes([st.scenes[0]]), record_schema(st)))
    ck.close()
    rc, err = run(["run", study, "--out", out, "--workers", "0", "--resume", "--quiet"], capsys)
    assert rc == 0 and "reused 1 of 6 scenes" in err and "wrote" in err
    assert not partial_dir(out).exists()


def test_an_empty_checkpoint_does_not_block_the_next_run(small, work, capsys):
    """A checkpoint without a finished scene (a run killed before its first result) holds nothing
    to lose: the next plain run goes ahead."""
    study, _ = small
    out = work / "empty_ck.nc"
    Checkpoint(out, {"study_hash": "0123456789abcdef", "study_file": "old.toml"}, resume=False, restart=False).close()
    assert (partial_dir(out) / "study.json").exists()
    rc, err = run(["run", study, "--out", out, "--workers", "0", "--quiet"], capsys)
    assert rc == 0, err
    assert out.exists() and not partial_dir(out).exists()


def test_unreachable_scheduler_one_line_fast_nothing_left(small, work):
    study, _ = small
    out = work / "nosched.nc"
    address = f"tcp://127.0.0.1:{free_port()}"  # nobody listens there
    t0 = time.monotonic()
    r = subprocess.run(
        sweep_cmd("run", study, "--out", out, "--scheduler", address),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    dt = time.monotonic() - t0
    assert r.returncode == 2, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and address in lines[0] and "cannot connect" in lines[0], r.stderr
    assert dt < 12, dt  # 5 s connection timeout + start-up (it was 16 s + start-up)
    assert not out.exists() and not partial_dir(out).exists()
    r = subprocess.run(
        sweep_cmd("run", study, "--out", out, "--workers", "0", "--quiet"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr  # the next run is not blocked


def test_batch_is_chosen_so_every_worker_gets_work(work):
    """Default batch 16 and a 2-scene study on 2 workers: one scene per task, both workers busy
    (seen in the scheduler's task stream).  An explicit --batch is kept; big studies keep theirs."""
    from distributed import get_task_stream

    from sweep.pipeline.execute import Dask, choose_batch, fan_out_study

    assert choose_batch(2, 2, 16) == 1
    assert choose_batch(100, 2, 16) == 13 and choose_batch(10500, 2, 16) == 16
    assert choose_batch(2, 2, 16, explicit=16) == 16 and choose_batch(5, 1, 16) == 16
    study = load_study(write_study(work / "two.toml", axes="fd_star = [1e4, inf]\nbeta = [1.5]", batch=16))
    d = Dask(workers=2)
    try:
        nb = choose_batch(len(study.scenes), d.nthreads, study.batch)
        got = []
        with get_task_stream(client=d.client) as ts:
            lost = fan_out_study(study.scenes, [0, 1], nb, d, record_schema(study), got.append)
        assert not lost and sorted(int(i) for b in got for i in b.idx) == [0, 1]
        assert len({t["worker"] for t in ts.data}) == 2, ts.data
    finally:
        d.close()


def test_progress_shows_from_the_start(work):
    """`0/M` is on stderr before the first scene has finished (here a ~2 s scene, in-process)."""
    study = write_study(work / "prog.toml", axes="fd_star = [inf]\nbeta = [1.5, 1.6]", batch=1, cells=3200, rtol=1e-3)
    out = work / "prog.nc"
    with sweep_run(study, out, "--workers", "0", stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) as p:
        seen = []
        for line in p.stderr:
            seen.append(line)
            if "0/2 scenes" in line:
                saved = peek(out)[1]
                break
        assert saved == 0, seen
        assert seen[0].startswith("test study: 2 scenes to run") and "1 per task" in seen[0]
        assert p.wait(120) == 0


def test_compile_notice(monkeypatch, work, capsys):
    """The notice comes before the progress line when the kernels must compile; whether they must
    is read from numba's cache index (true for an empty cache directory, false once warm)."""
    from sweep.pipeline import execute
    from sweep.scene import Scene

    execute.warm([Scene()])
    assert not execute.kernels_need_compiling([Scene(fd_star=1e4)])
    code = (
        "from sweep.pipeline.execute import kernels_need_compiling as k; "
        "from sweep.scene import Scene; print(k([Scene()]))"
    )
    r = subprocess.run(
        [sys.executable, "-c", code],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ, GELSWEEP_CACHE_DIR=str(work / "empty-cache")),
    )
    assert r.stdout.strip() == "True", r.stderr
    monkeypatch.setattr(execute, "kernels_need_compiling", lambda scenes: True)
    rc, err = run(["run", write_study(work / "notice.toml"), "--out", work / "notice.nc", "--workers", "0"], capsys)
    assert rc == 0
    lines = err.splitlines()
    k = lines.index("compiling kernels (first run only, ~20 s)")
    assert "0/6 scenes" in lines[k + 1]


def test_interrupt_in_a_critical_section_waits_for_its_end():
    """SIGINT inside a critical section (checkpoint append, result write) is raised when the section
    ends; a second one inside the same section is raised at once."""
    from sweep.pipeline.runner import _Signals

    done = []
    with _Signals() as sig:
        with pytest.raises(KeyboardInterrupt):
            with sig.critical():
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.05)
                done.append("first")
        with pytest.raises(KeyboardInterrupt):
            with sig.critical():
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.05)
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.05)
                done.append("second")
    assert done == ["first"]


def test_interrupt_during_the_final_write_keeps_a_complete_result(small, work, monkeypatch):
    """Ctrl-C while the result is being written: the write and the removal of the checkpoint
    finish (result complete, no checkpoint beside it) and the count says M of M."""
    from sweep import run_study
    from sweep.pipeline import result as result_mod
    from sweep.pipeline.runner import Interrupted

    study, ref = small
    out = work / "late_interrupt.nc"
    real = result_mod.write_atomic

    def interrupted_write(ds, path):
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        real(ds, path)

    monkeypatch.setattr(result_mod, "write_atomic", interrupted_write)
    with pytest.raises(Interrupted) as e:
        run_study(study, out, workers=0, progress=False)
    assert (e.value.saved, e.value.total) == (6, 6) and str(e.value).startswith("interrupted: 6 of 6 scenes saved")
    assert not partial_dir(out).exists()
    xr.testing.assert_identical(comparable(open_result(out)), comparable(ref))


GUARD_SCRIPT = """\
import sweep

with open({marker!r}, "a") as f:
    f.write("ran\\n")  # the script's top level: once, not again in each worker process
{body}
"""
GUARD_CALL = """\
ds = sweep.run_study({study!r}, workers=2, progress=False)
print("scenes", int(ds.attrs["scenes"]), "failed", int(ds.attrs["failed_scenes"]), "on", ds.attrs["executor"])
"""


@pytest.mark.parametrize("guard", [False, True], ids=["no main guard", "main guard"])
def test_run_study_from_a_script_with_and_without_the_main_guard(work, guard):
    """`python script.py` calling run_study on a LocalCluster of 2 worker processes, at the script's
    top level or under `if __name__ == "__main__":`: both run on the workers and print the result;
    no traceback, and the workers never run the script (multiprocessing's spawn would)."""
    study = write_study(work / f"guard_{guard}.toml", axes="fd_star = [1e4, inf]\nbeta = [1.5]", kind="grid")
    marker = work / f"guard_{guard}.ran"
    call = GUARD_CALL.format(study=str(study))
    body = 'if __name__ == "__main__":\n' + "".join("    " + ln + "\n" for ln in call.splitlines()) if guard else call
    script = work / f"script_{guard}.py"
    script.write_text(GUARD_SCRIPT.format(marker=str(marker), body=body))
    r = subprocess.run([sys.executable, str(script)], cwd=work, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr and "Nanny failed" not in r.stderr, r.stderr
    assert r.stdout.strip() == "scenes 2 failed 0 on dask LocalCluster (2 worker processes)", r.stdout + r.stderr
    assert marker.read_text() == "ran\n"
