"""Studies on a real SLURM queue: real sbatch jobs on a one-node SLURM on 127.0.0.1.

Run by ``make test-hpc`` (tests/hpc/slurm starts munged, slurmctld and slurmd around them and
stops them after); deselected from ``make test`` (marker ``hpc``), and skipped with the reason
when no SLURM controller answers.  Specified, through ``python -m sweep run --cluster`` (real
processes, real netCDF files read back):
- a study run on SLURM jobs gives the same numbers as an in-process run;
- a job cancelled mid-study (scancel) loses nothing: its tasks run on the other job's worker and
  the result equals the in-process one;
- a job the queue refuses (a partition that does not exist, more memory than the node has) ends
  the run with one line carrying sbatch's reason, exit status 2, nothing written;
- a job the queue holds (here --begin in an hour) is said once after wait_notice with the queue's
  reason (PENDING (BeginTime)); SIGTERM ends the run (130) and cancels the job;
and after each run no job is left in the queue.
"""

from __future__ import annotations

import shutil
import signal
import subprocess
import time

import pytest
import xarray as xr
from support import assert_bad_input, comparable, open_result, sweep_cmd, sweep_run, wait_for_saved, write_study

pytestmark = pytest.mark.hpc

PIPES = dict(stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # a run's stderr read, its stdout dropped
RUN_TIMEOUT = 600  # s: each job starts a Python, loads numba's cache and a dask worker (~5-20 s on a loaded node)


def _slurm_reason() -> str | None:
    """None when a SLURM controller answers and a node is idle, else why the tests skip."""
    if shutil.which("sbatch") is None or shutil.which("sinfo") is None:
        return "SLURM is not installed (no sbatch/sinfo on PATH); make test-hpc starts one (tests/hpc/slurm)"
    try:
        r = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True, timeout=10)
    except subprocess.TimeoutExpired:
        return "sinfo did not answer within 10 s; make test-hpc starts a SLURM (tests/hpc/slurm)"
    if r.returncode != 0:
        return f"no SLURM controller answers ({' '.join(r.stderr.split())[:160]}); make test-hpc starts one"
    if "idle" not in r.stdout.split():
        return f"no idle SLURM node (sinfo: {' '.join(r.stdout.split())}); the tests need the queue to themselves"
    return None


@pytest.fixture(scope="module")
def slurm():
    reason = _slurm_reason()
    if reason is not None:
        pytest.skip(reason)
    yield
    assert _queue() == [], "jobs left in the queue after the tests"


def _queue() -> list:
    """[(job id, state, reason)] of every job in the queue."""
    r = subprocess.run(["squeue", "-h", "-o", "%i %T %r"], capture_output=True, text=True, timeout=30, check=True)
    return [tuple(ln.split(None, 2)) for ln in r.stdout.splitlines() if ln.strip()]


def _queue_empties(timeout=60.0) -> list:
    """The queue after waiting up to ``timeout`` s for it to empty (a cancelled job is COMPLETING a moment)."""
    end = time.monotonic() + timeout
    while (q := _queue()) and time.monotonic() < end:
        time.sleep(0.5)
    return q


def _cluster_file(path, **over) -> str:
    c = {
        "system": "slurm",
        "cores": 1,
        "memory": "1GB",
        "walltime": "00:15:00",
        "jobs": 1,
        "interface": "lo",  # scheduler and workers on 127.0.0.1, like the daemons
        "wait_notice": 60,
    }
    c.update(over)

    def v(x):
        if isinstance(x, list):
            return "[" + ", ".join(v(e) for e in x) + "]"
        return f'"{x}"' if isinstance(x, str) else str(x)

    path.write_text("[cluster]\n" + "".join(f"{k} = {v(x)}\n" for k, x in c.items()))
    return str(path)


def _reference(study, tmp_path):
    ref = tmp_path / "ref.nc"
    r = subprocess.run(
        sweep_cmd("run", study, "--out", ref, "--workers", "0", "--quiet"),
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT,
    )
    assert r.returncode == 0, r.stderr
    return open_result(ref)


