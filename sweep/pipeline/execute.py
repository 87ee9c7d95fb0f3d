"""Fan-out of scenes: one task function, two executors (in-process and dask.distributed).

``run_task`` (the study's axes and a run of flat indices in, one ``Batch`` of arrays out) is the
only code that runs on workers; both executors call it (``fan_out_study``), so the serial and the
parallel path compute the same numbers.  The client is the single writer: results come back to
it and go to the checkpoint (``sweep.pipeline.checkpoint``) as they arrive; it keeps none of them.
An HPC job queue (``Dask(jobqueue=...)``, sweep.pipeline.cluster) is one more way to get workers.

Worker processes never see Ctrl-C: a terminal sends SIGINT to its whole foreground process
group, and LocalCluster's workers are in the client's group, so each used to die printing a
KeyboardInterrupt traceback (20-80 lines per interrupt) while the client shut down.  ``Dask``
starts the cluster with SIGINT *blocked* in the calling thread: the event-loop thread it creates,
the threads that spawn workers (also for restarts) and the worker processes inherit the mask (it
survives fork and exec), so only the client's main thread takes the interrupt and stops the
workers itself (``Dask.close(fast=True)``).
"""

from __future__ import annotations

import itertools
import math
import re
import signal
import sys
import threading
import time

import numpy as np

from solver.resolution import cost_hint, uses_quasi_static
from sweep import meta
from sweep import scene as _scene
from sweep.pipeline.checkpoint import pack

TASK_RETRIES = 3  # a task whose worker dies is retried by the scheduler


def _failure(scene, exc: BaseException) -> dict:
    return {
        "status": meta.STATUS_WORDS[meta.STATUS_EXCEPTION],
        "status_code": meta.STATUS_EXCEPTION,
        "message": f"{type(exc).__name__}: {exc}",
        "cells": scene.cells,
        "method": scene.method,
        "grid": scene.grid,
    }


def run_guarded(scene) -> dict:
    """One scene's run_scene dict, its failure caught and recorded (a failing scene never stops the sweep)."""
    t0 = time.perf_counter()
    try:
        return _scene.run_scene(scene)
    except Exception as exc:  # noqa: BLE001 -- any solver error becomes a recorded status
        out = _failure(scene, exc)
        out["wall_s"] = time.perf_counter() - t0
        return out


def run_scenes(scenes) -> list:
    """Scenes -> their run_scene dicts, in order: ``sweep.scene.run_batch`` when the solver offers it,
    else (or if the batch call raises) scene by scene, so that only a failing scene is marked."""
    todo = list(scenes)
    batch = getattr(_scene, "run_batch", None)
    if batch is not None:
        try:
            results = list(batch(todo))
            if len(results) == len(todo):
                return results
        except Exception:  # noqa: BLE001 -- isolate the failing scene below
            pass
    return [run_guarded(s) for s in todo]


def run_task(task):
    """Task body of a study run: (study.scenes, flat indices, checkpoint.Schema) -> checkpoint.Batch.

    The scenes are built here from the study's axes (``sweep.pipeline.study.Scenes``: nothing per scene
    travels to the worker but its index) and the results go back as one array per recorded key
    (not a dict per scene), solved by ``run_scenes``."""
    scenes, idx, schema = task
    return pack(idx, run_scenes(scenes[int(i)] for i in idx), schema)


SOLVER_BUILD = "solver"  # kernels.solve.solve_scene has one build, for every method and fields


def _stepper_kind(method: str) -> str:
    """The build (compiled_kinds) a run of ``method`` needs: the one build of the solver."""
    return SOLVER_BUILD


def compiled_kinds(disp) -> set:
    """The builds of a solver entry point (``{SOLVER_BUILD}`` once compiled, else empty: the solver
    and the paper's loop have one each) loaded in this process or in numba's on-disk cache index
    for this CPU and source.  Reads the index through the dispatcher's own cache object,
    which checks the source stamp and the CPU: an entry counts only if its key equals the one this
    process would look up.  Private numba API: callers treat any exception as "cannot tell"."""

    def kind(sig):
        return SOLVER_BUILD

    kinds = {kind(sig) for sig in disp.overloads}
    cache = disp._cache
    codegen = disp.targetctx.codegen()
    for key in cache._cache_file._load_index():
        if key == cache._index_key(key[0], codegen):
            kinds.add(kind(key[0]))
    return kinds


