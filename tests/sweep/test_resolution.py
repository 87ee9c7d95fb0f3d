"""The resolution policy of run_scene (cells=None; solver.resolution, its constants in
solver.policy): what each scene computes, and that the shortcuts agree with the plain ladder
within the tolerance.

- first grid from the drying Peclet number Pe = F_d*/D(J_eq) and rtol;
- the ladder's error estimate never stricter with three levels than with two;
- fast drying (Pe >= pe_split): the stress peak and t_crossover from runs stopped at the peak, the
  time course from coarse runs to equilibrium with their own estimates; the result agrees with
  the single ladder of full runs within rtol; the peak runs use the skin grid (cells concentrated
  where the drying front passes before the peak), which converges to the clustered grid's limit;
- the time tolerance is rtol for Pe >= pe_loose_time, rtol/4 below;
- studies schedule the expensive scenes first;
- the ladder itself, driven by a synthetic second-order observable instead of the solver, stops
  at the first level whose estimate meets rtol and its Richardson value is exact for it.
"""

import math
from dataclasses import replace

import pytest

from solver import resolution as R
from solver.physics import drying_peclet
from solver.policy import DEFAULT_POLICY as P
from sweep.pipeline.checkpoint import Schema
from sweep.pipeline.execute import InProcess, fan_out_study
from sweep.scene import Scene, run_scene

first_grid = R.first_grid
SOLVE = R.solve_with(P)


