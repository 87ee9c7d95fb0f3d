"""a(t) at requested times (issue #9): right before and after the gel settles, monotone, and with an
error bound ``a_at_err``.

Until issue #9 a requested time after settling was integrated to with steps growing 4x each, and
a(t) was the Hermite cubic across such a step, whose end slopes are round-off of the rhs: free
drying gave a(3e5) = 1.0764 for a_eq = 1.0672 (1.298 at rtol 1e-6) with status ok.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from solver.driver import solve_on_grid
from solver.resolution import resolve
from sweep.scene import Scene, run_scene

ROOT = Path(__file__).resolve().parents[2]
LATE = (1e3, 3e5, 1e6)  # all well after t99 (< 1 for these scenes)

# name -> scene: free drying, evaporation-limited drying (F_d* 1e4: one ladder; 1e6: the split path,
# its a(t) from the time-course ladder), swelling
SCENES = {
    "free": Scene(),
    "fd1e4": Scene(fd_star=1e4),
    "fd1e6_split": Scene(fd_star=1e6),
    "swelling": Scene(mu0=-5e3, mu=0.0),
}


@pytest.mark.parametrize(
    "scene",
    [
        Scene(),
        Scene(fd_star=1e4),
        Scene(fd_star=1e6),
        Scene(mu0=-5e3, mu=0.0),
        # tight rtol, kept cheap: one small grid (tol = rtol), free drying and swelling
        Scene(rtol=1e-6, cells=48),
        Scene(mu0=-5e3, mu=0.0, rtol=1e-6, cells=24),
    ],
    ids=["free", "fd1e4", "fd1e6_split", "swelling", "free_rtol1e-6_48cells", "swelling_rtol1e-6_24cells"],
)
def test_late_times_give_a_eq_to_the_solvers_tolerance(scene):
    """Long after settling a(t) is a_eq within rtol, and within a_at_err, which is within rtol."""
    r = run_scene(scene.replace(times=LATE))
    assert r["status"] == "ok", r["message"]
    for a in r["a_at"]:
        assert abs(a - r["a_eq"]) <= scene.rtol * r["a_eq"], (a, r["a_eq"])
    assert len(r["a_at_err"]) == len(LATE)
    for a, e in zip(r["a_at"], r["a_at_err"]):
        assert abs(a - r["a_eq"]) <= e <= scene.rtol * r["a_eq"], (a, r["a_eq"], e)


def test_a_time_past_the_solvers_t_max_is_answered():
    """times = 1e9 (the solver's t_max is 1e6): the scene settles, status ok, a_at = a_eq (until
    issue #9 the run was held to the last requested time and failed with status t_max)."""
    r = run_scene(Scene(cells=24, times=(1e-4, 1e9)))
    assert r["status"] == "ok", r["message"]
    assert r["a_at"][1] == r["a_eq"] and r["t_final"] < 1.0


def test_the_issue_command_reports_a_eq_after_settling():
    """`gelsweep scene --times 1e-2,1,1e3,3e5 --json` (the issue's reproduction, real CLI)."""
    p = subprocess.run(
        [sys.executable, "-m", "sweep", "scene", "--times", "1e-2,1,1e3,3e5", "--json"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["status"] == "ok" and len(r["a_at_err"]) == 4
    for a, e in zip(r["a_at"], r["a_at_err"]):
        assert abs(a - r["a_eq"]) <= e <= 1e-3 * r["a_eq"]


@pytest.mark.parametrize("name", list(SCENES))
def test_a_is_monotone_over_a_dense_time_list(name):
    """a(t) moves from a0 to a_eq without ever turning back or passing a_eq, from t = 0 through the
    settling to long after (300 times, 1e-9..1e6)."""
    times = (0.0,) + tuple(np.geomspace(1e-9, 1e6, 300))
    r = run_scene(SCENES[name].replace(times=times))
    assert r["status"] == "ok"
    assert ("time_levels" in r) == (name == "fd1e6_split")  # a(t) from the split's time-course ladder
    a = np.array(r["a_at"])
    s = math.copysign(1.0, r["a_eq"] - r["a0"])
    assert a[0] == r["a0"]
    assert np.all(np.diff(a) * s >= 0.0)
    assert np.all((a - r["a_eq"]) * s <= 0.0)
    assert a[-1] == r["a_eq"]


# reference: Richardson (order 2) from grids 2x and 4x finer than the result's finest, at a 25x
# tighter time tolerance, with its own bound err_ref = 2/3 |a_4N - a_2N| (any order >= 1; it is
# <= 1/5 of a_at_err at these times)
@pytest.mark.parametrize(
    "name,times",
    [
        ("free", (1e-6, 1e-5, 1e-4, 2e-4, 3e-4, 1e3)),
        ("fd1e4", (2e-4, 5e-4, 6e-4, 7e-4, 1e-3, 1e3)),
        ("fd1e6_split", (1e-6, 1e-5, 1e-4, 3e-4, 1e3)),
        ("swelling", (1e-4, 1e-3, 1e-2, 3e-2, 6e-2, 1e3)),
    ],
)
def test_a_at_err_bounds_the_error_against_a_finer_reference(name, times):
    """|a_at - a_ref| + err_ref <= a_at_err: the bound holds against a reference whose own error is
    accounted for (free drying converges at order 1.2-1.8 on these grids, the others at ~2)."""
    sc = SCENES[name].replace(times=times, rtol=1e-2 if name == "free" else 1e-3)
    r = run_scene(sc)
    assert r["status"] == "ok" and r["extrapolated"]
    n = (r["time_levels"] if "time_levels" in r else r["levels"])[-1]
    tol = resolve(sc)[2] / 25.0
    a2 = np.array(solve_on_grid(sc, 2 * n, tol)["a_at"])
    a4 = np.array(solve_on_grid(sc, 4 * n, tol)["a_at"])
    ref, ref_err = a4 + (a4 - a2) / 3.0, 2.0 / 3.0 * np.abs(a4 - a2)
    for t, a, e, y, ey in zip(times, r["a_at"], r["a_at_err"], ref, ref_err):
        assert abs(a - y) + ey <= e, (t, a, y, e, ey)


def test_single_grid_bounds_only_the_settled_times():
    """One requested grid has no grid-error estimate: a_at_err is None where a_at was integrated,
    0 at t = 0 (a0), and the settling plus time-integration bound after t_final (a_at = a_eq)."""
    sc = Scene(cells=24, times=(0.0, 1e-4, 1e3))
    r = run_scene(sc)
    assert r["resolved"] == -1 and r["a_at"][0] == r["a0"] and r["a_at"][2] == r["a_eq"]
    assert r["t_final"] < 1e3
    e0, e1, e2 = r["a_at_err"]
    assert e0 == 0.0 and e1 is None
    assert abs(r["a_final"] - r["a_eq"]) < e2 <= 0.2 * sc.rtol * r["a_eq"]


@pytest.mark.parametrize(
    "scene",
    [Scene(cells=24), Scene(fd_star=1e4, cells=24), Scene(mu0=-5e3, mu=0.0, cells=24)],
    ids=["free", "fd1e4", "swelling"],
)
def test_requested_times_do_not_change_the_other_observables(scene):
    """Asking for a(t) late does not change the stress peak, t_c, t50..t99 or the trace; the run
    may go on a few steps to settle a to the step control's tolerance (its trace rows follow)."""
    plain = run_scene(scene, trace_rows=10000)
    timed = run_scene(scene.replace(times=(1e-4, 1e3, 1e9)), trace_rows=10000)
    assert plain["status"] == timed["status"] == "ok"
    for k in ("max_s_theta", "t_max_s_theta", "r_max_s_theta", "t_crossover", "t50", "t90", "t99", "fd_max"):
        assert timed[k] == plain[k], k
    assert 0 <= timed["steps"] - plain["steps"] <= 10
    n = len(plain["trace"])
    assert np.array_equal(timed["trace"][:n], plain["trace"])


def test_quasi_static_a_at_agrees_with_the_full_model():
    """The closed form a0 - F_d* t (then a_eq) agrees with the full model (method rosenbrock: no
    shortcut) within the sum of their bounds, before, at and after t_eq; exact while capped."""
    sc = Scene(fd_star=1.0)
    plain = run_scene(sc)
    assert plain["method"] == "quasi-static"
    t_eq = plain["t_crossover"]
    times = tuple(t_eq * np.array([0.0, 0.3, 0.9, 0.999, 1.0, 1.001, 1.1, 100.0]))
    qs = run_scene(sc.replace(times=times))
    full = run_scene(sc.replace(times=times, method="rosenbrock"))
    assert full["method"] == "rosenbrock" and full["status"] == "ok"
    for t, a, e, b, eb in zip(times, qs["a_at"], qs["a_at_err"], full["a_at"], full["a_at_err"]):
        assert abs(a - b) <= e + eb, (t / t_eq, a, b, e, eb)
    assert qs["a_at"][0] == qs["a0"] and qs["a_at"][-1] == qs["a_eq"]
    assert np.all(np.diff(qs["a_at"]) <= 0.0)
    assert qs["a_at_err"][1] == 0.0 and qs["a_at_err"][-1] > 0.0  # exact while capped