def kernels_need_compiling(scenes) -> bool:
    """True when ``warm(scenes)`` will compile kernels rather than load them from numba's cache.

    Reads the cache index of the solver entry points (``kernels.solve.solve_scene``, whose cache
    entry holds every kernel it calls, and ``kernels.eulerian.loop.solve_loop`` for grid = "paper")
    through the dispatcher's own cache object, which checks the source stamp and the CPU; an
    entry counts only if its key equals the one this process would look up.  Measured on 2 shared cores: 13 s
    of compilation on a cold cache, 15-64 s for the first explicit-method study (a second
    specialisation), against ~1.4 s to load a warm cache.  Any failure to read the index (a numba
    version with another layout) answers True: the notice is then printed without need, never
    missed.
    """
    try:
        from kernels import solve
        from kernels.eulerian import loop as paper_loop

        need = {(s.grid == "paper", _stepper_kind(s.method)) for s in scenes}
        if any(not paper for paper, _ in need):
            have = compiled_kinds(solve.solve_scene)
            if not {k for paper, k in need if not paper} <= have:
                return True
        if any(paper for paper, _ in need) and not compiled_kinds(paper_loop.solve_loop):
            return True
        return False
    except Exception:  # noqa: BLE001 -- a private numba API; see the docstring
        return True


def warm(scenes) -> None:
    """Compile (or load from cache) the kernels once, in this process, before any fan-out.

    Workers that start together would otherwise race to compile and write the numba cache
    (https://github.com/numba/numba/issues/4807 and /10128).  Compilation depends on argument
    types, not values, so one cheap scene per distinct (method, grid) -- default material, free
    drying, 16 cells -- is enough; the study's own first scene could be slow (small fd_star runs
    long).
    """
    kinds = sorted({(s.method, s.grid) for s in scenes})
    for method, grid in kinds:
        run_guarded(_scene.Scene(fd_star=math.inf, cells=16, rtol=1e-2, method=method, grid=grid))
    if any(m == "auto" and g != "paper" for m, g in kinds):
        run_guarded(_scene.Scene(fd_star=0.5, rtol=1e-2))  # the closed-form quasi-static model (its own kernel)


def fields_kind(method: str) -> str:
    """The build (compiled_kinds) of a fields run of ``method``: the solver's one build."""
    return _stepper_kind(method)


def fields_compiled(method: str = "auto"):
    """The solver's fields build for ``method`` is loaded or in numba's cache: True or False, None
    when that cannot be told (compiled_kinds reads numba internals)."""
    try:
        from kernels import observe, solve

        return fields_kind(method) in compiled_kinds(solve.solve_scene) and bool(compiled_kinds(observe.snapshot_rows))
    except Exception:  # noqa: BLE001 -- numba's cache layout is internal
        return None


def warm_fields(method: str = "auto") -> None:
    """Compile (or load) the fields build of the solver and the snapshot kernel (sweep.analysis.fields):
    one 16-cell free-drying scene with two field times."""
    from sweep.analysis.fields import scene_fields

    scene_fields(_scene.Scene(fd_star=math.inf, cells=16, rtol=1e-2, method=method), [0.0, 1e-6])


def representatives(kinds) -> list:
    """One cheap Scene per (method, grid) pair (``Scenes.kinds()``): what warm and
    kernels_need_compiling look at, without building a study's scenes."""
    return [_scene.Scene(fd_star=math.inf, cells=16, rtol=1e-2, method=m, grid=g) for m, g in kinds]


LOAD_BALANCE = 4  # tasks per worker at least, when the study is small enough to need it


def choose_batch(todo: int, workers: int, study_batch: int | None, explicit: int | None = None) -> int | None:
    """Scenes per task: ``explicit`` (``--batch``) as given, else the study's batch, made smaller
    when that would leave workers idle: at most ceil(todo / (LOAD_BALANCE * workers)), so every
    worker gets ~LOAD_BALANCE tasks and a slow task cannot form a long tail.  (A 2-scene study
    with the default batch of 16 went to one worker while the other idled.)"""
    if explicit is not None:
        return explicit
    if study_batch is None:
        return None  # no batch anywhere: size_tasks sizes the tasks from the scenes' estimated cost
    if todo <= 0 or workers <= 1:
        return study_batch
    return max(1, min(study_batch, math.ceil(todo / (LOAD_BALANCE * workers))))


