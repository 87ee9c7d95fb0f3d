"""A study file -> a labelled result: ``sweep.run_study`` and ``gelsweep run`` (one code path).

Exit status of ``gelsweep run`` (the CLI-wide policy):

- 0: every scene ok; the result is written (or, with ``--resume``, an existing complete result of
  the same study is reused).
- 2: bad input, reported in one line before any work; nothing is run, written or overwritten.
  That covers the study file, ``--out`` (suffix, a directory, a place that cannot be created or
  written), the flags, the ``--scheduler`` address and a scheduler that cannot be reached, a
  ``[cluster]`` (the study's or ``--cluster FILE.toml``) that is malformed or whose queue's submit
  command is not on PATH, a job queue that refuses the jobs before any worker has joined
  (``a job could not be started (SLURM): sbatch exited with status 1: sbatch: error: Batch job
  submission failed: Invalid partition name specified; ...``: the submit command's own words; the
  jobs are cancelled, the checkpoint stays as it was), and an existing result or checkpoint this
  run would overwrite (below).
- 3: the work ran but some scene failed (the result is written; ``status`` and ``message`` per
  scene) or was lost (its task failed after the retries: the others are kept in the checkpoint,
  no result is written; rerun with ``--resume``).
- 130: interrupted (Ctrl-C or SIGTERM): ``interrupted: K of M scenes saved; rerun with --resume``;
  the K scenes are in the checkpoint (or, K = M, in the result).
- 1: an unexpected internal error only.

An existing ``RESULT.nc``: ``run`` without flags refuses to touch it (same study: ``--resume``
reuses it, ``--restart`` recomputes it; another study: ``--restart`` overwrites it, or choose
another ``--out``); a file that is not a gelsweep result is never overwritten.  A checkpoint
``RESULT.nc.partial/`` of this study is continued by ``--resume`` (also over an older result:
it is the newer run) and discarded by ``--restart``; one of another study is refused.

Interrupts: a signal is deferred while a critical section runs (appending to the checkpoint,
starting or stopping the workers, writing the result and removing the checkpoint), so the
count in the message is what is on disk, a result file is either complete or absent and is
never left beside a checkpoint of itself; a second signal inside a section stops at once (the
checkpoint survives even SIGKILL).  Before, the count was taken from an in-memory set that
the signal could hit between the fsync and the update ("0 of 8 saved" with 1 on disk), and an
interrupt during the final cluster shutdown left both the result and the checkpoint.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import sys
import tempfile
import threading
from dataclasses import dataclass, replace
from pathlib import Path

SCHEDULER_SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
_ADDRESS = re.compile(r"(?:(?P<scheme>[a-z]+)://)?(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.\-]+):(?P<port>\d+)")
MAX_BATCH = 1024  # as study.batch (sweep.pipeline.study)


class RunError(ValueError):
    """Bad input to a run (study, output path, options, an existing result): nothing was run or written."""


class Interrupted(KeyboardInterrupt):
    """The run was interrupted; ``saved`` of ``total`` scenes are on disk (checkpoint or result)."""

    def __init__(self, saved: int, total):
        super().__init__(
            f"interrupted: {saved} of {total} scenes saved; rerun with --resume"
            if total is not None
            else "interrupted before any work: nothing was run or saved"
        )
        self.saved, self.total = saved, total


class LostScenes(RuntimeError):
    """Some tasks were lost after their retries: no result; the other scenes are in the checkpoint."""

    def __init__(self, lost: int, saved: int, total: int, where):
        kept = (
            f"are saved in {where}; rerun with --resume"
            if where is not None
            else "were computed (out=None: no checkpoint)"
        )
        super().__init__(f"{lost} scenes were lost (their tasks failed after the retries); {saved} of {total} {kept}")
        self.lost, self.saved, self.total, self.where = lost, saved, total, where


class _Signals:
    """SIGINT (and SIGTERM, when a Python handler already turns it into an exception, as the CLI
    does) -> KeyboardInterrupt, deferred to the end of ``critical()`` sections (see the module
    docstring).  Installed only in the main thread and only where a Python handler is in place: a
    SIGINT inherited as ignored (``nohup``, a background job) stays ignored."""

    def __init__(self):
        self.depth = 0
        self.pending = False
        self.prev = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                if callable(signal.getsignal(sig)):
                    self.prev[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc):
        for sig, h in self.prev.items():
            signal.signal(sig, h)
        return False

    def _handler(self, signum, frame):
        if self.depth and not self.pending:
            self.pending = True
            return
        raise KeyboardInterrupt

    @contextlib.contextmanager
    def critical(self):
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1
        if self.depth == 0 and self.pending:
            self.pending = False
            raise KeyboardInterrupt

    @contextlib.contextmanager
    def shielded(self):
        """Like critical(), but a first signal meanwhile is dropped: the clean-up of a run that ends anyway."""
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1
            if self.depth == 0:
                self.pending = False


def check_scheduler(address: str) -> str:
    m = _ADDRESS.fullmatch(address.strip()) if isinstance(address, str) else None
    ok = m is not None and (m["scheme"] in (None, *SCHEDULER_SCHEMES)) and 1 <= int(m["port"]) <= 65535
    if not ok:
        raise RunError(
            f"--scheduler {address!r} is not a scheduler address; give SCHEME://HOST:PORT with "
            f"SCHEME one of {', '.join(SCHEDULER_SCHEMES)} and PORT in [1, 65535], "
            "e.g. tcp://10.0.0.1:8786"
        )
    return address.strip()


def check_out(out) -> Path:
    """The output path, refused before any work when it cannot become our result file."""
    out = Path(out)
    if out.suffix != ".nc":
        raise RunError(f"--out {out}: the result is netCDF; give a path ending in .nc")
    if out.is_dir():
        raise RunError(f"--out {out} is a directory; give a file path ending in .nc")
    from sweep.pipeline.checkpoint import partial_dir

    ck = partial_dir(out)
    if ck.exists() and not ck.is_dir():
        raise RunError(
            f"--out {out}: {ck} exists and is not a directory (the checkpoint goes there); "
            "remove it or choose another --out"
        )
    parent = Path(os.path.abspath(out)).parent
    base = parent
    while not base.exists():  # also False for a path under a regular file (ENOTDIR)
        base = base.parent
    if not base.is_dir():
        raise RunError(f"--out {out}: cannot create the directory {parent}: {base} is a file, not a directory")
    # Permission bits do not stop root (the tests run as root): a read-only mount or an immutable
    # directory does.  So create (and at once drop) a nameless file where the result will go.
    try:
        with tempfile.TemporaryFile(dir=base):
            pass
    except OSError as e:
        raise RunError(f"--out {out}: cannot write in {base} ({e.strerror}); choose a writable place") from None
    return out


def _existing_result(out: Path):
    """The global attributes of an existing result at ``out``, None if there is none."""
    if not out.exists():
        return None
    try:
        import netCDF4

        with netCDF4.Dataset(out, "r") as nc:
            attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
    except OSError as e:
        raise RunError(
            f"--out {out} exists and is not a netCDF file ({e.strerror or e}); it will not be "
            "overwritten: choose another --out or remove it"
        ) from None
    if "study_hash" not in attrs:  # every result has it (sweep.pipeline.result.build_dataset)
        raise RunError(
            f"--out {out} exists and is not a gelsweep result (no study_hash attribute); it will not "
            "be overwritten: choose another --out or remove it"
        )
    return attrs


def _plan_existing(out: Path, study, resume: bool, restart: bool):
    """What to do with an existing result at ``out``: "new" (none, or ours to replace) or "reuse"."""
    from sweep.pipeline.checkpoint import describe, peek

    attrs = _existing_result(out)
    if attrs is None or restart:
        return "new"
    ck, lines = peek(out)
    # A checkpoint of this study can only exist where an earlier run was allowed to write the result
    # (there was none, or --restart): --resume continues that newer run.
    continuing = resume and ck is not None and lines > 0 and ck.get("study_hash") == study.hash
    mine = {"title": study.title, "study_file": study.path, "study_hash": study.hash}
    if attrs["study_hash"] != study.hash:
        if continuing:
            return "new"
        raise RunError(
            f"--out {out} holds the result of a different study {describe(attrs)}; this study is "
            f"{describe(mine)}: use --restart to overwrite it, or choose another --out"
        )
    if not resume:
        raise RunError(
            f"--out {out} already holds the result of this study (hash {study.hash}): --resume reuses "
            "it, --restart recomputes it"
        )
    return "new" if continuing else "reuse"


def _note(log, text: str) -> None:
    print(text, file=log, flush=True)


def _commit_warning(log, old: dict, header: dict, what: str) -> None:
    if old is not None and old.get("git_commit") != header["git_commit"]:
        tail = (
            "reused and new scenes may come from different code"
            if what == "checkpoint"
            else "this code may compute other numbers (--restart recomputes it)"
        )
        _note(
            log,
            f"warning: the {what} was made at commit {old.get('git_commit')}, this is {header['git_commit']}: {tail}",
        )


@dataclass(frozen=True)
class RunOptions:
    """How one study is run: the choices of ``run_study`` and ``gelsweep run``, in one frozen record.

    ``run_study`` and the CLI build one, ``checked()`` refuses what cannot run (``RunError``) before
    any work, and the steps of the run read it; nothing changes it on the way.

    Attributes
    ----------
    out : pathlib.Path or None
        The netCDF4 result file (``.nc``), checkpointed in ``OUT.partial/`` meanwhile; None keeps
        the scenes in memory (no checkpoint).
    workers : int
        Worker processes of a local dask cluster (127.0.0.1 only); 0 runs in this process.
        Not used with ``scheduler`` or a job queue.
    scheduler : str or None
        Address ``SCHEME://HOST:PORT`` of a running dask scheduler.
    resume, restart : bool
        Reuse this study's finished scenes (checkpoint or complete result) / discard them and
        overwrite ``out``; exclusive.
    batch : int or None
        Scenes per task in [1, MAX_BATCH]; None: the study's, made smaller for small studies
        (sweep.pipeline.execute.choose_batch), or, without one, sized from the scenes' estimated
        cost (sweep.pipeline.execute.size_tasks).
    progress : bool
        The plan, the compile notice and the progress line on ``log``.
    cluster : str, os.PathLike, dict or None
        A ``[cluster]`` job queue (a TOML file or its keys) over the study's own; excludes ``scheduler``.
    command : str
        The call or command line, recorded in the result's ``history``.
    log : text stream or None
        Where the notes and the progress line go; None: ``sys.stderr`` at the time of the run.
    """

    out: Path | None = None
    workers: int = 2
    scheduler: str | None = None
    resume: bool = False
    restart: bool = False
    batch: int | None = None
    progress: bool = True
    cluster: object = None
    command: str = ""
    log: object = None

    def checked(self) -> RunOptions:
        """These options with ``scheduler`` and ``out`` normalised; ``RunError`` for what cannot run.

        Only the options themselves (and the place of ``out``): the study is checked by the run."""
        w, b = self.workers, self.batch
        if isinstance(w, bool) or not isinstance(w, int) or w < 0:
            raise RunError(f"--workers must be a whole number >= 0 (0 = in-process, no dask), got {w!r}")
        if b is not None and (isinstance(b, bool) or not isinstance(b, int) or not 1 <= b <= MAX_BATCH):
            raise RunError(f"--batch must be a whole number in [1, {MAX_BATCH}] (scenes per task), got {b!r}")
        if self.resume and self.restart:
            raise RunError("--resume and --restart exclude each other")
        scheduler = None if self.scheduler is None else check_scheduler(self.scheduler)
        if self.out is None and (self.resume or self.restart):
            raise RunError("--resume and --restart need an output file (out)")
        out = None if self.out is None else check_out(self.out)
        return replace(self, scheduler=scheduler, out=out, log=sys.stderr if self.log is None else self.log)


@dataclass
class _RunState:
    """What the end of a run (done or interrupted) must know: the scenes of the study, the store of
    finished scenes (checkpoint or memory) once open, whether the result file is complete."""

    total: int | None = None
    store: object = None
    written: bool = False


def run_with_options(study_or_path, options: RunOptions):
    """``run_study`` with its options as one record: returns (dataset, reused), ``reused`` True when an
    existing complete result was reused (``--resume``); the errors of run_study."""
    state = _RunState()
    sig = _Signals()
    with sig:
        try:
            return _steps(study_or_path, options, state, sig)
        except KeyboardInterrupt:
            store = state.store
            saved = state.total if state.written else (store.count if store is not None else 0)
            raise Interrupted(saved, state.total) from None
        finally:
            store = state.store
            if store is not None and not state.written:
                with sig.shielded():
                    if store.created and not store.count:
                        store.remove()  # a run that computed nothing leaves nothing
                    else:
                        store.close()


def cluster_config(cluster, study):
    """The [cluster] to run on: ``cluster`` (--cluster FILE.toml, or a dict) over the study's own; None."""
    from sweep.pipeline.cluster import ClusterError, load_cluster_file, parse_cluster

    if cluster is None:
        return study.cluster
    try:
        return parse_cluster(cluster) if isinstance(cluster, dict) else load_cluster_file(cluster)
    except ClusterError as e:
        raise RunError(str(e)) from None


