"""A study file -> a labelled result: ``sweep.run_study`` and ``python -m sweep run`` (one code path).

Exit status of ``python -m sweep run`` (the CLI-wide policy):

- 0: every scene ok; the result is written (or, with ``--resume``, an existing complete result of
  the same study is reused).
- 2: bad input, reported in one line before any work; nothing is run, written or overwritten.
  That covers the study file, ``--out`` (suffix, a directory, a place that cannot be created or
  written), the flags, the ``--scheduler`` address and a scheduler that cannot be reached, a
  ``[cluster]`` (the study's or ``--cluster FILE.toml``) that is malformed or whose queue's submit
  command is not on PATH, and an existing result or checkpoint this run would overwrite (below).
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
import math
import os
import re
import shlex
import signal
import sys
import tempfile
import threading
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


def _run(study_or_path, out, *, workers, scheduler, resume, restart, batch, progress, command, log, cluster=None):
    """Returns (dataset, reused); see run_study."""
    st = {"total": None, "store": None, "written": False}
    sig = _Signals()
    with sig:
        try:
            return _steps(
                st,
                sig,
                study_or_path,
                out,
                workers=workers,
                scheduler=scheduler,
                resume=resume,
                restart=restart,
                batch=batch,
                progress=progress,
                command=command,
                log=log,
                cluster=cluster,
            )
        except KeyboardInterrupt:
            store = st["store"]
            saved = st["total"] if st["written"] else (store.count if store is not None else 0)
            raise Interrupted(saved, st["total"]) from None
        finally:
            store = st["store"]
            if store is not None and not st["written"]:
                with sig.shielded():
                    if store.created and not store.count:
                        store.remove()  # a run that computed nothing leaves nothing
                    else:
                        store.close()


def _cluster_config(cluster, study):
    """The [cluster] to run on: ``cluster`` (--cluster FILE.toml, or a dict) over the study's own; None."""
    from sweep.pipeline.cluster import ClusterError, load_cluster_file, parse_cluster

    if cluster is None:
        return study.cluster
    try:
        return parse_cluster(cluster) if isinstance(cluster, dict) else load_cluster_file(cluster)
    except ClusterError as e:
        raise RunError(str(e)) from None


