"""Tasks sized by the engine (sweep.pipeline.execute.size_tasks) when a study gives no ``batch``.

Specified:
- a study without ``batch`` has ``Study.batch`` None and the run sizes its tasks; ``batch`` in the
  study or ``--batch`` still override (choose_batch);
- the tasks cover every index to run exactly once, each a sorted run of consecutive ones, at most
  MAX_TASK scenes, ordered longest (estimated) first;
- cheap closed-form scenes go in long tasks (MAX_TASK scenes), expensive ones one per task, and a
  study of either kind gives every worker many tasks (>= TASKS_PER_WORKER each when its scenes
  allow) with no task aimed above TASK_SECONDS;
- a large study is estimated from samples (~SAMPLE_BLOCKS x SAMPLES scenes, not each scene);
- a run without ``batch`` says how it sized the tasks, and its result equals a run with
  ``batch = 1``; a checkpoint written with a fixed batch is resumed by a run that sizes its own.
"""

import numpy as np
import pytest
import xarray as xr
from support import comparable, open_result, write_study

from sweep.cli import commands as cli
from sweep.pipeline import execute
from sweep.pipeline.execute import (
    MAX_TASK,
    TASK_SECONDS,
    TASKS_PER_WORKER,
    choose_batch,
    estimated_seconds,
    scene_seconds,
    size_tasks,
)
from sweep.pipeline.study import load_study

CHEAP = (
    'fd_star = { start = 1e-3, stop = 0.3, num = 20, spacing = "log" }\n'
    "beta = { start = 1.5, stop = 1.85, num = 20 }\n"
    "chi = { start = 0.30, stop = 0.48, num = 10 }"
)  # 4,000 slow-drying scenes, all on the closed-form quasi-static model at rtol 1e-3


def _check_cover(tasks, todo):
    flat = np.concatenate(tasks)
    assert sorted(flat.tolist()) == sorted(np.asarray(todo).tolist())  # each exactly once
    pos = {int(i): k for k, i in enumerate(np.sort(todo))}
    for t in tasks:
        assert 1 <= len(t) <= MAX_TASK
        assert (np.diff(t) > 0).all()
        assert pos[int(t[-1])] - pos[int(t[0])] == len(t) - 1  # a run of consecutive indices of todo


def _same_numbers(ds):
    """comparable() without the study file's name and text (the two files differ in batch only)."""
    out = comparable(ds)
    out.attrs = {k: v for k, v in out.attrs.items() if k not in ("study_toml", "study_file")}
    return out


def _task_costs(study, tasks):
    return [sum(scene_seconds(study.scenes[int(i)]) for i in t) for t in tasks]


def test_batch_absent_is_none_and_overrides_stay(tmp_path):
    study = load_study(write_study(tmp_path / "s.toml", batch=None))
    assert study.batch is None
    assert choose_batch(6, 2, None) is None
    assert choose_batch(6, 2, None, explicit=3) == 3  # --batch
    assert choose_batch(600, 2, 16) == 16 and choose_batch(6, 2, 16) == 1  # the study's batch, as before
    assert load_study(write_study(tmp_path / "b.toml", batch=7)).batch == 7


def test_cheap_scenes_go_in_long_tasks(tmp_path):
    study = load_study(write_study(tmp_path / "cheap.toml", axes=CHEAP, batch=None, rtol=1e-3, cells=None))
    todo = np.arange(len(study.scenes))
    assert all(scene_seconds(study.scenes[int(i)]) == execute.QUASI_STATIC_SECONDS for i in todo[::97])
    tasks, target = size_tasks(study.scenes, todo, 2)
    _check_cover(tasks, todo)
    # 4,000 x 0.1 ms = 0.4 s estimated: spread over 2 x TASKS_PER_WORKER tasks, more than 16 per task
    assert len(tasks) >= 2 * TASKS_PER_WORKER and target <= TASK_SECONDS
    assert min(len(t) for t in tasks) > 16
    # on 1 worker, with the same work, the tasks are longer; never above MAX_TASK scenes
    one, _ = size_tasks(study.scenes, todo, 1)
    assert len(one) < len(tasks)


def test_expensive_scenes_one_per_task_longest_first(tmp_path):
    # fixed fine grids: cost_hint = cells^2 -> 3200^2 x 3e-6 s ~ 31 s estimated each, above TASK_SECONDS
    axes = "fd_star = [1e5, 1e6, 1e7, inf]\nbeta = [1.5, 1.6, 1.7, 1.85]"
    study = load_study(write_study(tmp_path / "exp.toml", axes=axes, batch=None, cells=3200))
    tasks, target = size_tasks(study.scenes, np.arange(16), 2)
    _check_cover(tasks, np.arange(16))
    assert len(tasks) == 16 and target == TASK_SECONDS


