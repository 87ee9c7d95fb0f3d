"""Helpers for tests of the sweep layer (small studies, result comparison, real dask processes)."""
from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import xarray as xr

from . import meta

REPO = Path(__file__).resolve().parent.parent

SMALL_STUDY = """\
[study]
title = "test study"
kind = "{kind}"
batch = {batch}

[scene]
mu0 = 0.0
mu = -5e3

[tolerance]
rtol = {rtol}
{cells_line}
{tolerance_extra}

[axes]
{axes}

[scales]
a_d = 0.76e-3
k0 = 8.0e-20
eta = 1e-3
T = 295.0
Omega_f = 2.99e-29
kB = 1.38e-23
source = "Bertrand et al. 2016"

[fracture]
stresses_pa = [1e4, 1e5]
source = "test"
"""


def write_study(path, axes='fd_star = [1e4, 1e5, inf]\nbeta = [1.5, 1.85]', *, kind="fracture_map", batch=2,
                rtol=1e-2, cells=24, tolerance_extra="") -> Path:
    """A small study file; cells=None leaves the grid to the solver (or to an axis)."""
    path = Path(path)
    cells_line = "" if cells is None else f"cells = {cells}"
    path.write_text(SMALL_STUDY.format(axes=axes, kind=kind, batch=batch, rtol=rtol, cells_line=cells_line,
                                       tolerance_extra=tolerance_extra))
    return path


def comparable(ds: xr.Dataset) -> xr.Dataset:
    """The dataset without what legitimately differs between runs (wall time, history, executor).

    ``git_commit`` is dropped too: it gains "-dirty" when someone edits the tree mid-test.
    """
    out = ds.drop_vars([v for v in meta.VOLATILE_VARS if v in ds.variables])
    out.attrs = {k: v for k, v in ds.attrs.items() if k not in meta.VOLATILE_ATTRS + ("git_commit",)}
    return out


def open_result(path) -> xr.Dataset:
    with xr.open_dataset(path) as ds:
        return ds.load()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def sweep_cmd(*args) -> list:
    return [sys.executable, "-m", "sweep", *map(str, args)]


def dask_cmd(*args) -> list:
    exe = Path(sys.executable).parent / "dask"
    return [str(exe), *args] if exe.exists() else [sys.executable, "-m", "dask", *args]


def _stop(proc: subprocess.Popen, grace: float = 5.0) -> None:
    if proc.poll() is not None:
        return
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(grace)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(grace)


@contextlib.contextmanager
def dask_processes(n_workers=2, nanny=True, log_dir=None):
    """A real scheduler and ``n_workers`` worker processes on 127.0.0.1; yields (address, workers).

    Every process is stopped by its own pid in ``finally``.
    """
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    log_dir = Path(log_dir or ".")
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    procs = []
    try:
        sched = subprocess.Popen(
            dask_cmd("scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard",
                     "--dashboard-address", "127.0.0.1:0"),  # its HTTP endpoint stays up: keep it local
            stdout=subprocess.DEVNULL, stderr=open(log_dir / "scheduler.log", "w"), cwd=REPO, env=env)
        procs.append(sched)
        workers = []
        for k in range(n_workers):
            args = ["worker", address, "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1",
                    "--dashboard-address", "127.0.0.1:0", "--name", f"w{k}"]
            if not nanny:
                args.append("--no-nanny")
            w = subprocess.Popen(dask_cmd(*args), stdout=subprocess.DEVNULL,
                                 stderr=open(log_dir / f"worker{k}.log", "w"), cwd=REPO, env=env)
            procs.append(w)
            workers.append(w)
        from distributed import Client

        with Client(address, timeout=60) as c:
            c.wait_for_workers(n_workers, timeout=60)
        yield address, workers
    finally:
        for p in reversed(procs):
            _stop(p)


def wait_for_lines(path, n, proc, timeout=60.0) -> int:
    """Wait until ``path`` holds at least ``n`` complete lines (or ``proc`` exits); returns the count."""
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < timeout:
        if path.exists():
            k = path.read_bytes().count(b"\n")
            if k >= n:
                return k
        if proc.poll() is not None:
            return k
        time.sleep(0.02)
    return k