def _steps(
    st, sig, study_or_path, out, *, workers, scheduler, resume, restart, batch, progress, command, log, cluster=None
):
    from sweep.pipeline.study import Study, StudyError, load_study

    # -- everything that can be refused is refused here, before any work (and before the heavy
    # imports: a refusal takes ~0.3 s, not the ~1.5 s of xarray, netCDF4, numba and git)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise RunError(f"--workers must be a whole number >= 0 (0 = in-process, no dask), got {workers!r}")
    if batch is not None and (isinstance(batch, bool) or not isinstance(batch, int) or not 1 <= batch <= MAX_BATCH):
        raise RunError(f"--batch must be a whole number in [1, {MAX_BATCH}] (scenes per task), got {batch!r}")
    if resume and restart:
        raise RunError("--resume and --restart exclude each other")
    if scheduler is not None:
        scheduler = check_scheduler(scheduler)
    if out is None and (resume or restart):
        raise RunError("--resume and --restart need an output file (out)")
    out = None if out is None else check_out(out)
    if isinstance(study_or_path, Study):
        study = study_or_path
    else:
        try:
            study = load_study(study_or_path)
        except StudyError as e:
            raise RunError(f"{study_or_path}: {e}") from None
    jobqueue = _cluster_config(cluster, study)
    if jobqueue is not None:
        if scheduler is not None:
            raise RunError(
                "--scheduler and a [cluster] (the study's, or --cluster) exclude each other: the job "
                "queue's scheduler runs here"
            )
        from sweep.pipeline.cluster import ClusterError, check_submit

        try:
            check_submit(jobqueue)
        except ClusterError as e:
            raise RunError(str(e)) from None
    m = st["total"] = len(study.scenes)
    plan = "new" if out is None else _plan_existing(out, study, resume, restart)

    import numpy as np

    from sweep.pipeline import stages
    from sweep.pipeline.checkpoint import Checkpoint, CheckpointError, Memory
    from sweep.pipeline.execute import (
        Dask,
        InProcess,
        Progress,
        SchedulerError,
        choose_batch,
        fan_out_study,
        kernels_need_compiling,
        representatives,
        warm,
    )
    from sweep.pipeline.result import provenance, write_atomic

    header = {
        "study_hash": study.hash,
        "study_file": str(study.path),
        "title": study.title,
        "scenes": m,
        "normalised_study": study.normalised(),
        **provenance(),
    }

    if plan == "reuse":
        import xarray as xr

        ds = xr.open_dataset(out, engine="netcdf4", chunks={})  # lazily: a million scenes stay on disk
        _note(log, f"reused {m} of {m} scenes: {out} is complete")
        _commit_warning(log, {"git_commit": ds.attrs.get("git_commit")}, header, "result")
        return ds, True

    # -- the work
    with sig.critical():
        try:
            store = st["store"] = (
                Memory(m) if out is None else Checkpoint(out, header, resume=resume, restart=restart, total=m)
            )
        except CheckpointError as e:
            raise RunError(str(e)) from None
    done = store.done[:m]
    if resume:
        _note(log, f"reused {int(done.sum())} of {m} scenes")
        _commit_warning(log, store.old_header, header, "checkpoint")
    todo = np.flatnonzero(~done)
    executor = None
    if len(todo):
        stopping = True  # until the fan-out returns; then the workers are idle and close gently
        try:
            with sig.critical():
                try:
                    executor = (
                        Dask(jobqueue=jobqueue)
                        if jobqueue is not None
                        else InProcess()
                        if scheduler is None and workers == 0
                        else Dask(address=scheduler)
                        if scheduler
                        else Dask(workers=workers)
                    )
                except SchedulerError as e:
                    raise RunError(f"--scheduler: {e}") from None
            nb = choose_batch(len(todo), executor.nthreads, study.batch, batch)
            if progress:
                # printed once the executor is up, so that a scheduler that cannot be reached is one
                # line on stderr like any other refusal (the LocalCluster starts in ~1-3 s)
                n = executor.nthreads
                _note(
                    log,
                    f"{study.title}: {len(todo)} scenes to run ({m} in the study) on {executor.name}, "
                    f"{nb} per task ({math.ceil(len(todo) / nb)} tasks for {n} worker{'s' if n != 1 else ''})",
                )
            reps = representatives(study.scenes.kinds())
            if progress and kernels_need_compiling(reps):
                _note(log, "compiling kernels (first run only, ~20 s)")
            warm(reps)
            bar = Progress(
                m,
                m - len(todo),
                stream=log,
                enabled=progress,
                workers=executor if getattr(executor, "job_errors", None) is not None else None,
            )
            bar.start()
            schema = stages.schema(study)

            def save(b):
                with sig.critical():
                    store.append(b)

            try:
                lost = fan_out_study(study.scenes, todo, nb, executor, schema, save, bar)
            finally:
                bar.close()
            stopping = False
        finally:
            if executor is not None:
                with sig.critical():
                    executor.close(fast=stopping)
        if lost:
            raise LostScenes(len(lost), store.count, m, store.dir)
    info = {"command": command, "executor": executor.name if executor else "reused"}
    reader = store.reader()
    try:
        ds = stages.from_reader(study, reader, info)
        if out is None:
            ds = _in_memory(ds)
        else:
            with sig.critical():
                write_atomic(ds, out)
                store.remove()
                st["written"] = True
    finally:
        reader.close()
    if out is not None:
        import xarray as xr

        ds = xr.open_dataset(out, engine="netcdf4", chunks={})  # lazily: a million scenes stay on disk
    return ds, False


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
    """Run every scene of a study and return the labelled result; the code path of ``python -m sweep run``.

    Parameters
    ----------
    study_or_path : str, os.PathLike or sweep.pipeline.study.Study
        A study TOML file (see ``studies/`` and the README, "Studies") or a loaded ``Study``.
    out : str or os.PathLike, optional
        The netCDF4 result file (must end in ``.nc``).  Finished scenes are checkpointed as they
        arrive in ``OUT.partial/`` (removed once the result is written).  Default None: nothing is
        written, the scenes are kept in memory only.
    workers : int, default 2
        Worker processes of a local dask cluster (127.0.0.1 only); 0 runs in this process, no
        dask.  Ignored when ``scheduler`` is given.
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
        Scenes per task, in [1, 1024].  Default: the study's ``batch`` (16 unless the study sets
        it), made smaller when the study is too small for every worker to get about 4 tasks.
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
    """
    command = (
        f"sweep.run_study({str(study_or_path) if not hasattr(study_or_path, 'scenes') else study_or_path.path!r}, "
        f"out={None if out is None else str(out)!r}, workers={workers!r}, scheduler={scheduler!r}, "
        f"resume={resume!r}, restart={restart!r}, batch={batch!r})"
    )
    ds, _ = _run(
        study_or_path,
        out,
        workers=workers,
        scheduler=scheduler,
        resume=resume,
        restart=restart,
        batch=batch,
        progress=progress,
        command=command,
        log=sys.stderr,
        cluster=cluster,
    )
    return ds


