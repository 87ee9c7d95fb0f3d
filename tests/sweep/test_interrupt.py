"""Ctrl-C on `python -m sweep run` with real LocalCluster worker processes.

A terminal sends SIGINT to its whole foreground process group: the client and its workers.
Specified: stderr holds one clean line `interrupted: K of M scenes saved; rerun with --resume`
and otherwise only the run's own header and progress lines (no traceback, no worker noise);
K is the number of scenes in the checkpoint on disk; the process exits with status 130 within
a few seconds (measured ~2 s here) and leaves no worker process behind; the checkpoint is
consistent (no result file, or a complete one and no checkpoint); `--resume` then reuses
exactly those K scenes, bit for bit.
"""

import os
import re
import signal
import subprocess
import time

import numpy as np
import pytest
from support import REPO, open_result, sweep_cmd, wait_for_saved, write_study

from sweep.pipeline.checkpoint import partial_dir, saved_records

# 6 free-drying scenes of ~2.3 s each at 3200 cells (one per task, 3 rounds on 2 workers): two
# busy workers when the signal comes, after the first scene, with >= 2 rounds of margin (with 4
# scenes a loaded machine once let the whole study finish before the signal)
AXES = "fd_star = [inf]\nbeta = [1.5, 1.6, 1.7, 1.75, 1.8, 1.85]"
M = 6
EXIT_WITHIN = 6.0  # s from the signal to the exit of the client (measured 1.7-2.3 s, loaded machine)
LINE = re.compile(r"interrupted: (\d+) of (\d+) scenes saved; rerun with --resume")
OWN = re.compile(r"(test study: \d+ scenes to run .*|\[[#.]+\] \d+/\d+ scenes .*)")


def start(study, out):
    # A session of its own, as a shell job is a process group of its own; SIGINT at its default
    # disposition, as an interactive shell leaves it (under `cmd &` in CI it is inherited ignored).
    return subprocess.Popen(
        sweep_cmd("run", study, "--out", out),
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def descendants(pid):
    psutil = pytest.importorskip("psutil")
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def interrupt(p, ready):
    """Wait for ready(), then SIGINT to the process group, like Ctrl-C; returns (stderr, seconds, workers)."""
    try:
        ready()
        assert p.poll() is None, "the run ended before it could be interrupted"
        workers = descendants(p.pid)
        t0 = time.monotonic()
        os.killpg(p.pid, signal.SIGINT)
        _, err = p.communicate(timeout=60)
        return err, time.monotonic() - t0, workers
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def check_clean(err):
    lines = err.splitlines()
    assert "Traceback" not in err and "KeyboardInterrupt" not in err and "distributed." not in err, err
    hits = [ln for ln in lines if LINE.fullmatch(ln)]
    assert len(hits) == 1, err
    assert all(OWN.fullmatch(ln) or LINE.fullmatch(ln) for ln in lines), err  # nothing else at all
    k, m = map(int, LINE.fullmatch(hits[0]).groups())
    return k, m


def gone(procs, timeout=5.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if not any(w.is_running() and w.status() != "zombie" for w in procs):
            return True
        time.sleep(0.05)
    return False


def test_ctrl_c_mid_study_then_resume(tmp_path):
    study = write_study(tmp_path / "slow.toml", axes=AXES, batch=1, cells=3200, rtol=1e-3)
    out = tmp_path / "slow.nc"
    p = start(study, out)
    err, dt, workers = interrupt(p, lambda: wait_for_saved(out, 1, p, timeout=120))
    assert p.returncode == 130, err
    k, m = check_clean(err)
    on_disk = saved_records(out)
    assert m == M and k == len(on_disk) and 1 <= k < M, (k, len(on_disk), err)
    assert dt < EXIT_WITHIN, dt
    assert len(workers) >= 2 and gone(workers), [w.pid for w in workers]
    assert not out.exists()

    r = subprocess.run(
        sweep_cmd("run", study, "--out", out, "--resume", "--quiet"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert f"reused {k} of {M} scenes" in r.stderr
    assert not partial_dir(out).exists()
    ds = open_result(out)
    assert (ds.status == 0).all()
    flat = ds.max_s_theta.values.reshape(-1)
    for i, rec in on_disk.items():
        assert flat[i] == rec["max_s_theta"]  # the saved scenes, bit for bit
    assert np.isfinite(flat).all()


def test_ctrl_c_while_the_cluster_starts_leaves_nothing(tmp_path):
    """Interrupted as soon as the worker processes exist, while the LocalCluster is starting (it
    used to end in an atexit AssertionError and a 10 s wait): the start completes, the workers are
    stopped, 0 of M saved, and no checkpoint is left (it would hold nothing), so a plain rerun is
    not refused."""
    study = write_study(tmp_path / "slow.toml", axes=AXES, batch=1, cells=3200, rtol=1e-3)
    out = tmp_path / "slow.nc"
    p = start(study, out)

    def workers_spawned():
        t0 = time.monotonic()
        while time.monotonic() - t0 < 120 and p.poll() is None:
            for c in descendants(p.pid):
                try:
                    if any("spawn_main" in a for a in c.cmdline()):
                        return
                except Exception:  # noqa: BLE001 -- a process that just ended
                    pass
            time.sleep(0.02)

    err, dt, workers = interrupt(p, workers_spawned)
    assert p.returncode == 130, err
    k, m = check_clean(err)
    assert (k, m) == (0, M)
    assert dt < EXIT_WITHIN and gone(workers)
    assert not out.exists() and not partial_dir(out).exists()
