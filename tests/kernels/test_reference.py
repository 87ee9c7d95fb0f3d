"""The SciPy-BDF reference path (kernels/reference.py, solver.schemes.solve_reference) against the compiled solver.

Same grid (30 cells), so the spatial error is common and only the time integration differs.
Measured (this machine, lead's solver of 2026-12-14): with run_scene at rtol 1e-6 the two agree
to 1e-7..1e-5 on max_s_theta and t_crossover at F_d* = 1e3 and to ~4e-5 on t99 for the small
swelling pair.  The tolerances are 50 rtol on the headline observables (200-1000 rtol on the
event times, whose control is indirect), still 10x below the change from doubling the grid.
"""

import math

import numpy as np
import pytest
from support import SCENE_SCALARS

from kernels.reference import Model, tridiagonal_sparsity
from solver.schemes import solve_reference
from sweep.scene import Scene, run_scene

CASES = {
    "drying_fd1e3": (Scene(fd_star=1e3, times=(1e-3, 3e-3)), ("max_s_theta", "t_crossover", "t50", "t90", "t99")),
    "swelling_small": (Scene(mu0=-5e3, mu=-4.3e3, times=(1e-5, 3e-5)), ("max_s_theta", "t50", "t90", "t99")),
}
CORE_KEYS = SCENE_SCALARS + (
    "max_at_surface",
    "a_at",
    "steps",
    "rejected",
    "rhs_evals",
    "wall_s",
    "method",
    "cells",
    "grid",
    "status",
    "status_code",
    "message",
    "events",
    "min_J",
)
TOL = {"max_s_theta": 5e-5, "t_crossover": 5e-5, "t50": 2e-4, "t90": 2e-4, "t99": 1e-3}


def rel(x, y):
    return abs(x / y - 1.0)


@pytest.fixture(scope="module")
def refs():
    return {name: solve_reference(sc, cells=30, rtol=1e-8) for name, (sc, _) in CASES.items()}


@pytest.mark.parametrize("name", list(CASES))
def test_reference_agrees_with_run_scene(name, refs):
    sc, keys = CASES[name]
    ref = refs[name]
    assert ref["status"] == "ok" and ref["method"] == "scipy-bdf"
    fast = run_scene(sc.replace(cells=30, rtol=1e-6))
    assert set(CORE_KEYS) <= set(ref) and set(CORE_KEYS) <= set(fast)  # run_scene's keys
    for k in keys:
        assert ref[k] is not None and fast[k] is not None, k
        assert rel(fast[k], ref[k]) < TOL[k], (k, fast[k], ref[k])
    for x, y in zip(fast["a_at"], ref["a_at"]):
        assert abs(x - y) < 1e-6
    assert ref["max_at_surface"] == fast["max_at_surface"]
    # agreement improves with run_scene's tolerance: both converge to the same time-continuous answer
    loose = run_scene(sc.replace(cells=30, rtol=1e-4))
    k = keys[-1]
    assert rel(loose[k], ref[k]) > 3.0 * rel(fast[k], ref[k])


def test_crossover_only_for_capped_drying(refs):
    assert refs["drying_fd1e3"]["t_crossover"] is not None
    assert refs["swelling_small"]["t_crossover"] is None
    assert refs["drying_fd1e3"]["ever_capped"] and not refs["swelling_small"]["ever_capped"]


def test_grid_resolution_is_visible(refs):
    """Not vacuous: doubling the cells moves max_s_theta at F_d* = 1e3 by far more than TOL."""
    sc, _ = CASES["drying_fd1e3"]
    r60 = solve_reference(sc, cells=60, rtol=1e-8)
    assert rel(r60["max_s_theta"], refs["drying_fd1e3"]["max_s_theta"]) > 10 * TOL["max_s_theta"]


def test_domain_exit_gives_nan_derivative():
    from kernels import grid, params

    R_f = grid.reference_faces(10, "uniform")
    dvref, Rc = grid.geometry(R_f)
    m = Model(params.problem_of(dvref, Rc, w=1.28e-4, alpha=250.0, chi=0.4, beta=1.5, mu_star=-5e3, fd_star=math.inf))
    v = grid.uniform_state(R_f, 2.0)
    assert np.all(np.isfinite(m.f(0.0, v)))
    v[3] = v[2]  # cell 3 has no fluid and no solid volume: J = 0
    assert np.all(np.isnan(m.f(0.0, v)))
    S = tridiagonal_sparsity(5).toarray()
    assert S.sum() == 13 and S[0, 2] == 0 and S[2, 1] == 1
