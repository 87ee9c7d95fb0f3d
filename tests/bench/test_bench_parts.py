"""The benchmark's parts: the reference cache key, the step budget, partial reports, bad arguments."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

from bench import reference, report, runs
from bench.config import DOCS, REF_SCENES, REF_SETTINGS, RUNS_PATH, SCENES
from solver.policy import DEFAULT_POLICY
from sweep.scene import Scene, run_scene

ROOT = Path(__file__).resolve().parents[2]


def test_cached_reference_is_keyed_by_todays_settings_and_scenes():
    """Every cached reference has the key bench.reference computes from today's bench.config (with
    the source hash it was computed with): a settings or scene change recomputes (~15 min), a pure
    refactoring of the benchmark must not."""
    entries = reference.read_cache()
    assert set(entries) == set(REF_SCENES) and set(SCENES) <= set(REF_SCENES)
    for name, e in entries.items():
        assert e["key"] == reference.cache_key(name, REF_SETTINGS, code=e["source_hash"])
        assert e["scene"] == repr(REF_SCENES[name])
    assert entries["dry_1e6"]["settings"]["skin_levels"] == [400, 800, 1600]


def test_step_budget_applies_to_the_one_call_only():
    """run_budgeted stops at its budget (status "budget"), gives the same result as run_scene when
    the budget is ample, and leaves the solver's own budget as it was (the default policy and
    the next plain run_scene)."""
    sc = Scene(mu0=-5e3, mu=-4.3e3, cells=24, rtol=1e-2)
    own = DEFAULT_POLICY.max_steps
    assert runs.run_budgeted(sc, 3)["status"] == "budget"
    assert DEFAULT_POLICY.max_steps == own and run_scene(sc)["status"] == "ok"
    ample, plain = runs.run_budgeted(sc, 60_000), run_scene(sc)
    assert ample["status"] == "ok" and ample["steps"] < 60_000
    assert ample["max_s_theta"] == plain["max_s_theta"] and ample["t99"] == plain["t99"]
    assert DEFAULT_POLICY.max_steps == own


def test_a_run_without_compile_or_throughput_still_renders():
    run = report.load_run(RUNS_PATH)
    run = dict(run, compile={}, throughput={}, history=[])
    run["headline"] = report.headline(run)
    md = report.render_report(run, "x.png")
    assert "not measured in this run (`--no-compile`)" in md and "## Fracture-map throughput" not in md
    text = report.render_headline(run)
    assert "Fracture-map" not in text and "Cold start" not in text and "Earlier runs" not in text


def test_the_cold_compile_ab_renders_with_both_sides_and_their_ratio():
    """bench.runs.cold_build's record (A: a base commit, B: the tree) reaches the report and the
    headline: both medians and B/A; a failed side or base is said, not hidden."""
    run = report.load_run(RUNS_PATH)
    cb = {
        "base": "abc1234",
        "repeats": 2,
        "A": [{"cpu_s": 20.0, "wall_s": 25.0}, {"cpu_s": 22.0, "wall_s": 27.0}],
        "B": [{"cpu_s": 9.0, "wall_s": 12.0}, {"cpu_s": 10.0, "wall_s": 13.0}],
    }
    cb.update(A_median_cpu_s=21.0, B_median_cpu_s=9.5, ratio=9.5 / 21.0)
    run = dict(run, compile=dict(run["compile"], cold_build=cb), history=[])
    run["headline"] = report.headline(run)
    md = report.render_report(run, "x.png")
    assert "A = commit abc1234 21.0 s CPU (median of 20.0, 22.0)" in md and "B/A = 0.45" in md
    assert "9.5 s against 21.0 s at commit abc1234 (0.45x)" in report.render_headline(run).replace("\n  ", " ")
    failed = dict(run, compile=dict(run["compile"], cold_build={"base": "nope", "error": "git worktree add nope: bad"}))
    assert "not measured (git worktree add nope: bad)" in report.render_report(failed, "x.png")


def test_table_helper():
    assert report.table(["a", "b"], [["1", "2"]]) == ["| a | b |", "|---|---|", "| 1 | 2 |"]


@pytest.mark.parametrize(
    "args, says",
    [
        (["--scenes", "dry_1e3", "nope"], "unknown scene 'nope'; allowed: dry_1e1"),
        (["--bogus"], "unrecognized arguments: --bogus; options:"),
    ],
)
def test_bad_arguments_exit_2_with_one_line_and_write_nothing(args, says):
    before = {p: p.stat().st_mtime_ns for p in DOCS.iterdir()}
    p = subprocess.run(
        [sys.executable, "-m", "bench.run", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=dict(os.environ),
        timeout=60,
    )
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and p.stderr.startswith("python -m bench.run: error: ") and says in p.stderr
    assert p.stdout == ""
    assert {p: p.stat().st_mtime_ns for p in DOCS.iterdir()} == before