class Progress:
    """Scenes done, rate and time left, on stderr (a redrawn line on a terminal, else a line every 5 s).

    ``start()`` draws ``done/total`` at once and keeps the line alive from a daemon thread (every
    second on a terminal, every 5 s otherwise) while no result arrives: a long first task (numba
    loading in the workers, a slow scene) no longer looks like a hang.
    """

    def __init__(self, total: int, done: int = 0, stream=None, enabled: bool = True, workers=None):
        """``workers``: for a job-queue run, its Dask executor (``workers_joined()``,
        ``workers_expected``, ``wait_notice``, ``job_errors``): the line then shows the workers that have
        joined, and a line says so once when none has after wait_notice seconds."""
        self.workers = workers
        self._noticed = False
        self._reported_error = False
        self.total, self.done0, self.done = total, done, done
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.period = 1.0 if self.tty else 5.0
        self.t0 = time.monotonic()
        self.last = 0.0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None

    def start(self) -> None:
        self.t0 = time.monotonic()
        self.draw()
        if self.enabled:
            self._thread = threading.Thread(target=self._tick, name="sweep progress", daemon=True)
            self._thread.start()

    def _tick(self) -> None:
        while not self._stop.wait(self.period / 5):
            if time.monotonic() - self.last >= self.period:
                self.draw()

    def _workers_text(self, elapsed: float) -> str:
        """'  workers k/K' for a job-queue run, and once the notice that none has joined."""
        if self.workers is None:
            return ""
        try:
            k = self.workers.workers_joined()
        except Exception:  # noqa: BLE001 -- the scheduler is closing: nothing to show
            return ""
        errors = self.workers.job_errors
        # with no worker yet the run ends on the error (Dask._await_first_worker, one line)
        if errors.first is not None and k > 0 and not self._reported_error:
            self._reported_error = True
            self.stream.write(
                ("\n" if self.tty else "")
                + f"warning: a job could not be started (dask-jobqueue): {errors.first}; the run goes on with "
                "the workers that joined\n"
            )
        if k == 0 and not self._noticed and elapsed >= self.workers.wait_notice:
            self._noticed = True
            states = self.workers.queue_states()
            notice = (
                f"no worker has joined after {_hms(elapsed)}: "
                + (f"the queue holds the jobs ({states})" if states else "the queue holds the jobs or they failed")
                + " (check the queue, e.g. squeue -u $USER, and the jobs' output files); still waiting, Ctrl-C stops"
            )
            self.stream.write(("\n" if self.tty else "") + notice + "\n")
        return f"  workers {k}/{self.workers.workers_expected}"

    def update(self, n: int) -> None:
        self.done += n
        now = time.monotonic()
        if now - self.last >= (0.2 if self.tty else self.period) or self.done == self.total:
            self.draw()

    def draw(self, end: str = "") -> None:
        if not self.enabled:
            return
        with self._lock:
            if self._stop.is_set() and not end:
                return
            now = time.monotonic()
            self.last = now
            el = now - self.t0
            new = self.done - self.done0
            rate = new / el if el > 0 else 0.0
            left = (self.total - self.done) / rate if rate > 0 else math.inf
            width = 24
            fill = int(width * self.done / self.total) if self.total else width
            bar = "#" * fill + "." * (width - fill)
            eta = "?" if math.isinf(left) else _hms(left)
            line = f"[{bar}] {self.done}/{self.total} scenes  {rate:.2f} scenes/s  elapsed {_hms(el)}  left {eta}"
            line += self._workers_text(el)
            if self.tty:
                self.stream.write("\r" + line + end)
            else:
                self.stream.write(line + "\n")
            self.stream.flush()

    def close(self) -> None:
        """Stop the ticker; on a terminal end the redrawn line (what follows starts on a new line)."""
        if self._stop.is_set():
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self.enabled and self.tty:
            self.draw(end="\n")