def _steps(study_or_path, options: RunOptions, state: _RunState, sig: _Signals):
    """A run in its steps: refuse bad input, reuse a complete result, compute what is missing, assemble."""
    # everything that can be refused is refused first, before any work (and before the heavy
    # imports: a refusal takes ~0.3 s, not the ~1.5 s of xarray, netCDF4, numba and git)
    opts = options.checked()
    study, jobqueue = _load(study_or_path, opts)
    m = state.total = len(study.scenes)
    plan = "new" if opts.out is None else _plan_existing(opts.out, study, opts.resume, opts.restart)
    header = _header(study)
    if plan == "reuse":
        return _reuse(study, opts, header), True
    store = state.store = _open_store(study, opts, header, sig)
    import numpy as np

    todo = np.flatnonzero(~store.done[:m])
    executor = _compute(study, todo, opts, jobqueue, store, sig) if len(todo) else "reused"
    return _assemble(study, store, opts, {"command": opts.command, "executor": executor}, state, sig), False


def _load(study_or_path, opts: RunOptions):
    """The study (loaded from its file unless given) and its job queue ([cluster] or None), refused
    as ``RunError`` when malformed or when the queue cannot be used with these options."""
    from sweep.pipeline.study import Study, StudyError, load_study

    if isinstance(study_or_path, Study):
        study = study_or_path
    else:
        try:
            study = load_study(study_or_path)
        except StudyError as e:
            raise RunError(f"{study_or_path}: {e}") from None
    jobqueue = cluster_config(opts.cluster, study)
    if jobqueue is not None:
        if opts.scheduler is not None:
            raise RunError(
                "--scheduler and a [cluster] (the study's, or --cluster) exclude each other: the job "
                "queue's scheduler runs here"
            )
        from sweep.pipeline.cluster import ClusterError, check_submit

        try:
            check_submit(jobqueue)
        except ClusterError as e:
            raise RunError(str(e)) from None
    return study, jobqueue


