"""Switching the time integrator never changes a result by more than the tolerance (same grid)."""

import pytest

from sweep.scene import Scene, run_scene

CASES = {
    "free drying": dict(),
    "F_d* = 1e4": dict(fd_star=1e4),
    "F_d* = 1e2": dict(fd_star=1e2),
    "swelling from mu0 = -1e4": dict(mu0=-1e4, mu=0.0),
    "drying to mu = -2e4": dict(mu=-2e4),
    "beta = 2.5": dict(beta=2.5, fd_star=1e5),
    "w = 5e-4": dict(omega_ratio=5e-4),
}
RTOL = 1e-4


@pytest.mark.parametrize("name", list(CASES))
def test_rosenbrock_ros2_and_rkc_agree_within_tolerance(name):
    runs = {m: run_scene(Scene(cells=24, rtol=RTOL, method=m, **CASES[name])) for m in ("rosenbrock", "ros2", "rkc")}
    for m, r in runs.items():
        assert r["status"] == "ok", (m, r["message"])
        assert r["min_J"] > 1.0
    ref = runs["rosenbrock"]
    # three different integrators really ran (the comparison is not vacuous)
    assert len({r["rhs_evals"] for r in runs.values()}) == 3
    assert {r["method"] for r in runs.values()} == {"rosenbrock", "ros2", "rkc"}
    for m in ("ros2", "rkc"):
        for key in ("max_s_theta", "t_crossover", "t50", "t99"):
            if ref[key] is None:
                assert runs[m][key] is None, (m, key)
                continue
            # the tolerance is local (per step); 10x covers its accumulation over a scene
            assert runs[m][key] == pytest.approx(ref[key], rel=10 * RTOL), (m, key)
