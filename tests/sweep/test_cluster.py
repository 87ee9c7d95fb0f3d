"""HPC job queues through dask-jobqueue (issue #14): [cluster] / --cluster and cluster-script.

No real queue is available here.  Specified, with real dask-jobqueue objects:
- the SLURM and PBS job scripts (dask-jobqueue's own, from its cluster objects) carry the
  requested cores, memory, walltime, queue and account, the environment (numba cache dir,
  PYTHONPATH), the warm-up, and the worker command with ``--nthreads 1`` and one worker process
  per core; ``python -m sweep cluster-script`` (a real process) prints it, ``--cluster FILE``
  overrides the study's section, and the study's hash does not depend on where it runs;
- a bad [cluster] (study or file) is one stderr line and exit status 2 before anything starts,
  for ``run`` and ``cluster-script``; a queue whose submit command is missing is refused too;
- the run path through a dask-jobqueue cluster works end to end with its "local" system (jobs
  started as local processes): the result equals the in-process one;
- a job that cannot start is one line (dask-jobqueue's error, no traceback), the progress line
  shows the workers that have joined, and a long wait without any is said once.
"""

import subprocess

import pytest
import xarray as xr
from support import REPO, assert_bad_input, comparable, open_result, sweep_cmd, write_study

from sweep.pipeline.cluster import ClusterError, cluster_class, job_kwargs, job_script, parse_cluster
from sweep.pipeline.study import load_study

SLURM = {
    "system": "slurm",
    "cores": 4,
    "memory": "8GB",
    "walltime": "02:00:00",
    "queue": "compute",
    "account": "proj42",
    "jobs": 3,
    "cache_dir": "/scratch/me/numba",
}
PBS = {
    "system": "pbs",
    "cores": 2,
    "memory": "4GB",
    "walltime": "01:30:00",
    "queue": "workq",
    "account": "acct7",
    "minimum": 0,
    "maximum": 5,
}


def _toml(d: dict) -> str:
    def v(x):
        return f'"{x}"' if isinstance(x, str) else str(x)

    return "[cluster]\n" + "".join(f"{k} = {v(x)}\n" for k, x in d.items())


def _worker_line(script: str) -> str:
    lines = [ln for ln in script.splitlines() if "distributed.cli.dask_worker" in ln]
    assert len(lines) == 1, script
    return lines[0]


def test_slurm_job_script_carries_the_request():
    c = parse_cluster(SLURM)
    cluster = cluster_class("slurm")(**job_kwargs(c))  # a real SLURMCluster (its scheduler, no job submitted)
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    for want in (
        "#SBATCH -p compute",
        "#SBATCH -A proj42",
        "#SBATCH --cpus-per-task=4",
        "#SBATCH --mem=8G",
        "#SBATCH -t 02:00:00",
        "export GELSWEEP_CACHE_DIR=/scratch/me/numba",
        f"export PYTHONPATH={REPO}",
        "-m sweep.warm --quiet",
    ):
        assert want in script, (want, script)
    worker = _worker_line(script)
    assert "--nthreads 1" in worker and "--nworkers 4" in worker, worker
    assert script.index("-m sweep.warm") < script.index("dask_worker")  # compiled once, before the workers
    assert job_script(c).replace("gelsweep-JOB", "X").count("--nthreads 1") == 1


def test_pbs_job_script_carries_the_request():
    c = parse_cluster(PBS)
    cluster = cluster_class("pbs")(**job_kwargs(c))
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    for want in (
        "#PBS -q workq",
        "#PBS -A acct7",
        "#PBS -l select=1:ncpus=2:mem=",
        "#PBS -l walltime=01:30:00",
        "GELSWEEP_CACHE_DIR=",
    ):
        assert want in script, (want, script)
    worker = _worker_line(script)
    assert "--nthreads 1" in worker and "--nworkers 2" in worker, worker