def _header(study) -> dict:
    """The identity of the run's output: the study (hash, file, title, size, normalised form) and
    the code (sweep.pipeline.result.provenance); the checkpoint's header and the result's attributes."""
    from sweep.pipeline.result import provenance

    return {
        "study_hash": study.hash,
        "study_file": str(study.path),
        "title": study.title,
        "scenes": len(study.scenes),
        "normalised_study": study.normalised(),
        **provenance(),
    }


def _open_lazily(out):
    import xarray as xr

    return xr.open_dataset(out, engine="netcdf4", chunks={})  # lazily: a million scenes stay on disk


def _reuse(study, opts: RunOptions, header: dict):
    """The complete result of this study at ``out``, opened (``--resume``: nothing to compute)."""
    m = len(study.scenes)
    ds = _open_lazily(opts.out)
    _note(opts.log, f"reused {m} of {m} scenes: {opts.out} is complete")
    _commit_warning(opts.log, {"git_commit": ds.attrs.get("git_commit")}, header, "result")
    return ds


def _open_store(study, opts: RunOptions, header: dict, sig: _Signals):
    """Where finished scenes go: the checkpoint ``OUT.partial/`` (new, or continued by ``--resume``)
    or, without ``out``, memory."""
    from sweep.pipeline.checkpoint import Checkpoint, CheckpointError, Memory

    m = len(study.scenes)
    with sig.critical():
        try:
            store = (
                Memory(m)
                if opts.out is None
                else Checkpoint(opts.out, header, resume=opts.resume, restart=opts.restart, total=m)
            )
        except CheckpointError as e:
            raise RunError(str(e)) from None
    if opts.resume:
        _note(opts.log, f"reused {int(store.done[:m].sum())} of {m} scenes")
        _commit_warning(opts.log, store.old_header, header, "checkpoint")
    return store