def test_first_grid_grows_with_peclet_number_and_falls_with_rtol():
    fds = [1e3, 1e4, 1e5, 1e6]
    n = [first_grid(Scene(fd_star=f)) for f in fds]
    assert n == sorted(n) and n[0] < n[-1]
    assert all(x % 8 == 0 and P.min_cells <= x <= P.max_cells // 2 for x in n)
    pe = drying_peclet(Scene(fd_star=1e5))
    assert first_grid(Scene(fd_star=1e5)) == 8 * math.ceil(P.grid_c * pe**P.grid_q / 8 - 1e-9)
    # 100x tighter rtol: 10x the cells (capped); 10x looser: ~1/3
    assert first_grid(Scene(fd_star=1e4, rtol=1e-5)) == min(
        P.max_cells // 2, 8 * math.ceil(P.grid_c * drying_peclet(Scene(fd_star=1e4)) ** P.grid_q * 10 / 8 - 1e-9)
    )
    assert first_grid(Scene(fd_star=1e5, rtol=1e-2)) < first_grid(Scene(fd_star=1e5)) / 2
    # no finite drying limit: base_cells
    assert first_grid(Scene()) == P.base_cells
    assert first_grid(Scene(mu0=-5e3, mu=0.0)) == P.base_cells


def test_first_grid_lands_two_level_ladders_on_most_of_the_fracture_map_workload():
    fds = [10 ** (k / 3) for k in range(9, 16)]  # 1e3 .. 1e5 (cheap enough for the suite)
    runs = [run_scene(Scene(fd_star=f, beta=b)) for f in fds for b in (1.5, 1.85)]
    assert all(r["resolved"] == 1 for r in runs)
    two = sum(len(r["levels"]) == 2 for r in runs)
    assert two >= 0.8 * len(runs), [r["levels"] for r in runs]


def test_three_level_estimate_is_never_stricter_than_the_last_pair():
    # rtol 1e-4 at F_d* = 1e4 needs three levels; the estimate is the smaller of the two rules
    sc = Scene(fd_star=1e4, rtol=1e-4)
    _, _, tol = R.resolve(sc)
    lad = R.ladder(SOLVE, sc, tol, 48, P.targets, P)
    assert len(lad["levels"]) >= 3
    c, f = lad["levels"][-2], lad["levels"][-1]
    for k in P.targets:
        assert lad["errs"][k] <= abs(f[k] - c[k]) / 3.0


def test_time_tolerance_policy():
    assert R.resolve(Scene(fd_star=1e6))[2] == 1e-3
    assert R.resolve(Scene(fd_star=1e3))[2] == 1e-3 * P.time_tol_factor
    assert R.resolve(Scene(fd_star=1e3, cells=50))[2] == 1e-3  # one grid as asked: tol = rtol
    assert R.resolve(Scene())[2] == 1e-3 * P.time_tol_factor_free  # free drying
    assert R.resolve(Scene(mu0=-5e3, mu=0.0))[2] == 1e-3 * P.time_tol_factor_free  # swelling


@pytest.fixture(scope="module")
def split_and_plain():
    sc = Scene(fd_star=5e5, beta=1.85, times=(2e-6, 2e-5))
    assert drying_peclet(sc) >= P.pe_split
    split = run_scene(sc)
    plain = run_scene(sc, policy=replace(P, pe_split=math.inf))  # the single ladder of full runs
    return sc, split, plain


def test_fast_drying_splits_peak_and_time_course(split_and_plain):
    sc, split, plain = split_and_plain
    assert split["stopped"] == "peak" and plain["stopped"] == "settled"
    assert "time_levels" in split and "time_levels" not in plain
    assert max(split["time_levels"]) < max(split["levels"])  # the time course on coarser grids
    assert split["resolved"] == 1 and split["time_resolved"] == 1
    assert split["t99_err"] <= sc.rtol * split["t99"]
    assert split["status"] == "ok" and split["a_final"] == pytest.approx(split["a_eq"], rel=1e-4)


@pytest.mark.parametrize("key", ["max_s_theta", "t_crossover", "t99", "t50", "t90"])
def test_split_agrees_with_the_single_ladder_within_rtol(split_and_plain, key):
    sc, split, plain = split_and_plain
    assert split[key] == pytest.approx(plain[key], rel=sc.rtol)


def test_split_reports_a_at_the_requested_times(split_and_plain):
    sc, split, plain = split_and_plain
    span = abs(split["a0"] - split["a_eq"])
    for x, y in zip(split["a_at"], plain["a_at"]):
        assert abs(x - y) <= sc.rtol * span


def test_studies_run_the_expensive_scenes_first():
    scenes = [Scene(fd_star=f) for f in (1e2, 1e5, 1e4, 3e4)]
    order = []
    schema = Schema([("max_s_theta", "f8")])
    fan_out_study(scenes, [0, 1, 2, 3], 1, InProcess(), schema, lambda b: order.extend(b.idx.tolist()))
    assert order == [1, 3, 2, 0]


def test_default_ladder_also_resolves_t99():
    # free drying: max_s_theta is exact on any grid (surface, t = 0+), so before t99 joined the
    # stopping rule the ladder stopped at 48/96 cells with t99 off by 1.2e-3.  Reference:
    # SciPy BDF at rtol 1e-10, 200/400/800 cells, extrapolated (docs/bench_reference.json).
    r = run_scene(Scene())
    assert r["resolved"] == 1 and r["t99_err"] <= 1e-3 * r["t99"]
    assert r["t99"] == pytest.approx(1.423093e-4, rel=1e-3)
    for sc in (Scene(fd_star=1e4), Scene(mu0=-5e3, mu=0.0)):
        r = run_scene(sc)
        assert r["t99_err"] is not None and r["t99_err"] <= sc.rtol * r["t99"]


def test_split_reports_the_last_release_at_the_peak_ladder_accuracy(split_and_plain):
    sc, split, plain = split_and_plain
    assert split["recaps"] == 0 and split["t_crossover_last"] == split["t_crossover"]
    assert split["min_J"] > 1.0


# The skin grid of the fast-drying peak ladder (solver.resolution.skin_radius, kernels.grid.skin_faces).
@pytest.fixture(scope="module")
def skin_ladder():
    sc = Scene(fd_star=1e6, beta=1.85)
    _, _, tol = R.resolve(sc)
    r_skin, pilots = R.skin_radius(SOLVE, sc, tol, P)
    lad = R.ladder(SOLVE, sc, tol, R.skin_first_grid(sc), P.targets, P, peak_drop=P.peak_drop, times=(), r_skin=r_skin)
    return sc, tol, r_skin, pilots, R.ladder_result(sc, lad, P.targets, P)


def test_fast_drying_peak_ladder_runs_on_the_skin_grid(skin_ladder):
    sc, tol, r_skin, pilots, res = skin_ladder
    full = run_scene(sc)
    assert full["grid"] == "skin+clustered" and full["r_skin"] == r_skin
    assert full["levels"] == res["levels"] and full["max_s_theta"] == res["max_s_theta"]
    assert len(pilots) == 2 and all(p["cells"] == P.skin_pilot_cells and p["stopped"] == "peak" for p in pilots)
    assert full["steps"] == res["steps"] + sum(p["steps"] for p in pilots) + sum(
        SOLVE(sc, n, tol)["steps"] for n in full["time_levels"]
    )


def test_skin_zone_covers_the_front_of_the_finest_peak_run(skin_ladder):
    # sharp-front mass balance at the finest run's stop: the dried reference shell reaches R_s
    sc, tol, r_skin, pilots, res = skin_ladder
    a0, aeq, a_stop = res["a0"], res["a_eq"], res["a_stop"]
    R_s = (1.0 - (a0**3 - a_stop**3) / (a0**3 - aeq**3)) ** (1.0 / 3.0)
    assert 0.5 < r_skin < R_s < 1.0
    assert (1.0 - r_skin) == pytest.approx(P.skin_margin * (1.0 - R_s), rel=0.1)  # pilots: within 10 %


def test_skin_ladder_is_within_its_estimate_of_a_fine_skin_reference(skin_ladder):
    sc, tol, r_skin, pilots, res = skin_ladder
    assert res["resolved"] == 1 and len(res["levels"]) == 2
    fine = [SOLVE(sc, n, tol, peak_drop=P.peak_drop, times=(), r_skin=r_skin) for n in (1024, 2048)]
    for k in P.targets:
        ref = fine[1][k] + (fine[1][k] - fine[0][k]) / 3.0
        assert abs(res[k] - ref) <= res[k + "_err"] <= sc.rtol * abs(ref)


def test_skin_and_clustered_grids_converge_to_the_same_peak(skin_ladder):
    # the clustered grid needs 4x the cells for the same accuracy here (pre-asymptotic, order ~1.3)
    sc, tol, r_skin, pilots, res = skin_ladder
    c = [SOLVE(sc, n, tol, peak_drop=P.peak_drop, times=()) for n in (688, 1376)]
    for k in P.targets:
        ref = c[1][k] + (c[1][k] - c[0][k]) / 3.0
        assert res[k] == pytest.approx(ref, rel=sc.rtol)
    assert max(res["levels"]) * 4 <= 1376


def test_skin_radius_margin_does_not_move_the_result_beyond_rtol(skin_ladder):
    sc, tol, r_skin, pilots, res = skin_ladder
    wide = replace(P, skin_margin=1.5)
    r2, _ = R.skin_radius(R.solve_with(wide), sc, tol, wide)
    assert r2 < r_skin
    lad = R.ladder(
        R.solve_with(wide),
        sc,
        tol,
        R.skin_first_grid(sc, wide),
        P.targets,
        wide,
        peak_drop=P.peak_drop,
        times=(),
        r_skin=r2,
    )
    other = R.ladder_result(sc, lad, P.targets, wide)
    for k in P.targets:
        assert other[k] == pytest.approx(res[k], rel=sc.rtol)


def test_skin_pilots_shrink_with_a_loose_tolerance():
    # at rtol 1e-2 the first skin grid is ~56 cells: pilots of half that, not 48
    sc = Scene(fd_star=1e6, rtol=1e-2)
    n1 = R.skin_first_grid(sc)
    r_skin, pilots = R.skin_radius(SOLVE, sc, R.resolve(sc)[2], P)
    assert all(p["cells"] == max(P.min_cells, 8 * math.ceil(n1 / 16)) < P.skin_pilot_cells for p in pilots)
    r48, _ = R.skin_radius(SOLVE, Scene(fd_star=1e6), 1e-2, P)  # 48-cell pilots (default rtol), same time tolerance
    assert abs((1 - r_skin) / (1 - r48) - 1) < 0.05


def test_last_level_uses_the_cell_budget():
    # free drying needs 48/96/192/384 for t99 at rtol 1e-3; with a 320-cell budget the last level
    # is 320 (ratio 5/3 >= LAST_RATIO_MIN), extrapolated with r**2 - 1 = 16/9 instead of 3
    ref = run_scene(Scene())
    assert ref["levels"] == [48, 96, 192, 384]
    small = replace(P, max_cells=320)
    sc = Scene()
    lad = R.ladder(
        R.solve_with(small),
        sc,
        R.resolve(sc, small)[2],
        48,
        P.targets + P.time_reported,
        small,
        done_keys=P.targets + P.time_targets,
    )
    assert [lv["cells"] for lv in lad["levels"]] == [48, 96, 192, 320]
    c, f = lad["levels"][-2], lad["levels"][-1]
    assert lad["extrap"]["t99"] == f["t99"] + (f["t99"] - c["t99"]) / (16.0 / 9.0)
    assert lad["extrap"]["t99"] == pytest.approx(ref["t99"], rel=sc.rtol)
    assert R.next_cells(320, small) is None and R.next_cells(220, small) is None
    assert R.next_cells(200, small) == 320 and R.next_cells(160, small) == 320


# The ladder's rules on a synthetic solve (no solver): x and y are exactly second order,
# x(N) = x* + C / N**2, so the fine grid's true error is C / N_fine**2 and the order-2 Richardson
# value is x* itself (to rounding) for any refinement ratio; z has a third-order term D / N**3 too.
SYNTH = {"x": (2.0, 50.0, 0.0), "y": (-3.0, 2000.0, 0.0), "z": (1.0, 10.0, 100.0)}  # key: (x*, C, D)


def synthetic_solve(calls, fail_at=None):
    def solve(scene, cells, tol, *, trace_rows=0, peak_drop=0.0, times=None, r_skin=None):
        calls.append(dict(cells=cells, tol=tol, trace_rows=trace_rows, peak_drop=peak_drop, times=times, r_skin=r_skin))
        bad = cells == fail_at
        out = {k: xs + c / cells**2 + d / cells**3 for k, (xs, c, d) in SYNTH.items()}
        out.update(
            cells=cells,
            status_code=2 if bad else 0,
            status="max_steps" if bad else "ok",
            message="m",
            wall_s=0.5,
            steps=cells,
            rhs_evals=3 * cells,
            rejected=1,
            a_at=[],
            a0=2.0,
            a_eq=1.0,
            a_final=1.0,
            t_final=1.0,
        )
        return out

    return solve


SYNTH_POLICY = replace(P, targets=("x",), extrapolated=("x", "y", "z"))
SYNTH_SCENE = Scene(rtol=1e-3)


def test_ladder_on_a_second_order_observable_stops_at_the_first_pair_that_meets_rtol():
    """Pair (N, 2N) estimate |x_2N - x_N| / 3 = C / (2N)**2, the fine grid's true error: for
    x* = 2, C = 50 and rtol 1e-3 the first pair meeting it is (96, 192) (6.8e-4 relative; (48, 96):
    2.7e-3), so a ladder from 96 stops after two levels, its Richardson value is x*."""
    calls = []
    lad = R.ladder(synthetic_solve(calls), SYNTH_SCENE, 2.5e-4, 96, ("x",), SYNTH_POLICY)
    assert [c["cells"] for c in calls] == [96, 192] and lad["done"]
    assert all(c["tol"] == 2.5e-4 for c in calls)
    assert lad["errs"]["x"] == pytest.approx(50.0 / 192**2, rel=1e-9)
    assert lad["extrap"]["x"] == pytest.approx(2.0, rel=1e-13) and lad["extrap"]["y"] == pytest.approx(-3.0, rel=1e-13)
    out = R.ladder_result(SYNTH_SCENE, lad, ("x",), SYNTH_POLICY)
    assert out["x"] == lad["extrap"]["x"] and out["x_err"] == lad["errs"]["x"] and "y_err" not in out
    assert out["resolved"] == 1 and out["extrapolated"] and out["levels"] == [96, 192]
    assert out["steps"] == 96 + 192 and out["rhs_evals"] == 3 * 288 and out["rejected"] == 2 and out["wall_s"] == 1.0


def test_ladder_from_three_levels_uses_the_change_of_the_extrapolation():
    """From 48: the pair (48, 96) misses rtol (2.7e-3); at (96, 192) the extrapolated value has not
    moved (exact for order 2), so the estimate is that change, ~1e-16, below the pair rule's."""
    calls = []
    lad = R.ladder(synthetic_solve(calls), SYNTH_SCENE, 2.5e-4, 48, ("x",), SYNTH_POLICY)
    assert [c["cells"] for c in calls] == [48, 96, 192] and lad["done"]
    assert lad["errs"]["x"] < 1e-12 < 50.0 / 192**2


def test_ladder_stops_on_done_keys_and_still_estimates_every_target():
    """y (x* = -3, C = 2000) is 1.8e-2 off at 192 cells: with done_keys = (x,) the ladder stops on
    x at (96, 192) and reports y's estimate, above rtol; with both done it goes on to 384, where
    y's extrapolation has not moved."""
    calls = []
    lad = R.ladder(synthetic_solve(calls), SYNTH_SCENE, 2.5e-4, 96, ("x", "y"), SYNTH_POLICY, done_keys=("x",))
    assert [c["cells"] for c in calls] == [96, 192] and lad["done"]
    assert lad["errs"]["y"] == pytest.approx(2000.0 / 192**2, rel=1e-9) and lad["errs"]["y"] > 1e-3 * 3.0
    calls.clear()
    lad = R.ladder(synthetic_solve(calls), SYNTH_SCENE, 2.5e-4, 96, ("x", "y"), SYNTH_POLICY)
    assert lad["done"] and [c["cells"] for c in calls] == [96, 192, 384]  # y's change of extrapolation


def test_ladder_at_its_cell_budget_extrapolates_with_the_shorter_ratio_and_says_it_is_not_resolved():
    """max_cells 160: 48, 96, then 160 (ratio 5/3 >= last_ratio_min), Richardson with r**2 - 1 = 16/9
    is still exact for order 2 (x); z's third-order term leaves its extrapolation 2.5e-5 off, so
    at rtol 1e-9 the ladder ends there with resolved = 0; only the last level is asked for the
    trace, and the peak-stop, times and skin arguments reach every solve."""
    small = replace(SYNTH_POLICY, max_cells=160)
    sc = Scene(rtol=1e-9)
    calls = []
    lad = R.ladder(
        synthetic_solve(calls), sc, 1e-9, 48, ("x", "z"), small, trace_rows=7, peak_drop=0.05, times=(), r_skin=0.9
    )
    assert [c["cells"] for c in calls] == [48, 96, 160] and not lad["done"]
    assert [c["trace_rows"] for c in calls] == [0, 0, 7]
    assert all(c["peak_drop"] == 0.05 and c["times"] == () and c["r_skin"] == 0.9 for c in calls)
    assert lad["extrap"]["x"] == pytest.approx(2.0, rel=1e-13)
    z_c, z_f = (1.0 + 10.0 / n**2 + 100.0 / n**3 for n in (96, 160))
    assert lad["extrap"]["z"] == z_f + (z_f - z_c) / (16.0 / 9.0)
    assert abs(lad["extrap"]["z"] - 1.0) == pytest.approx(2.54e-5, rel=1e-2)
    out = R.ladder_result(sc, lad, ("x", "z"), small)
    assert out["resolved"] == 0 and "above rtol = 1e-09 at the finest grid (160 cells)" in out["message"]


def test_a_failed_level_ends_the_ladder_without_an_estimate():
    calls = []
    lad = R.ladder(synthetic_solve(calls, fail_at=96), SYNTH_SCENE, 2.5e-4, 48, ("x",), SYNTH_POLICY)
    assert [c["cells"] for c in calls] == [48, 96] and not lad["done"]
    out = R.ladder_result(SYNTH_SCENE, lad, ("x",), SYNTH_POLICY)
    assert out["resolved"] == -1 and not out["extrapolated"] and out["x_err"] is None
    assert out["status_code"] == 2 and out["x"] == 2.0 + 50.0 / 96**2  # the failed level's own value


def test_run_uses_the_given_solve_and_policy_on_every_grid():
    """run (run_scene) takes the solve and the policy it is given for every run: pilots, peak
    ladder and time course.  A 48-cell budget puts the pilots and the peak ladder on 24/48 (the
    default policy: 56/112), and the time course on 48/96 (a ladder's second level is always twice
    its first, here time_first_grid = 48)."""
    calls = []
    small = replace(P, max_cells=48)
    real = R.solve_with(small)

    def solve(scene, cells, tol, **kw):
        calls.append(cells)
        return real(scene, cells, tol, **kw)

    sc = Scene(fd_star=1e6, rtol=1e-2)
    r = R.run(sc, policy=small, solve=solve)
    assert calls == [24, 24, 24, 48, 48, 96]  # two pilots, the peak ladder, the time course
    assert r["levels"] == [24, 48] and r["time_levels"] == [48, 96] and r["resolved"] == 0
    assert r["warnings"] and "max_cells = 48" in r["warnings"][0]
    assert run_scene(sc)["levels"] == [56, 112]


# Slow (-m slow): the ladder's promise against fine grids.  A reference per scene from full runs on
# 400/800/1600 clustered cells at time tolerance 1e-6 (rtol/1000), order-2 extrapolated; measured
# observed orders 1.82 (free drying t99, still pre-asymptotic) to 2.02, ~12 s for all scenes.
SLOW = {  # scene, the stopping keys whose reference is in the asymptotic range (order ~2)
    "free drying": (Scene(), ("t99",)),
    "F_d* = 1e3": (Scene(fd_star=1e3), ("max_s_theta",)),
    "F_d* = 1e4": (Scene(fd_star=1e4), ("max_s_theta", "t_crossover", "t99")),
    "F_d* = 1e5": (Scene(fd_star=1e5), ("max_s_theta", "t_crossover", "t99")),
    "mu = -2e4, F_d* = 1e4": (Scene(mu=-2e4, fd_star=1e4), ("max_s_theta", "t_crossover", "t99")),
    "beta = 2.5, F_d* = 1e4": (Scene(beta=2.5, fd_star=1e4), ("max_s_theta", "t_crossover", "t99")),
    "swelling": (Scene(mu0=-5e3, mu=0.0), ()),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SLOW))
