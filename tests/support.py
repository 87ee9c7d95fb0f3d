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

from sweep import meta

REPO = Path(__file__).resolve().parent.parent

# The scalar observables that every solve of a scene reports (run_scene, the reference path, a
# protocol, a point of a study): the radii, the stress peak and where it is, the crossover, the
# event times and the drying flux; tests compare two results key by key over them.
SCENE_SCALARS = (
    "a0",
    "a_eq",
    "a_final",
    "t_final",
    "max_s_theta",
    "t_max_s_theta",
    "r_max_s_theta",
    "t_crossover",
    "t50",
    "t90",
    "t99",
    "fd_initial",
    "fd_max",
)

SMALL_STUDY = """\
[study]
title = "test study"
kind = "{kind}"
{batch_line}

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


def write_study(
    path,
    axes="fd_star = [1e4, 1e5, inf]\nbeta = [1.5, 1.85]",
    *,
    kind="fracture_map",
    batch=2,
    rtol=1e-2,
    cells=24,
    tolerance_extra="",
) -> Path:
    """A small study file; cells=None leaves the grid to the solver (or to an axis), batch=None
    the tasks to the run (sized from the scenes' estimated cost)."""
    path = Path(path)
    cells_line = "" if cells is None else f"cells = {cells}"
    path.write_text(
        SMALL_STUDY.format(
            axes=axes,
            kind=kind,
            batch_line="" if batch is None else f"batch = {batch}",
            rtol=rtol,
            cells_line=cells_line,
            tolerance_extra=tolerance_extra,
        )
    )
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


@contextlib.contextmanager
def sweep_run(study, out, *options, cwd=REPO, group=False, **popen):
    """``python -m sweep run STUDY --out OUT OPTIONS...`` as a child process for the block
    (``popen``: subprocess.Popen's keywords; ``group``: a session of its own, so that a kill
    reaches every process of the run).  A run still going when the block is left (a failed
    assertion) is killed -- its whole process group with ``group`` -- and reaped."""
    p = subprocess.Popen(sweep_cmd("run", study, "--out", out, *options), cwd=cwd, start_new_session=group, **popen)
    try:
        yield p
    finally:
        if p.poll() is None:
            if group:
                os.killpg(p.pid, signal.SIGKILL)
            else:
                p.kill()
            p.communicate()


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
            dask_cmd(
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--no-dashboard",
                "--dashboard-address",
                "127.0.0.1:0",
            ),  # its HTTP endpoint stays up: keep it local
            stdout=subprocess.DEVNULL,
            stderr=open(log_dir / "scheduler.log", "w"),
            cwd=REPO,
            env=env,
        )
        procs.append(sched)
        workers = []
        for k in range(n_workers):
            args = [
                "worker",
                address,
                "--nthreads",
                "1",
                "--no-dashboard",
                "--host",
                "127.0.0.1",
                "--dashboard-address",
                "127.0.0.1:0",
                "--name",
                f"w{k}",
            ]
            if not nanny:
                args.append("--no-nanny")
            w = subprocess.Popen(
                dask_cmd(*args),
                stdout=subprocess.DEVNULL,
                stderr=open(log_dir / f"worker{k}.log", "w"),
                cwd=REPO,
                env=env,
            )
            procs.append(w)
            workers.append(w)
        from distributed import Client

        with Client(address, timeout=60) as c:
            c.wait_for_workers(n_workers, timeout=60)
        yield address, workers
    finally:
        for p in reversed(procs):
            _stop(p)


def fail_one_scene(monkeypatch, beta=1.85, fd_star=1e5) -> None:
    """A failing point of a sweep: sweep.scene.run_scene raises FloatingPointError for the scene
    at (beta, fd_star) (one scene of write_study's default axes) and solves every other."""
    from sweep import scene as scene_mod

    real = scene_mod.run_scene

    def flaky(scene):
        if scene.beta == beta and scene.fd_star == fd_star:
            raise FloatingPointError("synthetic failure")
        return real(scene)

    monkeypatch.setattr(scene_mod, "run_scene", flaky)


def wait_for_saved(out, n, proc, timeout=60.0) -> int:
    """Wait until the checkpoint of the result ``out`` holds at least ``n`` finished scenes (or
    ``proc`` exits); returns the count (sweep.pipeline.checkpoint.peek)."""
    from sweep.pipeline.checkpoint import peek

    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < timeout:
        k = peek(out)[1]
        if k >= n:
            return k
        if proc.poll() is not None:
            return k
        time.sleep(0.02)
    return k


# --- CLI bad-input checks (tests/cli/test_bad_input.py; other commands add rows in their files) ---


def snapshot(root) -> dict:
    """{relative path: (size, mtime_ns, sha256)} of every file under root (a directory), for
    "nothing was written": compare the snapshots before and after a command."""
    import hashlib

    root = Path(root)
    out = {}
    for p in sorted(root.rglob("*")):
        if p.is_file():
            st = p.stat()
            out[str(p.relative_to(root))] = (st.st_size, st.st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
    return out


def assert_bad_input(argv, expected, cwd, timeout=120.0, env=None) -> str:
    """Run ``python -m sweep *argv`` (the gelsweep command) in ``cwd`` (a real process) and assert the bad-input
    contract: exit status 2, nothing on stdout, exactly one stderr line of the form
    ``gelsweep[ <command>]: error: <what is wrong>; <what is allowed>`` that contains
    ``expected``, no traceback, and no file under ``cwd`` created, changed or removed.
    ``env``: variables set (over this process's environment) for the run, e.g. PATH.
    Returns the stderr line."""
    cwd = Path(cwd)
    before = snapshot(cwd)
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""), **(env or {}))
    p = subprocess.run(sweep_cmd(*argv), capture_output=True, text=True, cwd=cwd, env=env, timeout=timeout)
    lines = p.stderr.splitlines()
    where = f"argv={list(argv)} rc={p.returncode} stderr={p.stderr!r}"
    assert p.returncode == 2, where
    assert "Traceback" not in p.stderr, where
    assert len(lines) == 1, where
    line = lines[0]
    assert line.startswith("gelsweep") and ": error: " in line and "; " in line, where
    assert expected in line, f"{expected!r} not in the message; {where}"
    assert p.stdout == "", where
    assert snapshot(cwd) == before, f"files under {cwd} changed; {where}"
    return line


PARAMS_DOC = REPO / "docs" / "cli.md"  # the user documentation that carries the generated parameter table
PARAMS_BEGIN = "<!-- scene-params:begin"
PARAMS_END = "<!-- scene-params:end -->"


def doc_params(text: str) -> str:
    """The generated parameter block of docs/cli.md (between the scene-params markers)."""
    i = text.index(PARAMS_BEGIN)
    i = text.index("\n", i) + 1
    return text[i : text.index(PARAMS_END, i)]


def update_doc_params(path=PARAMS_DOC) -> bool:
    """Rewrite the parameter block of docs/cli.md from sweep.scene.params_markdown(); True if it changed.
    ``python tests/support.py`` runs it."""
    from sweep.scene import params_markdown

    path = Path(path)
    text = path.read_text()
    old = doc_params(text)
    new = params_markdown()
    if old == new:
        return False
    i = text.index("\n", text.index(PARAMS_BEGIN)) + 1
    path.write_text(text[:i] + new + text[i + len(old) :])
    return True


if __name__ == "__main__":
    print("docs/cli.md parameter table " + ("updated" if update_doc_params() else "already current"))