def _start_executor(opts: RunOptions, jobqueue):
    """The workers: a job queue's, an existing scheduler's, a LocalCluster's, or this process (workers = 0)."""
    from sweep.pipeline.execute import Dask, InProcess, SchedulerError

    try:
        if jobqueue is not None:
            return Dask(jobqueue=jobqueue)
        if opts.scheduler is not None:
            return Dask(address=opts.scheduler)
        return InProcess() if opts.workers == 0 else Dask(workers=opts.workers)
    except SchedulerError as e:
        raise RunError(f"--scheduler: {e}") from None


def _compute(study, todo, opts: RunOptions, jobqueue, store, sig: _Signals) -> str:
    """The scenes ``todo`` solved on the executor and appended to ``store`` as they arrive; returns
    the executor's name.  ``LostScenes`` when tasks failed after their retries."""
    executor = None
    stopping = True  # until the fan-out returns; then the workers are idle and close gently
    try:
        with sig.critical():
            # assigned inside the section: an interrupt deferred to its end must find the
            # executor to stop (tests/sweep/test_interrupt.py, Ctrl-C while the cluster starts)
            executor = _start_executor(opts, jobqueue)
        lost = _fan_out(study, todo, executor, opts, store, sig)
        stopping = False
    finally:
        if executor is not None:
            with sig.critical():
                executor.close(fast=stopping)
    if lost:
        raise LostScenes(len(lost), store.count, len(study.scenes), store.dir)
    return executor.name