def test_mixed_study_is_ordered_longest_first_and_keeps_workers_busy(tmp_path):
    axes = "fd_star = { start = 1e-2, stop = 1e7, per_decade = 2 }\nbeta = [1.5, 1.6, 1.7, 1.85]"
    study = load_study(write_study(tmp_path / "mixed.toml", axes=axes, batch=None, rtol=1e-3, cells=None))
    n = len(study.scenes)
    tasks, target = size_tasks(study.scenes, np.arange(n), 2)
    _check_cover(tasks, np.arange(n))
    cost = _task_costs(study, tasks)
    assert cost == sorted(cost, reverse=True)  # LPT
    total = sum(cost)
    assert target == pytest.approx(min(TASK_SECONDS, total / (TASKS_PER_WORKER * 2)))
    # every task is at most its target plus its last scene; the longest is a single expensive scene
    for t, c in zip(tasks, cost):
        assert c <= target + scene_seconds(study.scenes[int(t[-1])]) * (1 + 1e-12)
    assert len(tasks[0]) == 1
    # resuming: a scattered todo is covered in runs of it
    todo = np.arange(n)[np.arange(n) % 3 != 1]
    _check_cover(size_tasks(study.scenes, todo, 2)[0], todo)


def test_large_study_is_estimated_from_samples(tmp_path, monkeypatch):
    axes = (
        'fd_star = { start = 1e-3, stop = 0.3, num = 50, spacing = "log" }\n'
        "beta = { start = 1.5, stop = 1.85, num = 50 }\nchi = { start = 0.30, stop = 0.48, num = 20 }"
    )  # 50,000 scenes
    study = load_study(write_study(tmp_path / "large.toml", axes=axes, batch=None, rtol=1e-3, cells=None))
    calls = []
    monkeypatch.setattr(execute, "scene_seconds", lambda s: calls.append(1) or scene_seconds(s))
    est = estimated_seconds(study.scenes, np.arange(len(study.scenes)))
    assert len(est) == 50_000 and len(calls) <= execute.SAMPLE_BLOCKS * execute.SAMPLES
    tasks, _ = size_tasks(study.scenes, np.arange(len(study.scenes)), 2)
    _check_cover(tasks, np.arange(len(study.scenes)))
    # ~5 s of closed-form work: long tasks, and still >= TASKS_PER_WORKER per worker
    assert len(tasks) == pytest.approx(max(50_000 / MAX_TASK, 2 * TASKS_PER_WORKER), rel=0.2)
    assert max(len(t) for t in tasks) > 500


def test_run_without_batch_equals_batch_1_and_resumes_a_fixed_batch_checkpoint(tmp_path, capsys):
    auto = write_study(tmp_path / "auto.toml", batch=None)
    one = write_study(tmp_path / "one.toml", batch=1)
    assert load_study(auto).hash == load_study(one).hash  # batch is how, not what: one checkpoint for both
    assert cli.main(["run", str(one), "--out", str(tmp_path / "one.nc"), "--workers", "0", "--quiet"]) == 0
    capsys.readouterr()
    assert cli.main(["run", str(auto), "--out", str(tmp_path / "auto.nc"), "--workers", "0"]) == 0
    err = capsys.readouterr().err
    assert "per task by estimated cost" in err, err
    ref = _same_numbers(open_result(tmp_path / "one.nc"))
    xr.testing.assert_identical(_same_numbers(open_result(tmp_path / "auto.nc")), ref)

    # a checkpoint of the batch-1 run holding 2 of the 6 scenes, continued by the sized run
    from sweep.pipeline.checkpoint import Checkpoint, pack, record_schema
    from sweep.pipeline.execute import run_scenes

    st = load_study(one)
    out = tmp_path / "resumed.nc"
    ck = Checkpoint(out, {"study_hash": st.hash, "study_file": str(one)}, resume=False, restart=False, total=6)
    for i in (0, 4):
        ck.append(pack([i], run_scenes([st.scenes[i]]), record_schema(st)))
    ck.close()
    assert cli.main(["run", str(auto), "--out", str(out), "--workers", "0", "--resume"]) == 0
    err = capsys.readouterr().err
    assert "reused 2 of 6 scenes" in err and "4 scenes to run" in err, err
    xr.testing.assert_identical(_same_numbers(open_result(out)), ref)