def _hms(s: float) -> str:
    s = int(round(s))
    h, r = divmod(s, 3600)
    m, s = divmod(r, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s" if m else f"{s}s"


class InProcess:
    """No dask: run the tasks one after another in this process (tests, comparisons, debugging)."""

    name = "in-process"
    nthreads = 1

    def map(self, tasks, on_result, on_lost, fn=run_task):
        for t in tasks:
            on_result(fn(t))

    def close(self, fast: bool = False):
        pass


CONNECT_TIMEOUT = 5.0  # s; a refused or unreachable scheduler used to take 16 s to report
CLOSE_TIMEOUT = 10.0  # s; a bound, not a wait: closing idle workers takes ~0.7 s (several s under load)


class SchedulerError(OSError):
    """The scheduler at ``--scheduler`` cannot be reached."""


def _sigint_blocked():
    """Context: SIGINT blocked in this thread (and in every thread and process it creates meanwhile).

    A no-op outside the main thread (signals are delivered to the main thread only anyway)."""
    import contextlib

    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        return contextlib.nullcontext()

    @contextlib.contextmanager
    def cm():
        # multiprocessing's resource tracker, started on first use, UNBLOCKS SIGINT in the thread
        # that starts it (CPython resource_tracker.ensure_running): start it here, beforehand,
        # or the event-loop thread unblocks itself when the nanny makes its first queue.
        from multiprocessing import resource_tracker

        resource_tracker.ensure_running()
        old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            yield
        finally:
            # a Ctrl-C pressed meanwhile is pending and is delivered here, to this (main) thread
            signal.pthread_sigmask(signal.SIG_SETMASK, old)

    return cm()


class JobsRejected(RuntimeError):
    """The job queue refused the jobs (a submission failed) before any worker joined."""


def job_error_text(err) -> str:
    """One line for a job that could not be started: the queue's own words when dask-jobqueue
    ran its submit command (``sbatch: error: Batch job submission failed: Invalid partition
    name specified``, from the command's stderr), else the exception's type and text."""
    text = str(err)
    m = re.search(r"Exit code: (\d+)\nCommand:\n(\S+).*?\nstderr:\n(.*)", text, re.S)
    if m is not None and m[3].strip():
        cmd = m[2].rsplit("/", 1)[-1]
        text = f"{cmd} exited with status {m[1]}: " + "; ".join(ln.strip() for ln in m[3].splitlines() if ln.strip())
    elif isinstance(err, BaseException):
        text = f"{type(err).__name__}: {err}"
    return " ".join(text.split())[:400]


class JobErrors:
    """What dask-jobqueue logs when a job cannot be started (a rejected submission: sbatch's error,
    a worker command that exits), as one line instead of its tracebacks: the first error.
    Installed on the loggers that carry them (tornado's callback errors, asyncio's unretrieved task
    exceptions, distributed) for a job-queue run, removed at close."""

    LOGGERS = ("tornado.application", "asyncio", "distributed.deploy.spec", "dask_jobqueue")

    def __init__(self):
        import logging

        outer = self

        class _Handler(logging.Handler):
            def emit(self, record):
                exc = record.exc_info[1] if record.exc_info else None
                if outer.first is None:
                    outer.first = job_error_text(exc if exc is not None else record.getMessage())

        self.first = None
        self.handler = _Handler(level=logging.ERROR)
        self.saved = []
        for name in self.LOGGERS:
            log = logging.getLogger(name)
            self.saved.append((log, log.propagate, list(log.handlers)))
            log.handlers = [self.handler]
            log.propagate = False

    def remove(self):
        for log, propagate, handlers in self.saved:
            log.handlers = handlers
            log.propagate = propagate
        self.saved = []


class _HiddenMain:
    """The main module hidden from multiprocessing's spawn while a LocalCluster may start workers.

    A spawned process first runs the parent's main module again (as ``__mp_main__``, found from
    ``__main__.__spec__`` or ``__main__.__file__``), for what its task pickles may refer to.  A
    script calling ``run_study`` at its top level, without ``if __name__ == "__main__":``, would
    so start a cluster inside every worker, which multiprocessing refuses ("Nanny failed to start",
    tracebacks from every worker).  The workers need nothing from the main module (their one task
    is ``run_task``), so both attributes are hidden from the first worker's start to the cluster's
    close (a nanny restarts a dead worker meanwhile), as in an interactive session, which has
    neither.  Nested clusters share one hiding.  Guarded by tests/sweep/test_run.py::
    test_run_study_from_a_script_with_and_without_the_main_guard."""

    _lock = threading.Lock()
    _depth = 0
    _saved: dict = {}

    @classmethod
    def enter(cls) -> None:
        with cls._lock:
            cls._depth += 1
            if cls._depth > 1:
                return
            main = sys.modules.get("__main__")
            if main is None:
                cls._saved = {}
                return
            cls._saved = {k: main.__dict__[k] for k in ("__spec__", "__file__") if k in main.__dict__}
            main.__dict__.pop("__file__", None)
            main.__spec__ = None

    @classmethod
    def leave(cls) -> None:
        with cls._lock:
            cls._depth -= 1
            if cls._depth > 0:
                return
            main = sys.modules.get("__main__")
            if main is not None:
                main.__dict__.update(cls._saved)
            cls._saved = {}


class Dask:
    """dask.distributed: a LocalCluster of worker processes, or an existing scheduler."""

    def __init__(
        self, address: str | None = None, workers: int = 2, window: int | None = None, jobqueue: dict | None = None
    ):
        from distributed import Client, LocalCluster

        self.cluster = None
        self.client = None
        self.local = False
        self.job_errors = None  # a job-queue run's (JobErrors): Progress shows its workers
        self._hides_main = False  # a LocalCluster's, from its start to close() (_HiddenMain)
        expected = None
        with _sigint_blocked():
            if jobqueue is not None:
                # an HPC job queue (sweep.pipeline.cluster): the scheduler runs here, the jobs are submitted now
                # and their workers arrive when the queue starts them; tasks wait for them meanwhile
                from sweep.pipeline import cluster as _cluster

                self.job_errors = JobErrors()
                try:
                    self.cluster = _cluster.start(jobqueue)
                    try:
                        self.client = Client(self.cluster)
                    except BaseException:
                        self.cluster.close()
                        raise
                except BaseException:
                    self.job_errors.remove()  # the loggers as they were: no close() will follow
                    raise
                expected = _cluster.workers_expected(jobqueue)
                self.name = f"dask-jobqueue {_cluster.describe(jobqueue)}"
                self.workers_expected = expected
                self.wait_notice = jobqueue["wait_notice"]
                self.system = jobqueue["system"]
            elif address is None:
                self.local = True
                # Everything on 127.0.0.1: scheduler, workers, and the scheduler's HTTP endpoint
                # (/health, /metrics; it stays up without the dashboard) on a free port, not *:8787.
                # Logs at CRITICAL only: what distributed logs at ERROR here are races of a close
                # (a worker's heartbeat to a scheduler already gone, with a traceback; seen after
                # 1 of 8 interrupts); a lost task and a failed scene are reported by us.
                _HiddenMain.enter()  # left in close(), or here if the cluster cannot start
                self._hides_main = True
                try:
                    self.cluster = LocalCluster(
                        n_workers=workers,
                        threads_per_worker=1,
                        processes=True,
                        host="127.0.0.1",
                        dashboard_address=None,
                        scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
                        worker_dashboard_address=None,
                        silence_logs=50,
                    )
                    try:
                        self.client = Client(self.cluster)
                    except BaseException:
                        self.cluster.close(timeout=CLOSE_TIMEOUT)
                        raise
                except BaseException:
                    self._hides_main = False
                    _HiddenMain.leave()
                    raise
                self.name = f"dask LocalCluster ({workers} worker processes)"
            else:
                import logging

                import dask

                # distributed logs every failed attempt at ERROR level before it gives up
                log = logging.getLogger("distributed")
                level = log.level
                log.setLevel(logging.CRITICAL)
                try:
                    with dask.config.set({"distributed.comm.timeouts.connect": f"{CONNECT_TIMEOUT}s"}):
                        self.client = Client(address, timeout=CONNECT_TIMEOUT)
                except Exception as e:  # noqa: BLE001 -- whatever answers there (or nothing) is no scheduler
                    # a refused port is retried until the timeout; a non-dask server answering the
                    # handshake with garbage ended in a MemoryError ("cannot allocate 3 EiB")
                    why = (
                        f"no answer within {CONNECT_TIMEOUT:g} s"
                        if isinstance(e, (OSError, TimeoutError)) and "timed out" in str(e).lower()
                        else f"{type(e).__name__}: {str(e)[:200]}"
                    )
                    raise SchedulerError(f"cannot connect to the dask scheduler at {address} ({why})") from None
                finally:
                    log.setLevel(level)
                self.name = f"dask scheduler {address}"
        self.nthreads = expected or sum(self.client.nthreads().values()) or 1
        self.window = window or max(4, 3 * self.nthreads)

    def workers_joined(self) -> int:
        """Workers connected to the scheduler now."""
        return len(self.client.nthreads())

    def queue_states(self) -> str:
        """The queue's word on this run's jobs (SLURM: ``job 12 PENDING (BeginTime)``), "" if it cannot say."""
        from sweep.pipeline import cluster as _cluster

        try:
            ids = [j.job_id for j in self.cluster.workers.values() if getattr(j, "job_id", None)]
            return _cluster.job_states(self.system, ids)
        except Exception:  # noqa: BLE001 -- a notice, not a result: nothing to add
            return ""

    def _await_first_worker(self, poll: float = 0.2) -> None:
        """A job-queue run, its first tasks submitted (an adaptive cluster asks for jobs only then):
        return once a worker has joined; JobsRejected if a job could not be started before that
        (the queue refused the submission: no worker will ever come, so the run ends instead of
        waiting for ever).  Later failures (an adaptive cluster's next job) are reported by
        Progress and the run goes on with the workers it has."""
        while not self.workers_joined():
            if self.job_errors.first is not None:
                raise JobsRejected(self.job_errors.first)
            time.sleep(poll)

    def map(self, tasks, on_result, on_lost, fn=run_task):
        from distributed import as_completed

        it = iter(tasks)
        pending = {}  # key -> (future, task)

        def submit(t):
            f = self.client.submit(fn, t, retries=TASK_RETRIES, pure=False)
            pending[f.key] = (f, t)
            return f

        ac = as_completed([submit(t) for t in itertools.islice(it, self.window)])
        try:
            if self.job_errors is not None:
                self._await_first_worker()
            for fut in ac:
                _, task = pending.pop(fut.key)
                try:
                    res = fut.result()
                except Exception as exc:  # noqa: BLE001 -- task lost after retries (not a scene error)
                    on_lost(task, exc)
                else:
                    on_result(res)
                fut.release()
                nxt = next(it, None)
                if nxt is not None:
                    ac.add(submit(nxt))
        except BaseException:
            # Ctrl-C or a writer error: stop the rest, keep what is saved.
            try:
                self.client.cancel([f for f, _ in pending.values()])
            except Exception:  # noqa: BLE001 -- the client may be gone already; the close follows
                pass
            raise

    def close(self, fast: bool = False):
        """Close the client and, if we started it, the cluster.

        ``fast`` (after an interrupt): the workers may be inside a long compiled scene that cannot
        see a cancel, and a nanny waits 4 s (0.8 x its 5 s timeout) for a busy worker before it
        kills it: measured 4.4 s per interrupt.  So all worker processes are killed at once, in
        parallel (``Nanny.kill``, which also keeps the nanny from restarting them: 0.2 s), then
        the cluster closes (~1 s on an idle machine, more under load).  Workers of an external scheduler are
        not ours: their tasks were cancelled and they finish the scene in hand.
        """
        import asyncio
        import contextlib
        import logging

        log = logging.getLogger("distributed")
        level = log.level
        # The scheduler runs in this process and logs what a shutdown entails: at ERROR for a stop
        # by force, e.g. "Couldn't gather keys" for a result that was on its way from a killed
        # worker (seen in 2 of 6 interrupts), and even an orderly close of a dask-jobqueue cluster
        # logged a "Batched Comm Closed" traceback at INFO (seen once in ~10 runs of
        # tests/sweep/test_cluster.py).  Both are the close itself, so not shown; errors of the run
        # are reported by our own messages.
        log.setLevel(logging.CRITICAL)
        try:
            if self.cluster is not None and fast and self.local:
                nannies = list(self.cluster.workers.values())

                async def kill_all():
                    await asyncio.gather(
                        *(n.kill(timeout=0.2, reason="sweep-interrupted") for n in nannies), return_exceptions=True
                    )

                with contextlib.suppress(Exception):
                    self.cluster.sync(kill_all)
            try:
                if self.client is not None:
                    with contextlib.suppress(Exception):
                        self.client.close(timeout=CLOSE_TIMEOUT)
            finally:
                if self.cluster is not None:
                    with contextlib.suppress(Exception):
                        self.cluster.close(timeout=CLOSE_TIMEOUT)
        finally:
            log.setLevel(level)
            if self.job_errors is not None:
                self.job_errors.remove()
            if self._hides_main:
                self._hides_main = False  # once: close() may be called again
                _HiddenMain.leave()


SAMPLES = 4  # scenes per task whose cost_hint orders the tasks (cost_hint takes ~16 us a scene)


def make_tasks(scenes, todo, batch: int) -> list:
    """The flat indices ``todo`` (sorted) cut into tasks of ``batch`` consecutive ones, longest first.

    A task is a sorted run of the flat order, so the checkpoint's records each cover a narrow
    range of indices (the assembly reads a block of the result from few records).  Tasks are
    ordered by the summed cost_hint of SAMPLES scenes spread over each (LPT on tasks; every scene
    when batch <= SAMPLES, i.e. the per-scene order for batch 1), so that
    the expensive fast-drying scenes still start first: ~0.07 s for 1e6 scenes in 977 tasks,
    against 16 s for a cost_hint per scene (and a Scene object each, ~0.5 KB)."""
    todo = np.sort(np.asarray(todo, dtype=np.int64))
    tasks = [todo[k : k + batch] for k in range(0, len(todo), batch)]
    cost = np.empty(len(tasks))
    for k, t in enumerate(tasks):
        pos = np.unique(np.linspace(0, len(t) - 1, min(SAMPLES, len(t))).round().astype(np.int64))
        cost[k] = len(t) * np.mean([cost_hint(scenes[int(t[p])]) for p in pos])
    return [tasks[k] for k in np.argsort(-cost, kind="stable")]


# Task sizing when neither the study nor --batch gives a batch (size_tasks).  The estimate of a
# scene's work: solver.resolution.cost_hint (its finest grids, squared) times SECONDS_PER_COST, or
# QUASI_STATIC_SECONDS where the closed-form quasi-static model answers (cost_hint does not see
# that shortcut, which is ~2000 times cheaper).  Both measured on one core of the development
# machine (docs/scaling.md, "Task sizing"); a factor of a few off only moves the task length
# within the range aimed at.
SECONDS_PER_COST = 3e-6  # s per cost_hint unit: 1.9e-6 .. 4.7e-6 over F_d* 1e1 .. 1e7 at rtol 1e-2, 1e-3
QUASI_STATIC_SECONDS = 1e-4  # s per closed-form scene (0.09-0.13 ms measured)
# TASK_SECONDS and TASKS_PER_WORKER: the fracture map's makespan on 2, 4 and 16 workers, simulated
# from its measured scene times, is within 0.5 % / 5 % of batch = 4's (docs/scaling.md)
TASK_SECONDS = 0.5  # the longest task aimed at: a lost or late task costs at most about this much
TASKS_PER_WORKER = 32  # at least, while the tasks are shorter than TASK_SECONDS: a short tail
MAX_TASK = 1024  # scenes per task at most (as study.batch): the checkpoint's records stay small
EXACT_UP_TO = 2048  # scenes whose cost is estimated one by one (~0.1-0.25 ms each); beyond, sampled
SAMPLE_BLOCKS = 1024  # blocks of consecutive scenes, SAMPLES estimated per block, beyond EXACT_UP_TO


def scene_seconds(scene) -> float:
    """Estimated seconds of one core for a scene (see SECONDS_PER_COST)."""
    if uses_quasi_static(scene):
        return QUASI_STATIC_SECONDS
    return SECONDS_PER_COST * cost_hint(scene)


def estimated_seconds(scenes, todo) -> np.ndarray:
    """scene_seconds of ``scenes[i]`` for i in ``todo`` (sorted): each scene up to EXACT_UP_TO
    scenes, else the mean of SAMPLES scenes spread over each of SAMPLE_BLOCKS blocks of consecutive
    ones (~4,000 estimates, ~0.5-1 s, for any size: a scene's estimate takes ~0.1-0.25 ms)."""
    n = len(todo)
    if n <= EXACT_UP_TO:
        return np.array([scene_seconds(scenes[int(i)]) for i in todo], dtype=float)
    est = np.empty(n)
    edges = np.linspace(0, n, SAMPLE_BLOCKS + 1).round().astype(np.int64)
    for a, b in zip(edges[:-1], edges[1:]):
        if b > a:
            pos = np.unique(np.linspace(a, b - 1, SAMPLES).round().astype(np.int64))
            est[a:b] = np.mean([scene_seconds(scenes[int(todo[p])]) for p in pos])
    return est


def size_tasks(scenes, todo, workers: int):
    """Tasks sized from the scenes' estimated cost, longest first: (tasks, seconds aimed at per task).

    Each task is a run of consecutive indices of ``todo`` (sorted, as make_tasks) holding about
    ``target`` seconds of estimated work, where target = min(TASK_SECONDS, total work /
    (TASKS_PER_WORKER x workers)): a cheap study gets long tasks (1024 closed-form scenes, ~0.1 s),
    an expensive one a scene per task, and every worker has many tasks, so that none idles while
    another finishes a long tail.  A scene longer than target is a task of its own; no task
    holds more than MAX_TASK scenes.  Ordered by estimated cost, longest first (LPT)."""
    todo = np.sort(np.asarray(todo, dtype=np.int64))
    if not len(todo):
        return [], 0.0
    est = estimated_seconds(scenes, todo)
    target = min(TASK_SECONDS, float(est.sum()) / (TASKS_PER_WORKER * max(1, workers)))
    # a scene fills est/target of a task, and at least 1/MAX_TASK of one; a task is the scenes that
    # start within one unit of the running sum (so it holds <= MAX_TASK scenes and <= target
    # seconds but for its last scene)
    fill = np.maximum(est / target, 1.0 / MAX_TASK) if target > 0 else np.ones(len(todo))
    tid = np.floor(np.cumsum(fill) - fill + 1e-9).astype(np.int64)
    bounds = np.concatenate(([0], np.flatnonzero(np.diff(tid)) + 1, [len(todo)]))
    tasks = [todo[a:b] for a, b in zip(bounds[:-1], bounds[1:])]
    cost = np.add.reduceat(est, bounds[:-1])
    order = np.argsort(-cost, kind="stable")
    return [tasks[k] for k in order], target


def fan_out_study(scenes, todo, batch, executor, schema, on_batch, progress=None, tasks=None):
    """Run the study's scenes ``scenes[i]`` for i in ``todo`` in tasks of ``batch`` (``make_tasks``),
    or, batch None, in tasks sized by their estimated cost (``size_tasks``), or in ``tasks`` (a list
    of index arrays, as those make); ``on_batch(checkpoint.Batch)`` in the client for every
    finished task.  Returns lost indices.

    The study's path (sweep.run_study): a task is (scenes, indices, schema), its result a Batch of
    arrays; the client handles one Batch at a time and keeps nothing once on_batch returns."""
    lost = []

    def got(b):
        on_batch(b)
        if progress is not None:
            progress.update(len(b))

    def gone(task, exc):
        lost.extend(int(i) for i in task[1])
        print(
            f"\nwarning: a task of {len(task[1])} scenes was lost after {TASK_RETRIES} retries "
            f"({type(exc).__name__}: {exc}); rerun with --resume to compute them",
            file=sys.stderr,
        )

    if tasks is None:
        tasks = make_tasks(scenes, todo, batch) if batch is not None else size_tasks(scenes, todo, executor.nthreads)[0]
    work = ((scenes, idx, schema) for idx in tasks)
    executor.map(work, got, gone, fn=run_task)
    return lost