def test_resolved_results_meet_rtol_against_a_fine_grid_reference(name):
    """Every stopping key (max_s_theta, t_crossover, t99) of a resolved result is within rtol of the
    fine reference; where the reference is in the asymptotic range (observed order 2 +- 0.25,
    the Richardson premise of the ladder) its error estimate bounds the true error too."""
    sc, asymptotic = SLOW[name]
    r = run_scene(sc)
    assert r["resolved"] == 1
    fine = [SOLVE(sc, n, 1e-6) for n in (400, 800, 1600)]
    for k in ("max_s_theta", "t_crossover", "t99"):
        v = [lv[k] for lv in fine]
        if v[0] is None:
            assert r[k] is None, k
            continue
        d1, d2 = v[1] - v[0], v[2] - v[1]
        ref = v[2] + d2 / 3.0 if k in asymptotic else v[2]
        assert abs(r[k] - ref) <= sc.rtol * abs(ref), (k, r[k], ref)
        if k in asymptotic:
            assert d1 * d2 > 0 and 1.75 <= math.log2(d1 / d2) <= 2.25, (k, v)
            assert abs(r[k] - ref) <= r[k + "_err"], (k, r[k], ref, r[k + "_err"])


def test_grid_term_of_a_pre_asymptotic_pair_bounds_any_order():
    """An observable of order 1, w(N) = w* + C/N: the order-2 value of the pair (48, 96) is off by
    C/(3 48), twice the pair rule |w_96 - w_48| / 3.  Below n_order2 (and for the any-order keys,
    t50) the grid term is r/(r**2 - 1) of the difference, which is that error exactly:
    the bound for any order >= 1 is tight at order 1."""
    ws, C = 1.0, 0.3
    coarse, fine = (
        {"cells": 48, "w": ws + C / 48, "t50": ws + C / 48},
        {"cells": 96, "w": ws + C / 96, "t50": ws + C / 96},
    )
    true = abs(R.extrapolate(coarse, fine, "w") - ws)
    assert true == pytest.approx(C / (3 * 48), rel=1e-12)
    assert R.grid_term(P, "w", coarse, fine) == pytest.approx(true / 2, rel=1e-12)  # order 2 assumed: short
    assert R.grid_term(P, "w", coarse, fine, n_order2=96) == pytest.approx(true, rel=1e-12)
    assert R.grid_term(P, "w", coarse, fine, n_order2=48) == pytest.approx(true / 2, rel=1e-12)  # 48 is at order 2
    assert "t50" in P.any_order and R.grid_term(P, "t50", coarse, fine) == pytest.approx(true, rel=1e-12)


def test_order2_grid_is_the_first_grid_at_order2_rtol():
    """Pairs from the first grid at rtol 1e-3 on are taken at order 2: no looser grid term (and so
    no extra level) at rtol <= 1e-3; at rtol 1e-2 the first pairs of drying are below it."""
    assert P.order2_rtol == 1e-3
    for fd in (1e3, 1e4, 1e5, 3e5):
        sc = Scene(fd_star=fd)
        assert R.order2_grid(sc) == first_grid(sc)
        assert R.order2_grid(sc, skin=True) == R.skin_first_grid(sc)
        assert first_grid(sc.replace(rtol=1e-4)) >= R.order2_grid(sc)
    assert first_grid(Scene(fd_star=3e5, rtol=1e-2)) < R.order2_grid(Scene(fd_star=3e5, rtol=1e-2))
    assert R.order2_grid(Scene()) == 0 and R.order2_grid(Scene(mu0=-5e3, mu=0.0)) == 0
