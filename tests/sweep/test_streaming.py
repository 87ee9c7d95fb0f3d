"""Studies that outgrow memory (issue #14): streamed results, the binary checkpoint, the lazy grid.

Specified here:
- the result assembled from the checkpoint's column batches (``dataset_from_reader``) is the
  in-memory build from one dict per scene (``build_dataset``), bit for bit, written and read back
  (a fracture map with its critical curves, and a study with a(t) on a time axis and a failed
  scene); it opens lazily with dask chunks to the same numbers;
- the checkpoint keeps every finished task through a SIGKILL of the client (a real process) and
  ``--resume`` computes only the rest, to the uninterrupted result; a garbled record followed by
  good ones is refused rather than silently dropped;
- the client holds O(batch) results: Batch objects alive in the client never exceed two tasks'
  worth, in process and with dask workers (a counter, not RSS);
- a study's grid is lazy: scene i equals Scene(**point) field for field, a million-scene study
  loads in seconds without building its scenes, and a bad combination of joint parameters is
  still refused before any work with the point named;
- tasks are sorted runs of the flat order that cover the work exactly once, longest first.
"""

import dataclasses
import os
import signal
import subprocess
import time

import numpy as np
import pytest
import xarray as xr
from support import REPO, comparable, open_result, sweep_cmd, sweep_run, wait_for_saved, write_study

from solver.resolution import cost_hint
from sweep import run_study
from sweep.analysis import critical
from sweep.pipeline import stages
from sweep.pipeline.checkpoint import (
    LOG,
    Batch,
    Checkpoint,
    CheckpointError,
    Memory,
    encode,
    pack,
    partial_dir,
    record_schema,
)
from sweep.pipeline.execute import InProcess, fan_out_study, make_tasks, run_scenes
from sweep.pipeline.result import build_dataset, contiguous_chunks, write_atomic
from sweep.pipeline.study import StudyError, load_study, parse_study
from sweep.scene import Scene

CHEAP = (
    'fd_star = {start = 1e-3, stop = 0.3, num = 20, spacing = "log"}\n'
    "beta = {start = 1.5, stop = 1.85, num = 10}\nchi = [0.3, 0.4]"
)  # 400 quasi-static scenes, ~0.05 ms each


def _same_file_content(a, b):
    """Every variable, coordinate and attribute equal (bit for bit) but the creation stamps and the
    timing of the critical-curve search, which each build takes afresh."""

    def strip(ds):
        ds = ds.drop_vars([v for v in ("critical_wall_s",) if v in ds.variables])
        ds.attrs = {k: v for k, v in ds.attrs.items() if k not in ("history", "creation_time", "critical_wall_s")}
        return ds

    xr.testing.assert_identical(strip(a), strip(b))


def _streamed(study, records, path, info, batch=2):
    """The records through the run's path: packed per task, logged, assembled from the log."""
    header = {"study_hash": study.hash, "study_file": study.path, "scenes": len(study.scenes)}
    ck = Checkpoint(path, header, resume=False, restart=True)
    schema = stages.schema(study)
    for idx in make_tasks(study.scenes, np.arange(len(study.scenes)), batch):
        ck.append(pack(idx, [records[int(i)] for i in idx], schema))
    reader = ck.reader()
    try:
        ds = stages.from_reader(study, reader, info)
        write_atomic(ds, path)
    finally:
        reader.close()
        ck.remove()


@pytest.mark.parametrize("case", ["fracture_map", "times_and_failure"])
def test_streamed_result_equals_the_in_memory_build(tmp_path, case, monkeypatch):
    if case == "fracture_map":
        study = load_study(write_study(tmp_path / "s.toml"))  # 6 scenes, [fracture]: critical curves
    else:
        path = write_study(tmp_path / "s.toml", axes="fd_star = [1e4, inf]\nbeta = [1.5, 1.85]", kind="grid")
        text = path.read_text().replace("mu = -5e3\n", "mu = -5e3\ntimes = [1e-5, 1e-4, 1e3]\n")
        text = text.replace("batch = 2\n", 'batch = 2\nobservables = ["max_s_theta", "t99", "a_at", "a_at_err"]\n')
        path.write_text(text)
        study = load_study(path)
    pairs = dict(enumerate(run_scenes(study.scenes)))
    if case == "times_and_failure":
        pairs[3] = {
            "status": "exception",
            "status_code": -1,
            "message": "FloatingPointError: synthetic",
            "cells": 24,
            "method": "auto",
            "grid": "clustered",
            "wall_s": 0.5,
        }
    info = {"command": "test", "executor": "test"}
    old = tmp_path / "old.nc"
    critical.clear_memo()  # critical_solves counts solves beyond the (process-wide) memo: start each empty
    write_atomic(stages.assemble(study, pairs, info), old)
    new = tmp_path / "new.nc"
    critical.clear_memo()
    _streamed(study, pairs, new, info)
    a, b = open_result(old), open_result(new)
    _same_file_content(a, b)
    assert int(b.attrs["failed_scenes"]) == (1 if case == "times_and_failure" else 0)
    # lazily, with dask chunks: the same numbers, read on demand
    with xr.open_dataset(new, chunks={}) as lazy:
        assert lazy.max_s_theta.chunks is not None
        xr.testing.assert_identical(lazy.load(), b)
    # in memory (run_study without out): the same dataset as the file
    mem = Memory(len(study.scenes))
    for idx in make_tasks(study.scenes, np.arange(len(study.scenes)), 3):
        mem.append(pack(idx, [pairs[int(i)] for i in idx], stages.schema(study)))
    from sweep.pipeline.runner import _in_memory

    critical.clear_memo()
    _same_file_content(_in_memory(stages.from_reader(study, mem.reader(), info)), b)


