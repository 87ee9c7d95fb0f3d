"""HPC job queues through dask-jobqueue: a study's ``[cluster]`` section or ``--cluster FILE.toml``.

The client (``gelsweep run``, on a login node) starts a dask scheduler and submits batch
jobs; each job starts ``cores`` worker processes of one thread each (``--nthreads 1``: the
kernels are single-threaded, compiled numba code that holds the GIL), which connect back to
the scheduler and take tasks.  ``gelsweep cluster-script STUDY`` prints the job script
that would be submitted, without starting anything.  Step by step: docs/cluster.md.

Keys (one line per bad key, exit status 2, before anything starts)::

    system     "slurm" | "pbs" | "sge" | "lsf" (| "local": jobs run as local processes, to try
               the path on one machine; dask_jobqueue.LocalCluster)
    cores      worker processes per job = cores per job (default 1)
    memory     per job, e.g. "4GB" (required)
    walltime   per job, "HH:MM:SS" (or "MM:SS"); default the queue's
    queue      partition / queue name (default the system's)
    account    account (SLURM, PBS) or project (SGE, LSF) to charge
    jobs       a fixed number of jobs, or
    minimum, maximum   adaptive: between minimum and maximum jobs as the queue of tasks asks
    cache_dir  numba's cache for the workers (GELSWEEP_CACHE_DIR in the job; default this
               process's GELSWEEP_CACHE_DIR, else the installation's .numba-cache): on a file
               system the compute nodes can write
    python     the workers' Python, an environment where gelsweep is installed (default: this
               one, sys.executable)
    prologue   extra shell lines run before the workers start (module load ..., source ...)
    directives extra scheduler directives (job_extra_directives), e.g. ["--constraint=cpu"]
    interface  network interface of the workers (e.g. "ib0"), when the default is not reachable
    wait_notice  seconds without any worker after which `run` says so, once (default 120): the
               queue may hold the jobs, or have rejected them (their logs: the queue's job output)

Every job first runs ``python -m sweep.warm --quiet`` (numba's cache is keyed by the CPU model:
a new node type compiles once per job, then its workers load the cache instead of racing to
compile it, https://github.com/numba/numba/issues/4807), then ``python -m
distributed.cli.dask_worker`` of that environment: the package is imported from where it is
installed (no checkout on PYTHONPATH, no ``cd``).
"""

from __future__ import annotations

import re
import shlex
import sys
import tomllib
from pathlib import Path

SYSTEMS = {
    "slurm": "SLURMCluster",
    "pbs": "PBSCluster",
    "sge": "SGECluster",
    "lsf": "LSFCluster",
    "local": "LocalCluster",
}
KEYS = (
    "system",
    "cores",
    "memory",
    "walltime",
    "queue",
    "account",
    "jobs",
    "minimum",
    "maximum",
    "cache_dir",
    "python",
    "prologue",
    "directives",
    "interface",
    "wait_notice",
)
WAIT_NOTICE = 120.0  # s: a queue that starts a job within two minutes is the common case
_MEMORY = re.compile(r"\s*\d+(\.\d+)?\s*(k|m|g|t|ki|mi|gi|ti)?b\s*", re.I)
_WALLTIME = re.compile(r"(\d+:)?[0-5]?\d:[0-5]\d")


class ClusterError(ValueError):
    """A bad [cluster] section; the message names the key and what is allowed."""


def _whole(where, key, v, lo):
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ClusterError(f"{where}{key} = {v!r} is not a whole number >= {lo}; allowed: whole numbers >= {lo}")
    return v


def _text(where, key, v):
    if not isinstance(v, str) or not v.strip():
        raise ClusterError(f"{where}{key} = {v!r} is not a non-empty string; allowed: a non-empty string")
    return v.strip()


def default_cache_dir() -> str:
    """Where this process's kernels keep numba's cache (kernels.cache_base): GELSWEEP_CACHE_DIR,
    else a checkout's ``.numba-cache``, else (an installed package) the per-user cache directory,
    never site-packages; the job scripts hand it to the workers."""
    from kernels import cache_base

    return cache_base()


