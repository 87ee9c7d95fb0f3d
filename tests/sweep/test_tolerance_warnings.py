"""A result that does not meet the requested rtol says so in the result itself (issue #9, item 9).

Every run_scene result carries `warnings` (a list of strings), empty exactly when
`resolved == 1`; `resolved` is -1 without an error estimate (one grid as asked: `cells` given
or `grid = "paper"`; a failed scene) and 0 when the grid ladder stopped at max_cells above
rtol.  The quasi-static shortcut meets rtol (resolved 1, no warning).  `scene` prints each
warning as a line on stderr; a study result keeps them per scene (variable `warnings`) and
counts the unresolved scenes (attribute `unresolved_scenes`).
"""

import json
import subprocess
from dataclasses import replace

import pytest
from support import REPO, open_result, sweep_cmd, write_study

from solver.physics import drying_peclet
from solver.policy import DEFAULT_POLICY
from sweep.cli import commands as cli
from sweep.scene import Scene, run_scene

CONVERGED_1E4 = 2.93005  # max_s_theta at F_d* = 1e4, default material (tests/kernels/test_reference.py)


def consistent(r):
    assert isinstance(r["warnings"], list)
    assert (r["resolved"] == 1) == (r["warnings"] == []), (r["resolved"], r["warnings"])


def test_paper_grid_says_it_does_not_meet_rtol():
    r = run_scene(Scene(fd_star=1e4, grid="paper"))
    consistent(r)
    # the reason for the warning: its value is that of its 100-cell grid, 8 % off the converged one
    assert abs(r["max_s_theta"] / CONVERGED_1E4 - 1) > 10 * r.get("rtol", 1e-3)
    assert r["status"] == "ok" and r["resolved"] == -1 and r["max_s_theta_err"] is None
    assert len(r["warnings"]) == 1 and "grid = paper" in r["warnings"][0] and "rtol = 0.001" in r["warnings"][0]


def test_fixed_cells_say_they_do_not_meet_rtol():
    r = run_scene(Scene(fd_star=1e4, cells=24))
    consistent(r)
    assert r["resolved"] == -1 and "cells = 24" in r["warnings"][0]


def test_ladder_stopped_at_its_finest_grid_says_so():
    r = run_scene(Scene(fd_star=1e3, rtol=1e-6), policy=replace(DEFAULT_POLICY, max_cells=48))
    consistent(r)
    assert r["resolved"] == 0 and r["levels"] == [24, 48]
    assert "48 cells" in r["warnings"][0] and "max_s_theta ~" in r["warnings"][0]


def test_fast_drying_split_ladders_stopped_above_rtol_say_so():
    sc = Scene(fd_star=1e6, rtol=1e-5)
    assert drying_peclet(sc) >= DEFAULT_POLICY.pe_split
    r = run_scene(sc, policy=replace(DEFAULT_POLICY, max_cells=48))
    consistent(r)
    assert r["resolved"] == 0 and "time course" in r["warnings"][0]


def test_a_failed_scene_warns():
    r = run_scene(Scene(fd_star=1e4, cells=24), policy=replace(DEFAULT_POLICY, max_steps=5))
    consistent(r)
    assert r["status"] == "max_steps" and "did not finish" in r["warnings"][0]


def test_resolved_results_carry_no_warning():
    r = run_scene(Scene(fd_star=1e3))
    consistent(r)
    assert r["resolved"] == 1 and r["method"] == "rosenbrock"


def test_quasi_static_shortcut_meets_rtol():
    sc = Scene(fd_star=1e-1)
    q = run_scene(sc)
    consistent(q)
    assert q["method"] == "quasi-static" and q["resolved"] == 1
    full = run_scene(sc.replace(method="rosenbrock"))
    for k in ("max_s_theta", "t_crossover", "t50", "t99"):
        assert q[k] == pytest.approx(full[k], rel=sc.rtol), k


def test_scene_cli_prints_the_warning_on_stderr():
    r = subprocess.run(
        sweep_cmd("scene", "--json", "--fd-star", "1e4", "--grid", "paper", "--cells", "20"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    out = json.loads(r.stdout)
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("warning: ")]
    assert out["resolved"] == -1 and out["warnings"] and lines == [f"warning: {w}" for w in out["warnings"]]
    r = subprocess.run(
        sweep_cmd("scene", "--json", "--fd-star", "1e3"), cwd=REPO, capture_output=True, text=True, timeout=300
    )
    assert json.loads(r.stdout)["warnings"] == [] and "warning" not in r.stderr


def test_study_result_keeps_the_warnings(tmp_path):
    study = write_study(tmp_path / "w.toml", axes="fd_star = [1e3, 1e4]", kind="grid")
    text = study.read_text().replace("batch = 2\n", 'batch = 2\nobservables = ["max_s_theta"]\n')
    study.write_text(text)  # `resolved` is written even when not asked for
    out = tmp_path / "w.nc"
    assert cli.main(["run", str(study), "--out", str(out), "--workers", "0", "--quiet"]) == 0
    ds = open_result(out)
    assert (ds.resolved == -1).all() and all("cells = 24" in w for w in ds.warnings.values)
    assert ds.attrs["unresolved_scenes"] == 2
    ladder = tmp_path / "l.toml"
    ladder.write_text(text.replace("cells = 24\n", ""))
    out2 = tmp_path / "l.nc"
    assert cli.main(["run", str(ladder), "--out", str(out2), "--workers", "0", "--quiet"]) == 0
    ds2 = open_result(out2)
    assert (ds2.resolved == 1).all() and all(w == "" for w in ds2.warnings.values)
    assert ds2.attrs["unresolved_scenes"] == 0