def _fan_out(study, todo, executor, opts: RunOptions, store, sig: _Signals) -> list:
    """Plan line, kernels warm in this process, progress line, then the tasks; the lost indices."""
    from sweep.pipeline import stages
    from sweep.pipeline.execute import (
        JobsRejected,
        Progress,
        choose_batch,
        fan_out_study,
        kernels_need_compiling,
        make_tasks,
        representatives,
        size_tasks,
        warm,
    )

    m = len(study.scenes)
    nb = choose_batch(len(todo), executor.nthreads, study.batch, opts.batch)
    n = executor.nthreads
    if nb is None:
        tasks, target = size_tasks(study.scenes, todo, n)
        sizes = [len(t) for t in tasks]
        per_task = (
            f"{min(sizes)}-{max(sizes)} per task by estimated cost, ~{target:.2g} s each "
            f"({len(tasks)} tasks for {n} worker{'s' if n != 1 else ''})"
        )
    else:
        tasks = make_tasks(study.scenes, todo, nb)
        per_task = f"{nb} per task ({len(tasks)} tasks for {n} worker{'s' if n != 1 else ''})"
    if opts.progress:
        # printed once the executor is up, so that a scheduler that cannot be reached is one
        # line on stderr like any other refusal (the LocalCluster starts in ~1-3 s)
        _note(opts.log, f"{study.title}: {len(todo)} scenes to run ({m} in the study) on {executor.name}, {per_task}")
    reps = representatives(study.scenes.kinds())
    if opts.progress and kernels_need_compiling(reps):
        _note(opts.log, "compiling kernels (first run only, ~20 s)")
    warm(reps)
    bar = Progress(
        m,
        m - len(todo),
        stream=opts.log,
        enabled=opts.progress,
        workers=executor if getattr(executor, "job_errors", None) is not None else None,
    )
    bar.start()

    def save(b):
        with sig.critical():
            store.append(b)

    try:
        return fan_out_study(study.scenes, todo, nb, executor, stages.schema(study), save, bar, tasks=tasks)
    except JobsRejected as e:
        raise RunError(
            f"a job could not be started ({executor.system.upper()}): {e}; fix [cluster] (queue, memory, "
            "cores, walltime, account: what the queue allows) and rerun; no worker joined, nothing was computed"
        ) from None
    finally:
        bar.close()


def _assemble(study, store, opts: RunOptions, info: dict, state: _RunState, sig: _Signals):
    """The labelled result from the store's columns: written atomically to ``out`` (the checkpoint
    then removed) and opened lazily, or loaded in memory without ``out``."""
    from sweep.pipeline import stages
    from sweep.pipeline.result import write_atomic

    reader = store.reader()
    try:
        ds = stages.from_reader(study, reader, info)
        if opts.out is None:
            return _in_memory(ds)
        with sig.critical():
            write_atomic(ds, opts.out)
            store.remove()
            state.written = True
    finally:
        reader.close()
    return _open_lazily(opts.out)


def _in_memory(ds):
    """The dask-backed dataset loaded, strings as str objects (as a result file reads back)."""
    ds = ds.load()
    for name, v in ds.data_vars.items():
        if v.dtype.kind == "U":
            ds[name] = v.astype(object)
    return ds