def parse_cluster(doc, where: str = "cluster.") -> dict:
    """A [cluster] table -> a checked dict (defaults filled in); ClusterError names the bad key."""
    import difflib

    if not isinstance(doc, dict):
        raise ClusterError(f"{where.rstrip('.')} is not a table; allowed: a [cluster] table")
    for k in doc:
        if k not in KEYS:
            near = difflib.get_close_matches(k, KEYS, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise ClusterError(f"unknown key {where}{k!r}{hint}; allowed: {', '.join(KEYS)}")
    if "system" not in doc:
        raise ClusterError(f"{where}system is required; allowed: {', '.join(SYSTEMS)}")
    system = doc["system"]
    if system not in SYSTEMS:
        raise ClusterError(f"{where}system = {system!r} is not known; allowed: {', '.join(SYSTEMS)}")
    c = {"system": system, "cores": _whole(where, "cores", doc.get("cores", 1), 1)}
    if "memory" not in doc:
        raise ClusterError(f'{where}memory is required; give the memory per job, e.g. "4GB"')
    mem = doc["memory"]
    if not isinstance(mem, str) or not _MEMORY.fullmatch(mem):
        raise ClusterError(f'{where}memory = {mem!r} is not a memory size; give e.g. "4GB", "500MB", "16GiB"')
    c["memory"] = mem.strip()
    if "walltime" in doc:
        w = doc["walltime"]
        if not isinstance(w, str) or not _WALLTIME.fullmatch(w.strip()):
            raise ClusterError(
                f'{where}walltime = {w!r} is not a wall time; give "HH:MM:SS" or "MM:SS", e.g. "02:00:00"'
            )
        c["walltime"] = w.strip()
    for k in ("queue", "account", "interface"):
        if k in doc:
            c[k] = _text(where, k, doc[k])
    fixed = "jobs" in doc
    adaptive = "minimum" in doc or "maximum" in doc
    if fixed and adaptive:
        raise ClusterError(
            f"{where}jobs (a fixed number) and minimum/maximum (adaptive) exclude each other; give one of them"
        )
    if fixed:
        c["jobs"] = _whole(where, "jobs", doc["jobs"], 1)
    elif adaptive:
        if "maximum" not in doc:
            raise ClusterError(f"{where}minimum needs {where}maximum; give both (the adaptive range of jobs), or jobs")
        c["minimum"] = _whole(where, "minimum", doc.get("minimum", 0), 0)
        c["maximum"] = _whole(where, "maximum", doc["maximum"], 1)
        if c["minimum"] > c["maximum"]:
            raise ClusterError(
                f"{where}minimum = {c['minimum']} is above {where}maximum = {c['maximum']}; "
                "allowed: 0 <= minimum <= maximum"
            )
    else:
        c["jobs"] = 1
    c["cache_dir"] = (
        str(Path(_text(where, "cache_dir", doc["cache_dir"])).expanduser())
        if "cache_dir" in doc
        else default_cache_dir()
    )
    c["python"] = _text(where, "python", doc["python"]) if "python" in doc else sys.executable
    wn = doc.get("wait_notice", WAIT_NOTICE)
    if isinstance(wn, bool) or not isinstance(wn, (int, float)) or not (0 < wn < float("inf")):
        raise ClusterError(
            f"{where}wait_notice = {wn!r} is not a number of seconds > 0; allowed: seconds > 0, e.g. 120"
        )
    c["wait_notice"] = float(wn)
    for k in ("prologue", "directives"):
        v = doc.get(k, [])
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise ClusterError(f"{where}{k} = {v!r} is not a list of strings; allowed: a list of strings")
        c[k] = list(v)
    return c


def load_cluster_file(path) -> dict:
    """``--cluster FILE.toml``: a file with a [cluster] table."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as e:
        raise ClusterError(
            f"--cluster {path}: cannot read it ({e.strerror}); give a TOML file with a [cluster] table"
        ) from None
    except tomllib.TOMLDecodeError as e:
        raise ClusterError(f"--cluster {path}: not valid TOML ({e}); give a TOML file with a [cluster] table") from None
    if set(doc) != {"cluster"}:
        raise ClusterError(
            f"--cluster {path}: expected exactly one [cluster] table, found "
            f"{', '.join(map(repr, doc)) or 'nothing'}; allowed keys: {', '.join(KEYS)}"
        )
    try:
        return parse_cluster(doc["cluster"])
    except ClusterError as e:
        raise ClusterError(f"--cluster {path}: {e}") from None


def job_kwargs(c: dict) -> dict:
    """Keyword arguments of the dask_jobqueue cluster class for a checked [cluster] dict."""
    # The workers import the package installed in the environment of c["python"] (no checkout
    # on PYTHONPATH, no cd: the job runs where the queue starts it); numba's cache goes to the
    # writable cache_dir.
    env = [
        f"export GELSWEEP_CACHE_DIR={shlex.quote(c['cache_dir'])}",
        "unset NUMBA_CACHE_DIR",  # kernels/__init__.py keys the cache dir by the kernel sources
    ]
    kw = {
        "cores": c["cores"],
        "processes": c["cores"],  # one worker process per core, each --nthreads 1
        "memory": c["memory"],
        "python": c["python"],
        "job_script_prologue": list(c["prologue"]) + env + [f"{shlex.quote(c['python'])} -m sweep.warm --quiet"],
        "worker_extra_args": [],
    }
    for k in ("walltime", "queue", "interface"):
        if k in c:
            kw[k] = c[k]
    if "account" in c:
        kw["account" if c["system"] in ("slurm", "pbs") else "project"] = c["account"]
    if c["directives"] and c["system"] != "local":
        kw["job_extra_directives"] = list(c["directives"])
    if c["system"] == "local":
        # dask_jobqueue.LocalCluster runs the script's words as one command, not through a shell: no
        # prologue (the workers inherit this process's environment and find sweep installed, -e)
        kw.pop("walltime", None)
        kw.pop("queue", None)
        kw["job_script_prologue"] = []
        # on one machine everything stays on the loopback interface (scheduler and workers)
        kw.setdefault("interface", "lo")
    return kw


def cluster_class(system: str):
    if system == "local":
        from dask_jobqueue.local import LocalCluster

        return LocalCluster
    import dask_jobqueue

    return getattr(dask_jobqueue, SYSTEMS[system])


def job_script(c: dict) -> str:
    """The job script a cluster of ``c`` submits (dask-jobqueue's own text), without starting anything."""
    cls = cluster_class(c["system"])
    job = cls.job_cls(scheduler="tcp://SCHEDULER-ADDRESS:8786", name="gelsweep-JOB", **job_kwargs(c))
    return job.job_script()


def workers_expected(c: dict) -> int:
    """Worker processes (= threads) when every job of ``c`` runs: for the batch size and the window."""
    return c["cores"] * (c.get("jobs") or c.get("maximum") or 1)


def describe(c: dict) -> str:
    size = (
        f"{c['jobs']} job{'s' if c['jobs'] != 1 else ''}"
        if "jobs" in c
        else f"{c['minimum']}-{c['maximum']} jobs (adaptive)"
    )
    return f"{c['system'].upper()} {size} x {c['cores']} worker{'s' if c['cores'] != 1 else ''}"


SUBMIT = {"slurm": "sbatch", "pbs": "qsub", "sge": "qsub", "lsf": "bsub"}


def check_submit(c: dict) -> None:
    """ClusterError unless the queue's submit command is on PATH (run on the cluster's login node):
    without it every job submission fails in the background and the run would wait for ever."""
    import shutil

    cmd = SUBMIT.get(c["system"])
    if cmd is not None and shutil.which(cmd) is None:
        raise ClusterError(
            f"cluster.system = {c['system']!r} submits jobs with {cmd}, which is not on PATH here; "
            "run on the cluster's login node (gelsweep cluster-script STUDY prints the job "
            "script without submitting anything)"
        )


def job_states(system: str, job_ids) -> str:
    """``job 12 PENDING (BeginTime), ...`` from squeue for SLURM job ids; "" for other systems,
    no ids, or a queue that does not answer within 10 s."""
    import subprocess

    if system != "slurm" or not job_ids:
        return ""
    r = subprocess.run(
        ["squeue", "-h", "-j", ",".join(map(str, job_ids)), "-o", "%i %T %r"],
        capture_output=True,
        text=True,
        timeout=10,
    )
    rows = [(ln.split(None, 2) + ["", ""])[:3] for ln in r.stdout.splitlines() if ln.strip()]
    return ", ".join(f"job {i} {state} ({why})" for i, state, why in rows)


def start(c: dict):
    """A running dask-jobqueue cluster of ``c`` with its jobs requested (scale or adapt)."""
    import dask

    cls = cluster_class(c["system"])
    # the scheduler's dashboard on a free port (not *:8787, which a shared login node may have taken)
    with dask.config.set({"distributed.scheduler.work-stealing": True}):
        dash = "127.0.0.1:0" if c["system"] == "local" else ":0"
        cluster = cls(scheduler_options={"dashboard_address": dash}, **job_kwargs(c))
    try:
        if "jobs" in c:
            cluster.scale(jobs=c["jobs"])
        else:
            cluster.adapt(minimum_jobs=c["minimum"], maximum_jobs=c["maximum"])
    except BaseException:
        cluster.close()
        raise
    return cluster
