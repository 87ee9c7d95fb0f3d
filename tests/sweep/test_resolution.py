"""The resolution policy of run_scene (cells=None): what each scene computes, and that the shortcuts
agree with the plain ladder within the tolerance.

- first grid from the drying Peclet number Pe = F_d*/D(J_eq) and rtol;
- the ladder's error estimate never stricter with three levels than with two;
- fast drying (Pe >= PE_SPLIT): the stress peak and t_crossover from runs stopped at the peak, the
  time course from coarse runs to equilibrium with their own estimates; the result agrees with
  the single ladder of full runs within rtol; the peak runs use the skin grid (cells concentrated
  where the drying front passes before the peak), which converges to the clustered grid's limit;
- the time tolerance is rtol for Pe >= PE_LOOSE_TIME, rtol/4 below;
- studies schedule the expensive scenes first.
"""
import math

import pytest

from sweep import scene as S
from sweep.execute import InProcess, run_study
from sweep.scene import Scene, first_grid, run_scene


def test_first_grid_grows_with_peclet_number_and_falls_with_rtol():
    fds = [1e3, 1e4, 1e5, 1e6]
    n = [first_grid(Scene(fd_star=f)) for f in fds]
    assert n == sorted(n) and n[0] < n[-1]
    assert all(x % 8 == 0 and S.MIN_CELLS <= x <= S.MAX_CELLS // 2 for x in n)
    pe = S.drying_peclet(Scene(fd_star=1e5))
    assert first_grid(Scene(fd_star=1e5)) == 8 * math.ceil(S.GRID_C * pe ** S.GRID_Q / 8 - 1e-9)
    # 100x tighter rtol: 10x the cells (capped); 10x looser: ~1/3
    assert first_grid(Scene(fd_star=1e4, rtol=1e-5)) == min(S.MAX_CELLS // 2, 8 * math.ceil(
        S.GRID_C * S.drying_peclet(Scene(fd_star=1e4)) ** S.GRID_Q * 10 / 8 - 1e-9))
    assert first_grid(Scene(fd_star=1e5, rtol=1e-2)) < first_grid(Scene(fd_star=1e5)) / 2
    # no finite drying limit: BASE_CELLS
    assert first_grid(Scene()) == S.BASE_CELLS
    assert first_grid(Scene(mu0=-5e3, mu=0.0)) == S.BASE_CELLS


def test_first_grid_lands_two_level_ladders_on_most_of_the_fracture_map_workload():
    fds = [10 ** (k / 3) for k in range(9, 16)]   # 1e3 .. 1e5 (cheap enough for the suite)
    runs = [run_scene(Scene(fd_star=f, beta=b)) for f in fds for b in (1.5, 1.85)]
    assert all(r["resolved"] == 1 for r in runs)
    two = sum(len(r["levels"]) == 2 for r in runs)
    assert two >= 0.8 * len(runs), [r["levels"] for r in runs]


def test_three_level_estimate_is_never_stricter_than_the_last_pair(monkeypatch):
    # rtol 1e-4 at F_d* = 1e4 needs three levels; the estimate is the smaller of the two rules
    sc = Scene(fd_star=1e4, rtol=1e-4)
    _, _, tol = S.resolve(sc)
    lad = S._ladder(sc, tol, 48, S.TARGETS)
    assert len(lad["levels"]) >= 3
    c, f = lad["levels"][-2], lad["levels"][-1]
    for k in S.TARGETS:
        assert lad["errs"][k] <= abs(f[k] - c[k]) / 3.0


def test_time_tolerance_policy():
    assert S.resolve(Scene(fd_star=1e6))[2] == 1e-3
    assert S.resolve(Scene(fd_star=1e3))[2] == 1e-3 * S.TIME_TOL_FACTOR
    assert S.resolve(Scene(fd_star=1e3, cells=50))[2] == 1e-3      # one grid as asked: tol = rtol
    assert S.resolve(Scene())[2] == 1e-3 * S.TIME_TOL_FACTOR         # free drying


@pytest.fixture(scope="module")
def split_and_plain():
    sc = Scene(fd_star=5e5, beta=1.85, times=(2e-6, 2e-5))
    assert S.drying_peclet(sc) >= S.PE_SPLIT
    split = run_scene(sc)
    old = S.PE_SPLIT
    S.PE_SPLIT = math.inf
    try:
        plain = run_scene(sc)
    finally:
        S.PE_SPLIT = old
    return sc, split, plain


def test_fast_drying_splits_peak_and_time_course(split_and_plain):
    sc, split, plain = split_and_plain
    assert split["stopped"] == "peak" and plain["stopped"] == "settled"
    assert "time_levels" in split and "time_levels" not in plain
    assert max(split["time_levels"]) < max(split["levels"])     # the time course on coarser grids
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
    run_study(scenes, [0, 1, 2, 3], 1, InProcess(), lambda pairs: order.extend(i for i, _ in pairs))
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


# The skin grid of the fast-drying peak ladder (sweep.scene.skin_radius, kernels.grid.skin_faces).
@pytest.fixture(scope="module")
def skin_ladder():
    sc = Scene(fd_star=1e6, beta=1.85)
    _, _, tol = S.resolve(sc)
    r_skin, pilots = S.skin_radius(sc, tol)
    lad = S._ladder(sc, tol, S.skin_first_grid(sc), S.TARGETS, peak_drop=S.PEAK_DROP, times=(), r_skin=r_skin)
    return sc, tol, r_skin, pilots, S._ladder_result(sc, lad, S.TARGETS)