def run_study(
    study_or_path,
    out=None,
    *,
    workers=2,
    scheduler=None,
    resume=False,
    restart=False,
    batch=None,
    progress=True,
    cluster=None,
):
    """Run every scene of a study and return the labelled result; the code path of ``gelsweep run``.

    Parameters
    ----------
    study_or_path : str, os.PathLike or sweep.pipeline.study.Study
        A study TOML file (see ``studies/`` and docs/studies.md), the name of a shipped
        study (``"smoke"``, ``"fracture_map"``, ...: ``gelsweep studies`` lists them; a file that
        exists wins) or a loaded ``Study``.
    out : str or os.PathLike, optional
        The netCDF4 result file (must end in ``.nc``).  Finished scenes are checkpointed as they
        arrive in ``OUT.partial/`` (removed once the result is written).  Default None: nothing is
        written, the scenes are kept in memory only.
    workers : int, default 2
        Worker processes of a local dask cluster (127.0.0.1 only); 0 runs in this process, no
        dask.  Ignored when ``scheduler`` is given.  The workers do not run the calling script
        again, so a plain script may call ``run_study`` at its top level, without
        ``if __name__ == "__main__":``.
    scheduler : str, optional
        Address of a running dask scheduler, ``SCHEME://HOST:PORT`` (e.g. ``tcp://10.0.0.1:8786``);
        its workers must import ``sweep`` and ``kernels``.  A scheduler that does not answer within
        5 s raises ``RunError``.
    resume : bool, default False
        Reuse the finished scenes of ``OUT.partial/`` (the same study only), or an existing
        complete result of the same study (nothing is recomputed).
    restart : bool, default False
        Discard a checkpoint and overwrite an existing result (of any study) at ``out``.
    batch : int, optional
        Scenes per task, in [1, 1024], as given.  Default: the study's ``batch`` if it sets one
        (made smaller when the study is too small for every worker to get about 4 tasks), else
        tasks sized from the scenes' estimated cost (``sweep.pipeline.execute.size_tasks``: up to
        ~0.5 s of work each, many per worker, longest first; 1 to 1024 scenes).
    progress : bool, default True
        Print what is happening on stderr: the plan, a compile notice when numba must compile,
        and the progress line from ``0/M`` on.
    cluster : str, os.PathLike or dict, optional
        An HPC job queue (sweep.pipeline.cluster, docs/cluster.md): a TOML file with a ``[cluster]`` table,
        or its keys as a dict; overrides the study's own ``[cluster]``.  The scheduler runs in this
        process and the jobs' workers connect to it; excludes ``scheduler``.

    Returns
    -------
    xarray.Dataset
        With ``out``: the written result opened lazily (dask chunks; ``.load()`` reads it all).
        Dimensions are the study's axes; observables dimensionless (units ``"1"``) with
        dimensional twins (Pa, s, m) when the study has ``[scales]``; ``status`` 0 = ok per scene
        (a failed scene is recorded with its ``status`` and ``message``, the others go on);
        global attribute ``failed_scenes``.  The same dataset is written to ``out``.

    Raises
    ------
    RunError
        Bad input (study, ``out``, options, unreachable scheduler, or an existing result or
        checkpoint that would be overwritten: see ``resume``/``restart``); nothing was run or written.
    LostScenes
        Some tasks failed after their retries; no result, the others are in the checkpoint.
    Interrupted
        (a ``KeyboardInterrupt``) Ctrl-C; ``.saved`` of ``.total`` scenes are kept on disk.

    Examples
    --------
    >>> from sweep import run_study
    >>> ds = run_study("studies/smoke.toml", workers=0)  # doctest: +SKIP
    >>> ds.max_s_theta.sel(beta=1.5)  # doctest: +SKIP
    """
    command = (
        f"sweep.run_study({str(study_or_path) if not hasattr(study_or_path, 'scenes') else study_or_path.path!r}, "
        f"out={None if out is None else str(out)!r}, workers={workers!r}, scheduler={scheduler!r}, "
        f"resume={resume!r}, restart={restart!r}, batch={batch!r})"
    )
    options = RunOptions(
        out=out,
        workers=workers,
        scheduler=scheduler,
        resume=resume,
        restart=restart,
        batch=batch,
        progress=progress,
        cluster=cluster,
        command=command,
    )
    ds, _ = run_with_options(study_or_path, options)
    return ds