def cli_run(args) -> int:
    """``python -m sweep run``: run_study with the command line's options; the exit status above."""
    from sweep.cli.args import InputError

    if args.workers is not None and args.scheduler:
        raise InputError("--workers and --scheduler exclude each other (the scheduler's cluster has its workers)")
    cluster = getattr(args, "cluster", None)
    if cluster is not None and (args.workers is not None or args.scheduler):
        raise InputError(
            "--cluster excludes --workers and --scheduler; give one of them (the job queue's jobs are the workers)"
        )
    command = "python -m sweep " + " ".join(shlex.quote(a) for a in args.argv)
    try:
        ds, reused = _run(
            args.study,
            args.out,
            workers=2 if args.workers is None else args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            restart=args.restart,
            batch=args.batch,
            progress=not args.quiet,
            command=command,
            log=sys.stderr,
            cluster=cluster,
        )
    except RunError as e:
        raise InputError(str(e)) from None
    except Interrupted as e:
        print(str(e), file=sys.stderr)
        return 130
    except LostScenes as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    m = int(ds.attrs["scenes"])
    failed = int(ds.attrs["failed_scenes"])
    if not reused:
        print(
            f"wrote {args.out}: {m} scenes" + (f", {failed} failed (see variables status, message)" if failed else ""),
            file=sys.stderr,
        )
    elif failed:
        print(f"{args.out}: {failed} of {m} scenes failed (see variables status, message)", file=sys.stderr)
    return 3 if failed else 0


def cli_cluster_script(args) -> int:
    """``python -m sweep cluster-script STUDY [--cluster FILE.toml]``: print the job script that
    ``run`` would submit (dask-jobqueue's, for the study's [cluster] or FILE's), start nothing."""
    from sweep.cli.args import InputError
    from sweep.pipeline.cluster import describe, job_script
    from sweep.pipeline.study import StudyError, load_study

    try:
        study = load_study(args.study)
    except StudyError as e:
        raise InputError(f"{args.study}: {e}") from None
    try:
        c = _cluster_config(args.cluster, study)
    except RunError as e:
        raise InputError(str(e)) from None
    if c is None:
        raise InputError(
            f"{args.study} has no [cluster] section and no --cluster FILE.toml was given; add a "
            "[cluster] table (system, cores, memory, walltime, ...: docs/cluster.md)"
        )
    print(
        f"# {describe(c)}: the job script dask-jobqueue submits for {args.study} (SCHEDULER-ADDRESS and the "
        "worker name are filled in at submission)"
    )
    print(job_script(c), end="")
    return 0
