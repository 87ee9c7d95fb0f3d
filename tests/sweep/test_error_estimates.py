"""Error estimates you can bet on (solver.resolution: the Richardson grid term plus the
time-integration term of solver.policy.time_err_c), and rtol on everything asked for.

- on scenes with an independent converged value (fine grids at a tight time tolerance,
  Richardson-extrapolated) every reported ``<key>_err`` is at least the true error, and the grid
  term alone is not (so the time term is what makes it a bound);
- requested a(t) times are ladder targets: a(t) meets rtol relative to |a0 - a_eq| or the
  result says it does not; on one fixed grid a(t) is the cell-volume dense output;
- the fields of a scene agree with its a(t).

The benchmark (``python -m bench.run --only-coverage``, docs/benchmarks_coverage.md) measures the
coverage on 44 scenes with references of their own; these are the cheap cases of it.
"""

import math
from dataclasses import replace

import pytest

from solver import resolution as R
from solver.policy import DEFAULT_POLICY as P
from sweep.analysis.fields import scene_fields
from sweep.scene import Scene, run_scene

KEYS = ("max_s_theta", "t_crossover", "t50", "t90", "t99")
SOLVE = R.solve_with(P)


def converged(sc, cells=(200, 400), tol=1e-8):
    """An independent converged value per key: two fine grids at a tight time tolerance,
    order-2 extrapolated, with the extrapolation's change as its own uncertainty."""
    c, f = (SOLVE(sc, n, tol) for n in cells)
    out = {}
    for k in KEYS + ("t_max_s_theta",):
        if c[k] is None:
            out[k] = (None, None)
            continue
        out[k] = (f[k] + (f[k] - c[k]) / 3.0, abs(f[k] - c[k]) / 3.0)
    span = abs(f["a0"] - f["a_eq"])
    out["a_at"] = [(af + (af - ac) / 3.0, abs(af - ac) / 3.0) for ac, af in zip(c["a_at"], f["a_at"])]
    out["span"] = span
    return out


@pytest.fixture(scope="module")
def slow_drying():
    sc = Scene(fd_star=10.0, times=(0.05, 0.2, 0.4))
    return sc, converged(sc)


def test_estimates_bound_the_true_error_of_slow_drying(slow_drying):
    """F_d* = 10: near-uniform drying, the grid converges fast and the time integration sets the
    error; every estimate covers the true error (its reference uncertainty added)."""
    sc, ref = slow_drying
    r = run_scene(sc)
    assert r["resolved"] == 1 and r["levels"]
    for k in KEYS:
        x, (xr, u) = r[k], ref[k]
        assert abs(x - xr) <= r[k + "_err"] + u, (k, x, xr, r[k + "_err"], u)
        if k in P.targets + P.time_targets:
            assert r[k + "_err"] <= sc.rtol * abs(x), k  # resolved: the stopping keys within rtol
    for x, e, (xr, u) in zip(r["a_at"], r["a_at_err"], ref["a_at"]):
        assert abs(x - xr) <= e + u


def test_the_grid_term_alone_does_not_bound_slow_drying(slow_drying):
    """Without the time term (time_err_c = 0) the estimate of max_s_theta is the Richardson grid
    difference alone, and the true error is many times that: what the time term is for."""
    sc, ref = slow_drying
    zero = replace(P, time_err_c=tuple((k, (0.0, 0.0, 0.0)) for k, _ in P.time_err_c))
    r = run_scene(sc, policy=zero)
    xr, u = ref["max_s_theta"]
    assert abs(r["max_s_theta"] - xr) > 3.0 * (r["max_s_theta_err"] + u)