def test_fast_drying_peak_ladder_runs_on_the_skin_grid(skin_ladder):
    sc, tol, r_skin, pilots, res = skin_ladder
    full = run_scene(sc)
    assert full["grid"] == "skin+clustered" and full["r_skin"] == r_skin
    assert full["levels"] == res["levels"] and full["max_s_theta"] == res["max_s_theta"]
    assert len(pilots) == 2 and all(p["cells"] == S.SKIN_PILOT_CELLS and p["stopped"] == "peak" for p in pilots)
    assert full["steps"] == res["steps"] + sum(p["steps"] for p in pilots) + sum(
        S.solve_on_grid(sc, n, tol)["steps"] for n in full["time_levels"])


def test_skin_zone_covers_the_front_of_the_finest_peak_run(skin_ladder):
    # sharp-front mass balance at the finest run's stop: the dried reference shell reaches R_s
    sc, tol, r_skin, pilots, res = skin_ladder
    a0, aeq, a_stop = res["a0"], res["a_eq"], res["a_stop"]
    R_s = (1.0 - (a0**3 - a_stop**3) / (a0**3 - aeq**3)) ** (1.0 / 3.0)
    assert 0.5 < r_skin < R_s < 1.0
    assert (1.0 - r_skin) == pytest.approx(S.SKIN_MARGIN * (1.0 - R_s), rel=0.1)   # pilots: within 10 %


def test_skin_ladder_is_within_its_estimate_of_a_fine_skin_reference(skin_ladder):
    sc, tol, r_skin, pilots, res = skin_ladder
    assert res["resolved"] == 1 and len(res["levels"]) == 2
    fine = [S.solve_on_grid(sc, n, tol, peak_drop=S.PEAK_DROP, times=(), r_skin=r_skin) for n in (1024, 2048)]
    for k in S.TARGETS:
        ref = fine[1][k] + (fine[1][k] - fine[0][k]) / 3.0
        assert abs(res[k] - ref) <= res[k + "_err"] <= sc.rtol * abs(ref)


def test_skin_and_clustered_grids_converge_to_the_same_peak(skin_ladder):
    # the clustered grid needs 4x the cells for the same accuracy here (pre-asymptotic, order ~1.3)
    sc, tol, r_skin, pilots, res = skin_ladder
    c = [S.solve_on_grid(sc, n, tol, peak_drop=S.PEAK_DROP, times=()) for n in (688, 1376)]
    for k in S.TARGETS:
        ref = c[1][k] + (c[1][k] - c[0][k]) / 3.0
        assert res[k] == pytest.approx(ref, rel=sc.rtol)
    assert max(res["levels"]) * 4 <= 1376


def test_skin_radius_margin_does_not_move_the_result_beyond_rtol(skin_ladder, monkeypatch):
    sc, tol, r_skin, pilots, res = skin_ladder
    monkeypatch.setattr(S, "SKIN_MARGIN", 1.5)
    r2, _ = S.skin_radius(sc, tol)
    assert r2 < r_skin
    lad = S._ladder(sc, tol, S.skin_first_grid(sc), S.TARGETS, peak_drop=S.PEAK_DROP, times=(), r_skin=r2)
    other = S._ladder_result(sc, lad, S.TARGETS)
    for k in S.TARGETS:
        assert other[k] == pytest.approx(res[k], rel=sc.rtol)


def test_skin_pilots_shrink_with_a_loose_tolerance():
    # at rtol 1e-2 the first skin grid is ~56 cells: pilots of half that, not 48
    sc = Scene(fd_star=1e6, rtol=1e-2)
    n1 = S.skin_first_grid(sc)
    r_skin, pilots = S.skin_radius(sc, S.resolve(sc)[2])
    assert all(p["cells"] == max(S.MIN_CELLS, 8 * math.ceil(n1 / 16)) < S.SKIN_PILOT_CELLS for p in pilots)
    r48, _ = S.skin_radius(Scene(fd_star=1e6), 1e-2)   # 48-cell pilots (default rtol), same time tolerance
    assert abs((1 - r_skin) / (1 - r48) - 1) < 0.05


def test_last_level_uses_the_cell_budget(monkeypatch):
    # free drying needs 48/96/192 for t99 at rtol 1e-3; with a 160-cell budget the last level is
    # 160 (ratio 5/3 >= LAST_RATIO_MIN), extrapolated with r**2 - 1 = 16/9 instead of 3
    ref = run_scene(Scene())
    assert ref["levels"] == [48, 96, 192]
    monkeypatch.setattr(S, "MAX_CELLS", 160)
    sc = Scene()
    lad = S._ladder(sc, S.resolve(sc)[2], 48, S.TARGETS + S.TIME_REPORTED, done_keys=S.TARGETS + S.TIME_TARGETS)
    assert [lv["cells"] for lv in lad["levels"]] == [48, 96, 160]
    c, f = lad["levels"][-2], lad["levels"][-1]
    assert lad["extrap"]["t99"] == f["t99"] + (f["t99"] - c["t99"]) / (16.0 / 9.0)
    assert lad["extrap"]["t99"] == pytest.approx(ref["t99"], rel=sc.rtol)
    assert S._next_cells(160) is None and S._next_cells(110) is None and S._next_cells(100) == 160
    assert S._next_cells(80) == 160
