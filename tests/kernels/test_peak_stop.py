"""The stop rule of peak-only drying runs (kernels.peak.peak_final, solve_scene peak_drop > 0).

The rule is not a theorem: it stops a drying run once the limit has released (or never bound),
the outflow is well below the limit, and max_r s_t is falling and PEAK_DROP (the policy's
peak_drop, solver.policy) below its running maximum.  These tests are its specification: on
every scene of a box over the drying speed and the material, on coarse and fine grids and at
two tolerances, the stopped run reports exactly (bit for bit) the same stress maximum, its time
and place, and t_crossover as the run to equilibrium, because up to the stop both runs take identical steps.
"""

import itertools
import math

import pytest

from solver.driver import solve_on_grid
from solver.policy import DEFAULT_POLICY
from sweep.scene import Scene, SceneError

PEAK_DROP = DEFAULT_POLICY.peak_drop

PEAK_KEYS = ("max_s_theta", "t_max_s_theta", "r_max_s_theta", "max_at_surface", "t_crossover", "fd_initial")


def _scenes():
    box = itertools.product(
        [1e2, 1e3, 1e4, 1e5, 1e6, 1e7, math.inf], [1.0, 1.5, 2.5], [0.0, 0.4], [5e-5, 1.28e-4, 5e-4], [-5e3, -2e4]
    )
    for fd, beta, chi, w, mu in box:
        try:
            yield Scene(fd_star=fd, beta=beta, chi=chi, omega_ratio=w, mu=mu)
        except SceneError:
            continue


def _check(sc, cells, tol):
    full = solve_on_grid(sc, cells, tol)
    stop = solve_on_grid(sc, cells, tol, peak_drop=PEAK_DROP)
    assert full["stopped"] == "settled" and full["status"] == "ok"
    assert stop["status"] == "ok"
    for k in PEAK_KEYS:
        assert stop[k] == full[k], (sc, cells, tol, k, stop[k], full[k])
    assert stop["steps"] <= full["steps"]
    return full, stop


def test_peak_stop_reproduces_the_full_run_on_a_parameter_box():
    saved = []
    for sc in _scenes():
        full, stop = _check(sc, 24, 1e-3)
        # slow drying releases the limit right at the end and settles first: nothing to save
        assert stop["stopped"] == "peak" or (sc.fd_star <= 1e3 and stop["steps"] == full["steps"]), sc
        saved.append(stop["steps"] / full["steps"])
    assert len(saved) > 200
    # the point of the rule: most of the run after the peak is not integrated
    assert sorted(saved)[len(saved) // 2] < 0.7


@pytest.mark.parametrize(
    "fd,cells,tol",
    [
        (1e4, 96, 2.5e-4),
        (1e5, 192, 2.5e-4),
        (1e6, 200, 2.5e-4),
        (1e5, 96, 1e-2),
        (math.inf, 96, 2.5e-4),
        (3e2, 48, 2.5e-4),
    ],
)
def test_peak_stop_on_finer_grids_and_other_tolerances(fd, cells, tol):
    for beta in (1.5, 1.85):
        _check(Scene(fd_star=fd, beta=beta), cells, tol)


def test_time_course_keys_are_absent_not_wrong_after_a_peak_stop():
    stop = solve_on_grid(Scene(fd_star=1e6), 48, 1e-3, peak_drop=PEAK_DROP, times=(1e-4,))
    assert stop["stopped"] == "peak"
    assert stop["t99"] is None and stop["a_final"] is None and stop["a_at"] == [None]


def test_swelling_and_zero_drop_never_stop_early():
    sw = solve_on_grid(Scene(mu0=-5e3, mu=0.0), 24, 1e-3, peak_drop=PEAK_DROP)
    assert sw["stopped"] == "settled"
    dr = solve_on_grid(Scene(fd_star=1e5), 24, 1e-3, peak_drop=0.0)
    assert dr["stopped"] == "settled"
