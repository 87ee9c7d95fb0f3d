"""Hard cases: each runs the solver (never the closed-form shortcut), finishes with status ok
without NaN, J <= 1 or blow-up, settles at a_eq, and is resolved to rtol or says honestly how
far it is from it.

"Resolved or an honest estimate": on the grid ladder (cells not given) either resolved = 1 and
every target's error estimate is below rtol, or resolved = 0 with the estimates reported and a
warning naming the shortfall; one grid as asked (cells given) has resolved = -1, no estimate and
a warning saying so.  F_d* = 0.1 is inside the quasi-static shortcut's range, so it asks for
method "rosenbrock" to run the solver (the shortcut has its own tests: tests/kernels/
test_quasistatic.py, test_quasi_static_shortcut_is_used_only_within_tolerance).
"""

import math

import pytest

from solver.policy import DEFAULT_POLICY
from sweep.scene import Scene, run_scene

HARD = {
    "free drying, 20 cells": dict(cells=20),
    "free drying, 800 cells": dict(cells=800),
    "swelling from mu0 = -1e4": dict(mu0=-1e4, mu=0.0),
    "drying to mu = -2e4": dict(mu=-2e4),
    "beta = 1": dict(beta=1.0),
    "beta = 2.5": dict(beta=2.5),
    "w = 5e-5": dict(omega_ratio=5e-5),
    "w = 5e-4": dict(omega_ratio=5e-4),
    "F_d* = 0.1": dict(fd_star=0.1, method="rosenbrock"),
    "F_d* = 1e7": dict(fd_star=1e7),
    "capped swelling is never limited": dict(mu0=-5e3, mu=0.0, fd_star=10.0),
}
KEYS = ("a_final", "t_final", "max_s_theta", "t_max_s_theta", "r_max_s_theta", "t50", "t90", "t99")


@pytest.mark.parametrize("name", list(HARD))
def test_hard_case_settles_cleanly(name):
    sc = Scene(**HARD[name])
    r = run_scene(sc)
    assert r["status"] == "ok" and r["status_code"] == 0, r["message"]
    assert r["method"] == "rosenbrock" and r["steps"] > 0  # the solver ran
    assert r["min_J"] > 1.0
    for key in KEYS:
        assert r[key] is not None and math.isfinite(r[key]), key
    settle = DEFAULT_POLICY.settle
    assert abs(r["a_final"] - r["a_eq"]) <= settle * abs(r["a0"] - r["a_eq"]) * (1 + 1e-9)
    assert r["t50"] < r["t90"] < r["t99"] <= r["t_final"]
    # the evaporation limit, once released, never re-engages in a converged run
    assert r["recaps"] == 0
    if r["t_crossover"] is not None and not r["extrapolated"]:
        assert r["t_crossover_last"] == r["t_crossover"]
    assert 0.0 <= r["r_max_s_theta"] <= max(r["a0"], r["a_eq"]) * (1 + 1e-12)
    # resolved to rtol, or an honest estimate
    if sc.cells is not None:
        assert r["resolved"] == -1 and r["max_s_theta_err"] is None and len(r["warnings"]) == 1
        return
    assert r["resolved"] in (0, 1) and r["extrapolated"] and len(r["levels"]) >= 2
    estimates = {k: r[k + "_err"] for k in ("max_s_theta", "t_crossover", "t99")}
    assert estimates["max_s_theta"] is not None and estimates["t99"] is not None
    assert (estimates["t_crossover"] is None) == (r["t_crossover"] is None)
    met = all(e <= sc.rtol * abs(r[k]) for k, e in estimates.items() if e is not None)
    if r["resolved"] == 1:
        assert met and r["warnings"] == []
    else:
        assert not met and r["warnings"] and "does not meet rtol" in r["warnings"][0]
        assert all(e < 0.05 * abs(r[k]) for k, e in estimates.items() if e is not None)


def test_swelling_is_never_evaporation_limited():
    r = run_scene(Scene(mu0=-5e3, mu=0.0, fd_star=10.0))
    assert r["t_crossover"] is None
    free = run_scene(Scene(mu0=-5e3, mu=0.0))
    assert r["t99"] == free["t99"] and r["max_s_theta"] == free["max_s_theta"]


def test_drier_ambient_dries_further_and_faster_start():
    a = run_scene(Scene(mu=-5e3, cells=40))
    b = run_scene(Scene(mu=-2e4, cells=40))
    assert b["a_eq"] < a["a_eq"]
    assert b["max_s_theta"] > a["max_s_theta"]  # the surface jumps to a drier, stiffer state