def test_time_term_scales_with_the_time_tolerance():
    sc = Scene(fd_star=10.0)
    tol = R.time_tolerance(sc)
    c = dict(P.time_err_c)
    assert R.time_regime(sc, tol) == R.LIMITED
    assert R.time_error(P, "t99", tol, 2.0, sc) == pytest.approx(c["t99"][R.LIMITED] * tol * 2.0)
    assert R.time_error(P, "max_s_theta", tol, 2.0, sc) == pytest.approx(c["max_s_theta"][R.LIMITED] * tol**1.25 * 2.0)
    assert R.time_error(P, "unknown key", tol, 2.0, sc) == 0.0
    assert all(x > 0.0 for v in c.values() for x in v)
    assert R.time_regime(Scene(mu0=-5e3, mu=0.0), tol) == R.FREE and R.time_regime(Scene(), tol) == R.FREE
    fast = Scene(fd_star=1e5)
    assert R.time_regime(fast, R.time_tolerance(fast)) == R.FAST


FREE_SWELLING = Scene(mu0=-5e3, mu=0.0, rtol=1e-4, times=(1e-6, 1e-5, 1e-4))


@pytest.fixture(scope="module")
def free_swelling():
    return run_scene(FREE_SWELLING), converged(FREE_SWELLING, cells=(400, 800), tol=1e-9)


def test_requested_a_at_times_meet_rtol_relative_to_the_size_change(free_swelling):
    """`scene --mu0 -5e3 --mu 0 --rtol 1e-4 --times 1e-6,1e-5,1e-4`: a(t) is a ladder target, so
    the ladder refines until a_at_err <= rtol |a0 - a_eq| and the values are within that of the
    converged ones."""
    r, ref = free_swelling
    span = ref["span"]
    assert r["resolved"] == 1
    for x, e, (xr, u) in zip(r["a_at"], r["a_at_err"], ref["a_at"]):
        assert e <= FREE_SWELLING.rtol * span
        assert abs(x - xr) <= FREE_SWELLING.rtol * span, (x, xr)
        assert abs(x - xr) <= e + u


def test_without_times_the_ladder_stops_on_its_own_targets(free_swelling):
    """The same scene without times stops earlier: the refinement is for a(t)."""
    r, _ = free_swelling
    plain = run_scene(FREE_SWELLING.replace(times=()))
    assert max(plain["levels"]) < max(r["levels"])


def test_fields_agree_with_the_scene_a_at(free_swelling):
    """The surface of the fields (the finest grid's r at R = 1) at the same rtol agrees with the
    scene's a(t) within rtol of the size change."""
    r, ref = free_swelling
    ds = scene_fields(FREE_SWELLING, FREE_SWELLING.times)
    a_fields = ds["r"].values[:, -1]
    for af, x, (xr, _) in zip(a_fields, r["a_at"], ref["a_at"]):
        assert abs(af - x) <= FREE_SWELLING.rtol * ref["span"]
        assert abs(af - xr) <= FREE_SWELLING.rtol * ref["span"]


def test_unmet_a_at_target_is_reported():
    """A cell budget too small for a(t) at rtol 1e-4: not resolved, and the warning says so."""
    small = replace(P, max_cells=96)
    r = run_scene(FREE_SWELLING, policy=small)
    assert r["resolved"] == 0
    assert r["warnings"] and "a_at" in r["warnings"][0]


def test_fixed_grid_a_at_is_the_cell_volume_dense_output():
    """On one grid a(t) comes from the state's dense output (a = (3 v_N)**(1/3) of the snapshot),
    the same numbers as the fields' surface, and within 2e-4 of the size change of the converged
    a(t) on 96 cells where the Hermite of a(t) alone was 3e-3 off over long late steps."""
    sc = Scene(mu0=-5e3, mu=0.0, cells=96, rtol=1e-3, times=(2e-3, 1e-2, 3e-2))
    r = run_scene(sc)
    ds = scene_fields(sc, sc.times)
    assert r["a_at"] == pytest.approx(list(ds["r"].values[:, -1]), rel=1e-12)
    ref = converged(sc.replace(cells=None), cells=(400, 800), tol=1e-8)
    for x, (xr, u) in zip(r["a_at"], ref["a_at"]):
        assert abs(x - xr) <= 2e-4 * ref["span"] + u, (x, xr)
    assert math.isfinite(sum(r["a_at"]))