def test_a_study_on_slurm_jobs_equals_the_in_process_run(slurm, tmp_path):
    study = write_study(tmp_path / "s.toml")
    cl = _cluster_file(tmp_path / "slurm.toml", cores=2, memory="2GB")
    out = tmp_path / "q.nc"
    r = subprocess.run(
        sweep_cmd("run", study, "--out", out, "--cluster", cl),
        cwd=tmp_path,  # the jobs' output files (slurm-JOBID.out) go here
        capture_output=True,
        text=True,
        timeout=RUN_TIMEOUT,
    )
    assert r.returncode == 0, r.stderr
    assert "dask-jobqueue SLURM 1 job x 2 workers" in r.stderr and "Traceback" not in r.stderr, r.stderr
    ds = open_result(out)
    assert "SLURM" in ds.attrs["executor"]
    xr.testing.assert_identical(comparable(ds), comparable(_reference(study, tmp_path)))
    logs = list(tmp_path.glob("slurm-*.out"))
    assert len(logs) == 1, logs  # one real sbatch job ran the workers
    assert _queue_empties() == []


def test_a_job_cancelled_mid_study_loses_nothing(slurm, tmp_path):
    """Two jobs of one worker each; once a few scenes are saved, one job is scancel'ed: the
    tasks its worker held are rescheduled on the other (dask's retries), the run ends with
    status 0 and the result equals the in-process one."""
    study = write_study(
        tmp_path / "s.toml",
        axes='fd_star = { start = 1e6, stop = 1e8, num = 16, spacing = "log" }\nbeta = [1.5, 1.6, 1.75, 1.85]',
        rtol=1e-4,
        cells=200,
        batch=1,
    )  # 64 scenes of ~0.2 s each: ~6 s of work per worker
    cl = _cluster_file(tmp_path / "slurm.toml", jobs=2)
    out = tmp_path / "q.nc"
    with sweep_run(study, out, "--cluster", cl, cwd=tmp_path, **PIPES) as p:
        saved = wait_for_saved(out, 4, p, timeout=RUN_TIMEOUT)
        running = [j for j, state, _ in _queue() if state == "RUNNING"]
        assert p.poll() is None and saved >= 4 and len(running) == 2, (saved, running, p.poll())
        subprocess.run(["scancel", running[0]], check=True, timeout=30)
        _, err = p.communicate(timeout=RUN_TIMEOUT)
    assert p.returncode == 0, err
    assert "Traceback" not in err, err
    assert f"wrote {out}: 64 scenes" in err, err
    done = open_result(out)
    xr.testing.assert_identical(comparable(done), comparable(_reference(study, tmp_path)))
    assert (done["status"].values == 0).all()
    assert _queue_empties() == []


@pytest.mark.parametrize(
    "over, reason",
    [
        ({"queue": "nosuch"}, "Invalid partition name specified"),
        ({"memory": "512GB"}, "Requested node configuration is not available"),
    ],
)
def test_a_job_the_queue_refuses_is_one_line_exit_2(slurm, tmp_path, over, reason):
    write_study(tmp_path / "s.toml")
    _cluster_file(tmp_path / "slurm.toml", **over)
    line = assert_bad_input(
        ["run", "s.toml", "--out", "q.nc", "--cluster", "slurm.toml", "--quiet"],
        reason,
        tmp_path,
        timeout=RUN_TIMEOUT,
    )
    assert "a job could not be started (SLURM): sbatch exited with status 1: sbatch: error: " in line, line
    assert _queue_empties() == []


def test_a_job_the_queue_holds_is_said_with_its_reason_and_cancelled_at_the_end(slurm, tmp_path):
    study = write_study(tmp_path / "s.toml")
    cl = _cluster_file(tmp_path / "slurm.toml", wait_notice=3, directives=["--begin=now+3600"])
    lines, deadline = [], time.monotonic() + RUN_TIMEOUT
    with sweep_run(study, tmp_path / "q.nc", "--cluster", cl, cwd=tmp_path, **PIPES) as p:
        try:
            for line in p.stderr:
                lines.append(line)
                if line.startswith("no worker has joined after") or time.monotonic() > deadline:
                    break
            assert [j for j, state, why in _queue() if state == "PENDING" and why == "BeginTime"], _queue()
        finally:
            p.send_signal(signal.SIGTERM)
            _, rest = p.communicate(timeout=120)
    err = "".join(lines) + rest
    assert p.returncode == 130, err
    assert "Traceback" not in err, err
    notices = [ln for ln in err.splitlines() if ln.startswith("no worker has joined after")]
    assert len(notices) == 1 and "PENDING (BeginTime)" in notices[0], err
    assert "workers 0/1" in err and "interrupted: 0 of" in err, err
    assert not (tmp_path / "q.nc").exists()
    assert _queue_empties() == []  # the client cancelled its job on the way out
