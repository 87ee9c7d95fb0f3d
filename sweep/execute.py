"""Fan-out of scenes: one task function, two executors (in-process and dask.distributed).

``run_chunk`` is the only code that runs on workers; both executors call it, so the serial
and the parallel path compute the same numbers.  The client is the single writer: results
come back to it and go to the checkpoint (``sweep.checkpoint``) as they arrive.
"""
from __future__ import annotations

import itertools
import math
import sys
import time

import numpy as np

from solver.resolution import cost_hint

from . import meta
from . import scene as _scene

TASK_RETRIES = 3   # a task whose worker dies is retried by the scheduler


def _plain(x):
    """run_scene output -> plain Python (JSON-able, picklable, bit-exact floats)."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_plain(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


def _failure(scene, exc: BaseException) -> dict:
    return {"status": meta.STATUS_WORDS[meta.STATUS_EXCEPTION], "status_code": meta.STATUS_EXCEPTION,
            "message": f"{type(exc).__name__}: {exc}", "cells": scene.cells, "method": scene.method,
            "grid": scene.grid}


def run_one(scene) -> dict:
    """One scene, its failure caught and recorded (a failing scene never stops the sweep)."""
    t0 = time.perf_counter()
    try:
        return _plain(_scene.run_scene(scene))
    except Exception as exc:  # noqa: BLE001 -- any solver error becomes a recorded status
        out = _failure(scene, exc)
        out["wall_s"] = time.perf_counter() - t0
        return out


def run_chunk(chunk):
    """Task body: [(flat index, Scene), ...] -> [(flat index, result dict), ...].

    Uses ``sweep.scene.run_batch`` when the solver offers it; if the batch call raises, the
    chunk is redone scene by scene so that only the failing scene is marked.
    """
    scenes = [s for _, s in chunk]
    batch = getattr(_scene, "run_batch", None)
    if batch is not None:
        try:
            results = [_plain(r) for r in batch(scenes)]
            if len(results) == len(scenes):
                return [(i, r) for (i, _), r in zip(chunk, results)]
        except Exception:  # noqa: BLE001 -- isolate the failing scene below
            pass
    return [(i, run_one(s)) for i, s in chunk]


def warm(scenes) -> None:
    """Compile (or load from cache) the kernels once, in this process, before any fan-out.

    Workers that start together would otherwise race to compile and write the numba cache
    (numba #4807, #10128).  Compilation depends on argument types, not values, so one cheap
    scene per distinct (method, grid) -- default material, free drying, 16 cells -- is enough;
    the study's own first scene could be slow (small fd_star runs long).
    """
    for method, grid in sorted({(s.method, s.grid) for s in scenes}):
        run_one(_scene.Scene(fd_star=math.inf, cells=16, rtol=1e-2, method=method, grid=grid))


def chunks_of(items, size):
    it = iter(items)
    while True:
        c = list(itertools.islice(it, size))
        if not c:
            return
        yield c


class Progress:
    """Scenes done, rate and time left, on stderr (a redrawn line on a terminal, else every 5 s)."""

    def __init__(self, total: int, done: int = 0, stream=None, enabled: bool = True):
        self.total, self.done0, self.done = total, done, done
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.monotonic()
        self.last = 0.0

    def update(self, n: int) -> None:
        self.done += n
        now = time.monotonic()
        if now - self.last >= (0.2 if self.tty else 5.0) or self.done == self.total:
            self.last = now
            self.draw()

    def draw(self, end: str = "") -> None:
        if not self.enabled:
            return
        el = time.monotonic() - self.t0
        new = self.done - self.done0
        rate = new / el if el > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        width = 24
        fill = int(width * self.done / self.total) if self.total else width
        bar = "#" * fill + "." * (width - fill)
        eta = "?" if math.isinf(left) else _hms(left)
        line = (f"[{bar}] {self.done}/{self.total} scenes  {rate:.2f} scenes/s  "
                f"elapsed {_hms(el)}  left {eta}")
        if self.tty:
            self.stream.write("\r" + line + end)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self) -> None:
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

    def map(self, chunks, on_result, on_lost):
        for c in chunks:
            on_result(run_chunk(c))

    def close(self):
        pass


class Dask:
    """dask.distributed: a LocalCluster of worker processes, or an existing scheduler."""

    def __init__(self, address: str | None = None, workers: int = 2, window: int | None = None):
        from distributed import Client, LocalCluster

        self.cluster = None
        if address is None:
            # Everything on 127.0.0.1: scheduler, workers, and the scheduler's HTTP endpoint
            # (/health, /metrics; it stays up without the dashboard) on a free port, not *:8787.
            self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address=None,
                                        scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
                                        worker_dashboard_address=None, silence_logs=40)
            self.client = Client(self.cluster)
            self.name = f"dask LocalCluster ({workers} worker processes)"
        else:
            self.client = Client(address, timeout=15)
            self.name = f"dask scheduler {address}"
        nthreads = sum(self.client.nthreads().values()) or 1
        self.window = window or max(4, 3 * nthreads)

    def map(self, chunks, on_result, on_lost):
        from distributed import as_completed

        it = iter(chunks)
        pending = {}   # key -> (future, chunk)

        def submit(c):
            f = self.client.submit(run_chunk, c, retries=TASK_RETRIES, pure=False)
            pending[f.key] = (f, c)
            return f

        ac = as_completed([submit(c) for c in itertools.islice(it, self.window)])
        try:
            for fut in ac:
                _, chunk = pending.pop(fut.key)
                try:
                    res = fut.result()
                except Exception as exc:  # noqa: BLE001 -- task lost after retries (not a scene error)
                    on_lost(chunk, exc)
                else:
                    on_result(res)
                fut.release()
                nxt = next(it, None)
                if nxt is not None:
                    ac.add(submit(nxt))
        except BaseException:
            # Ctrl-C or a writer error: stop the rest, keep what is saved.
            self.client.cancel([f for f, _ in pending.values()])
            raise

    def close(self):
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()


def run_study(scenes, todo, batch, executor, on_results, progress=None):
    """Run ``scenes[i]`` for i in ``todo`` in tasks of ``batch`` scenes; returns lost indices.

    ``on_results([(i, result), ...])`` is called in the client for every finished task.
    """
    lost = []

    def got(pairs):
        on_results(pairs)
        if progress is not None:
            progress.update(len(pairs))

    def gone(chunk, exc):
        lost.extend(i for i, _ in chunk)
        print(f"\nwarning: a task of {len(chunk)} scenes was lost after {TASK_RETRIES} retries "
              f"({type(exc).__name__}: {exc}); rerun with --resume to compute them", file=sys.stderr)

    # longest first (LPT): the expensive fast-drying scenes start at once instead of forming the tail
    order = sorted(todo, key=lambda i: -cost_hint(scenes[i]))
    work = ((i, scenes[i]) for i in order)
    executor.map(chunks_of(work, batch), got, gone)
    return lost