def test_cluster_script_cli_prints_the_study_s_script_and_file_overrides(tmp_path):
    study = write_study(tmp_path / "s.toml")
    text = study.read_text() + "\n" + _toml(SLURM)
    (tmp_path / "c.toml").write_text(text)
    r = subprocess.run(
        sweep_cmd("cluster-script", tmp_path / "c.toml"), cwd=REPO, capture_output=True, text=True, timeout=120
    )
    assert r.returncode == 0, r.stderr
    assert "#SBATCH --cpus-per-task=4" in r.stdout and "--nthreads 1" in r.stdout
    assert r.stdout.startswith("# SLURM 3 jobs x 4 workers")
    (tmp_path / "pbs.toml").write_text(_toml(PBS))
    r = subprocess.run(
        sweep_cmd("cluster-script", tmp_path / "c.toml", "--cluster", tmp_path / "pbs.toml"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0 and "#PBS -q workq" in r.stdout and "#SBATCH" not in r.stdout, r.stdout + r.stderr
    assert load_study(tmp_path / "c.toml").hash == load_study(study).hash  # where it runs is not what it is


@pytest.mark.parametrize(
    "section, expected",
    [
        ({"system": "condor", "memory": "4GB"}, "cluster.system = 'condor' is not known"),
        ({"system": "slurm"}, "cluster.memory is required"),
        ({"system": "slurm", "memory": "lots"}, "is not a memory size"),
        ({"system": "slurm", "memory": "4GB", "walltime": "2h"}, "is not a wall time"),
        ({"system": "slurm", "memory": "4GB", "cores": 0}, "cluster.cores = 0 is not a whole number >= 1"),
        ({"system": "slurm", "memory": "4GB", "jobs": 2, "maximum": 4}, "exclude each other"),
        ({"system": "slurm", "memory": "4GB", "minimum": 5, "maximum": 4}, "minimum = 5 is above"),
        ({"system": "slurm", "memory": "4GB", "cpus": 4}, "unknown key cluster.'cpus'"),
        (
            {"system": "slurm", "memory": "4GB", "wait_notice": 0},
            "cluster.wait_notice = 0 is not a number of seconds > 0",
        ),
        ({"system": "slurm", "memory": "4GB", "wait_notice": "2 min"}, "is not a number of seconds > 0"),
    ],
)
def test_bad_cluster_sections_are_one_line_exit_2(tmp_path, section, expected):
    with pytest.raises(ClusterError, match=expected.replace("(", r"\(").replace(")", r"\)")):
        parse_cluster(section)
    study = tmp_path / "s.toml"
    write_study(study)
    (tmp_path / "bad.toml").write_text(_toml(section))
    assert_bad_input(["run", "s.toml", "--out", "r.nc", "--cluster", "bad.toml"], expected, tmp_path)
    assert_bad_input(["cluster-script", "s.toml", "--cluster", "bad.toml"], expected, tmp_path)
    (tmp_path / "in_study.toml").write_text(study.read_text() + "\n" + _toml(section))
    assert_bad_input(["run", "in_study.toml", "--out", "r.nc"], expected, tmp_path)


def test_missing_submit_command_and_missing_section_are_refused(tmp_path):
    write_study(tmp_path / "s.toml")
    (tmp_path / "slurm.toml").write_text(_toml(SLURM))
    assert_bad_input(
        ["run", "s.toml", "--out", "r.nc", "--cluster", "slurm.toml"], "sbatch, which is not on PATH", tmp_path
    )
    assert_bad_input(["cluster-script", "s.toml"], "has no [cluster] section", tmp_path)
    assert_bad_input(
        ["run", "s.toml", "--out", "r.nc", "--cluster", "slurm.toml", "--workers", "2"],
        "--cluster excludes --workers",
        tmp_path,
    )


def test_run_through_a_jobqueue_cluster_equals_in_process(tmp_path):
    """dask-jobqueue's "local" system starts each job as a local process: the whole path (cluster,
    scale, jobs whose workers connect, tasks, shutdown) runs as on a queue, here."""
    study = write_study(tmp_path / "s.toml")
    (tmp_path / "local.toml").write_text(_toml({"system": "local", "cores": 2, "memory": "2GB", "jobs": 1}))
    out, ref = tmp_path / "q.nc", tmp_path / "ref.nc"
    r = subprocess.run(
        sweep_cmd("run", study, "--out", out, "--cluster", tmp_path / "local.toml"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "dask-jobqueue LOCAL 1 job x 2 workers" in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert (
        subprocess.run(
            sweep_cmd("run", study, "--out", ref, "--workers", "0", "--quiet"), cwd=REPO, timeout=300
        ).returncode
        == 0
    )
    ds = open_result(out)
    assert "dask-jobqueue" in ds.attrs["executor"]
    xr.testing.assert_identical(comparable(ds), comparable(open_result(ref)))


def test_a_job_that_cannot_start_is_one_line_and_the_wait_is_said(tmp_path):
    """A job whose workers never start (here: the "local" system with python = /bin/false; on a
    queue, a rejected sbatch/qsub): `run` says so in one line with dask-jobqueue's error instead
    of its tracebacks, shows the workers that have joined (0/1) on the progress line, and after
    wait_notice seconds without any worker says that too, once; it keeps waiting (a queue may
    start the job later) and SIGTERM ends it as an interrupt (130), the checkpoint kept."""
    import signal
    import time

    study = write_study(tmp_path / "s.toml")
    (tmp_path / "dead.toml").write_text(
        _toml({"system": "local", "memory": "1GB", "jobs": 1, "python": "/bin/false", "wait_notice": 2})
    )
    p = subprocess.Popen(
        sweep_cmd("run", study, "--out", tmp_path / "q.nc", "--cluster", tmp_path / "dead.toml"),
        cwd=REPO,
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
    )
    lines, deadline = [], time.monotonic() + 120
    try:
        for line in p.stderr:
            lines.append(line)
            if line.startswith("no worker has joined after") or time.monotonic() > deadline:
                break
    finally:
        p.send_signal(signal.SIGTERM)
        _, rest = p.communicate(timeout=60)
    err = "".join(lines) + rest
    assert p.returncode == 130, err
    assert "Traceback" not in err, err
    assert sum(ln.startswith("a job could not be started (dask-jobqueue): ") for ln in err.splitlines()) == 1, err
    assert sum(ln.startswith("no worker has joined after") for ln in err.splitlines()) == 1, err
    assert "workers 0/1" in err, err
    assert "interrupted: 0 of" in err, err
    assert not (tmp_path / "q.nc").exists()
