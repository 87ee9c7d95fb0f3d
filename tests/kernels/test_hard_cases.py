"""Hard cases: each must finish without NaN, J <= 1 or blow-up, and settle at a_eq."""
import math

import pytest

from sweep.scene import SETTLE, Scene, run_scene

HARD = {
    "free drying, 20 cells": dict(cells=20),
    "free drying, 800 cells": dict(cells=800),
    "swelling from mu0 = -1e4": dict(mu0=-1e4, mu=0.0),
    "drying to mu = -2e4": dict(mu=-2e4),
    "beta = 1": dict(beta=1.0),
    "beta = 2.5": dict(beta=2.5),
    "w = 5e-5": dict(omega_ratio=5e-5),
    "w = 5e-4": dict(omega_ratio=5e-4),
    "F_d* = 0.1": dict(fd_star=0.1),
    "F_d* = 1e7": dict(fd_star=1e7),
    "capped swelling is never limited": dict(mu0=-5e3, mu=0.0, fd_star=10.0),
}


@pytest.mark.parametrize("name", list(HARD))
def test_hard_case_settles_cleanly(name):
    r = run_scene(Scene(**HARD[name]))
    # 'unresolved': settled, but the grid ladder's error estimate is still above rtol at its
    # finest grid (F_d* >= ~3e6: the skin at the time of the maximum is thinner than 800 cells
    # resolve); the estimate must then be reported
    assert r["status"] in ("ok", "unresolved"), r["message"]
    if r["status"] == "unresolved":
        assert r["max_s_theta_err"] is not None and 0 < r["max_s_theta_err"] < 0.05 * r["max_s_theta"]
    assert r["min_J"] > 1.0
    for key in ("a_final", "t_final", "max_s_theta", "t_max_s_theta", "r_max_s_theta", "t50", "t90", "t99"):
        assert r[key] is not None and math.isfinite(r[key]), key
    assert abs(r["a_final"] - r["a_eq"]) <= SETTLE * abs(r["a0"] - r["a_eq"]) * (1 + 1e-9)
    assert r["t50"] < r["t90"] < r["t99"] <= r["t_final"]
    # the evaporation limit, once released, never re-engages in a converged run
    assert r["recaps"] == 0
    if r["t_crossover"] is not None and not r["extrapolated"]:
        assert r["t_crossover_last"] == r["t_crossover"]
    assert 0.0 <= r["r_max_s_theta"] <= max(r["a0"], r["a_eq"]) * (1 + 1e-12)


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