def test_run_study_writes_what_the_in_memory_build_gives(tmp_path):
    """End to end (run_study, in process): the written result equals build_dataset of the same
    scenes solved again (deterministic), apart from wall times."""
    study = load_study(write_study(tmp_path / "s.toml", axes=CHEAP, kind="grid", batch=16, cells=None, rtol=1e-3))
    out = tmp_path / "r.nc"
    ds = run_study(study, out, workers=0, progress=False)
    assert ds.max_s_theta.chunks is not None  # returned lazily
    ref = build_dataset(study, dict(enumerate(run_scenes(study.scenes))), {})
    xr.testing.assert_identical(comparable(open_result(out)), comparable(ref.load()))
    assert set(np.unique(open_result(out).method_used.values)) == {"quasi-static"}


def test_sigkill_mid_run_then_resume_reuses_the_checkpoint(tmp_path):
    """SIGKILL of the client mid-run (a real process, its whole process group): every task in the
    checkpoint survives and --resume computes only the others, to the uninterrupted result."""
    axes = "fd_star = [1e5, inf]\nbeta = [1.5, 1.6, 1.7, 1.85]"  # 8 scenes of 0.05-0.5 s at 800 cells
    study = write_study(tmp_path / "slow.toml", axes=axes, batch=1, cells=800, rtol=1e-3)
    out = tmp_path / "slow.nc"
    with sweep_run(study, out, "--workers", "0", group=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) as p:
        n = wait_for_saved(out, 3, p)
        assert p.poll() is None and n < 8, "study finished before it could be killed"
        os.killpg(p.pid, signal.SIGKILL)
        p.wait(30)
    assert not out.exists()
    from sweep.pipeline.checkpoint import peek

    saved = peek(out)[1]
    assert 3 <= saved < 8
    r = subprocess.run(
        sweep_cmd("run", study, "--out", out, "--workers", "0", "--resume"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert f"reused {saved} of 8 scenes" in r.stderr and f"{8 - saved} scenes to run" in r.stderr
    ref = tmp_path / "ref.nc"
    assert (
        subprocess.run(
            sweep_cmd("run", study, "--out", ref, "--workers", "0", "--quiet"), cwd=REPO, timeout=300
        ).returncode
        == 0
    )
    xr.testing.assert_identical(comparable(open_result(out)), comparable(open_result(ref)))


def test_damage_before_good_records_is_refused(tmp_path):
    """A record with a bad checksum followed by good ones is not a torn tail: resume refuses
    (use --restart) instead of dropping saved scenes silently."""
    header = {"study_hash": "abc", "scenes": 4}
    out = tmp_path / "d.nc"
    from sweep.pipeline.checkpoint import Schema

    ck = Checkpoint(out, header, resume=False, restart=False)
    for i in range(3):
        ck.append(pack([i], [{"max_s_theta": float(i)}], Schema([("max_s_theta", "f8")])))
    ck.close()
    log = partial_dir(out) / LOG
    data = bytearray(log.read_bytes())
    first = len(encode(pack([0], [{"max_s_theta": 0.0}], Schema([("max_s_theta", "f8")]))))
    data[first - 1] ^= 0xFF  # the last byte of the first record
    log.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="damaged .*--restart"):
        Checkpoint(out, header, resume=True, restart=False)


@pytest.mark.parametrize("workers", [0, 2])
def test_the_client_holds_at_most_two_tasks_of_results(tmp_path, workers):
    """Results live in the client only between their arrival and their append to the checkpoint:
    at most 2 x batch scenes in Batch objects at any moment (400 scenes, batch 16), in process
    and with 2 dask workers (whose results are unpickled in the client), and the checkpoint keeps
    a bit per scene, no records."""
    study = load_study(write_study(tmp_path / "s.toml", axes=CHEAP, kind="grid", batch=16, cells=None, rtol=1e-3))
    out = tmp_path / "r.nc"
    Batch.peak = Batch.live
    base = Batch.live
    seen = []
    real = Checkpoint.append

    def watch(self, b):
        seen.append(Batch.live - base)
        real(self, b)

    try:
        Checkpoint.append = watch
        run_study(study, out, workers=workers, batch=16, progress=False)
    finally:
        Checkpoint.append = real
    assert len(seen) == 25  # 400 / 16 tasks, each appended once
    assert Batch.peak - base <= 2 * 16, Batch.peak - base
    assert max(seen) <= 2 * 16 and Batch.live == base
    assert int(open_result(out).attrs["scenes"]) == 400


def test_lazy_grid_equals_validated_scenes(tmp_path):
    study = load_study(
        write_study(
            tmp_path / "s.toml", axes=CHEAP + "\nomega_ratio = [1e-4, 1.28e-4]", kind="grid", cells=None, rtol=1e-3
        )
    )
    assert len(study.scenes) == 800
    for i in range(0, 800, 37):
        point = study.scenes.point(i)
        want = Scene(**{**study.fixed, **point})
        got = study.scenes[i]
        assert got == want and hash(got) == hash(want)
        assert [type(getattr(got, f.name)) for f in dataclasses.fields(Scene)] == [
            type(getattr(want, f.name)) for f in dataclasses.fields(Scene)
        ]
        assert vars(got) == vars(want)
    assert study.scenes[-1] == study.scenes[799]
    assert study.scenes.kinds() == [("auto", "clustered")]


def test_million_scene_study_loads_fast_and_bad_joint_points_are_refused():
    t0 = time.perf_counter()
    study = load_study(REPO / "studies" / "million_cheap.toml")
    dt = time.perf_counter() - t0
    assert len(study.scenes) == 1_000_000 and study.shape == (100, 100, 100)
    assert dt < 5.0, dt  # ~0.6 s here; building 1e6 Scene objects took ~31 s
    assert study.scenes[999_999] == Scene(**{**study.fixed, **study.scenes.point(999_999)})
    # chi = 0.55 passes with the default alpha (critical chi 0.565) and alpha = 1e6 with the default
    # chi, but not the two together (critical chi 0.501 at alpha = 1e6)
    doc = {"study": {"title": "t"}, "axes": {"alpha": [250.0, 1e6], "chi": [0.3, 0.55], "beta": [1.5, 1.6]}}
    with pytest.raises(StudyError, match=r"grid point \(alpha=1000000.0, chi=0.55\) of \[axes\]: chi = 0.55"):
        parse_study(doc)


def test_tasks_are_sorted_runs_longest_first():
    study = parse_study(
        {
            "study": {"title": "t"},
            "tolerance": {"rtol": 1e-2},
            "axes": {"fd_star": [1e2, 1e4, 1e6], "beta": [1.5, 1.6, 1.7, 1.8]},
        }
    )
    todo = np.array([0, 1, 2, 3, 5, 7, 8, 9, 10, 11])
    tasks = make_tasks(study.scenes, todo, 3)
    assert sorted(np.concatenate(tasks).tolist()) == todo.tolist()
    assert all((np.diff(t) > 0).all() for t in tasks)
    assert sorted(len(t) for t in tasks) == [1, 3, 3, 3]
    one = make_tasks(study.scenes, np.arange(12), 1)
    costs = [cost_hint(study.scenes[int(t[0])]) for t in one]
    assert costs == sorted(costs, reverse=True) and costs[0] > costs[-1]


def test_contiguous_chunks():
    """Every block of the assembly's chunking is one contiguous run of the flat order (one range
    of checkpoint indices) of at most the target size, and the blocks tile the array."""
    import itertools

    for shape in [(100, 100, 100), (3, 7), (2, 70000), (1000,), (5, 1, 4)]:
        ch = contiguous_chunks(shape, 1000)
        assert tuple(sum(c) for c in ch) == shape
        flat = np.arange(int(np.prod(shape))).reshape(shape)
        starts = [np.concatenate([[0], np.cumsum(c)[:-1]]) for c in ch]
        covered = 0
        for block in itertools.product(*[range(len(c)) for c in ch]):
            sl = tuple(slice(int(st[b]), int(st[b]) + c[b]) for st, c, b in zip(starts, ch, block))
            v = flat[sl].ravel()
            assert v.max() - v.min() + 1 == v.size and (np.diff(v) == 1).all() and v.size <= max(1000, shape[-1])
            covered += v.size
        assert covered == flat.size


def test_fan_out_study_in_process_records_every_scene(tmp_path):
    study = load_study(write_study(tmp_path / "s.toml", axes=CHEAP, kind="grid", cells=None, rtol=1e-3))
    got = []
    lost = fan_out_study(study.scenes, np.arange(400), 32, InProcess(), record_schema(study), got.append)
    assert not lost and sorted(np.concatenate([b.idx for b in got]).tolist()) == list(range(400))
    assert all(isinstance(b.cols["max_s_theta"], np.ndarray) and isinstance(b.cols["message"], list) for b in got)
