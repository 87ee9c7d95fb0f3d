"""The finite-volume scene solver: exact limits, conservation, anchors and convergence."""

import math

import numpy as np
import pytest

from kernels import grid, params, solve
from kernels.fv import FREE, rhs_mode
from kernels.laws import a_eq, surface_J
from kernels.state import NTRACE_COLS, OBS, scratch
from kernels.status import S_METHOD, S_OK, S_TMAX
from sweep.scene import Scene, run_scene

W, ALPHA, CHI, BETA = 1.28e-4, 250.0, 0.4, 1.5
MAT = params.material(w=W, alpha=ALPHA, chi=CHI, beta=BETA)


def problem(dvref, Rc, mu_star, fd_star=math.inf):
    return params.problem(params.Geometry(dvref, Rc), MAT, params.ambient(mu_star=mu_star, fd_star=fd_star))


def outputs(times=(), trace_rows=0):
    times = np.asarray(times, dtype=float)
    return params.Outputs(times, np.zeros(times.shape), np.zeros((trace_rows, NTRACE_COLS)), OBS.new())


def state(cells, J0, kind="clustered"):
    R_f = grid.reference_faces(cells, kind)
    dvref, Rc = grid.geometry(R_f)
    return grid.uniform_state(R_f, J0), dvref, Rc


def test_uniform_equilibrium_is_a_fixed_point_of_the_discrete_model():
    for mu in (0.0, -5e3):
        a = a_eq(mu, W, ALPHA, CHI)
        v, dvref, Rc = state(50, a**3)
        work, _, surf, _ = scratch(50)
        f = np.zeros(50)
        assert rhs_mode(v, problem(dvref, Rc, mu), FREE, work, surf, f) == 0
        # |dv/dt| relative to the fluxes the same state sees out of equilibrium
        f_off = np.zeros(50)
        rhs_mode(v, problem(dvref, Rc, mu - 100.0), FREE, work, surf, f_off)
        assert np.max(np.abs(f)) < 1e-9 * np.max(np.abs(f_off))


def test_scene_started_at_equilibrium_stays_there():
    a = a_eq(-5e3, W, ALPHA, CHI)
    cells = 30
    v, dvref, Rc = state(cells, a**3)
    v0 = v.copy()
    out = outputs(times=(1e-3, 1.0))
    a_at = out.a_at
    ctl = params.control(a0=a, a_eq=a + 1e-3, tol=1e-3, h0=1e-6, t_max=10.0, max_steps=10000, settle=1e-5)
    amb = params.ambient(mu_star=-5e3, fd_star=math.inf)
    geo = params.Geometry(dvref, Rc)
    st = solve.solve_scene(solve.M_ROS2, v, geo, MAT, amb, ctl, out, scratch(cells), solve.NO_SNAPSHOTS(cells))
    # a_eq passed as a + 1e-3 so the loop cannot 'settle': it must run to t_max and stay put
    assert st == S_TMAX
    assert np.max(np.abs(v - v0) / v0) < 1e-10
    assert np.allclose(a_at, a, rtol=1e-10)


def test_free_drying_conserves_solid_and_keeps_J_above_one():
    r = run_scene(Scene(cells=60), trace_rows=0)
    assert r["status"] == "ok" and r["min_J"] > 1.0
    # solid volume from the final state: sum of (1 - phi) over current cell volumes
    R_f = grid.reference_faces(60, "clustered")
    dvref, Rc = grid.geometry(R_f)
    # rerun through the kernel to get the final state
    aeq = a_eq(-5e3, W, ALPHA, CHI)
    a0 = a_eq(0.0, W, ALPHA, CHI)
    v = grid.uniform_state(R_f, a0**3)
    ctl = params.control(a0=a0, a_eq=aeq, tol=1e-3, h0=1e-14, t_max=1e6, max_steps=10**6, settle=1e-5)
    amb = params.ambient(mu_star=-5e3, fd_star=math.inf)
    st = solve.solve_scene(
        solve.M_ROS2, v, params.Geometry(dvref, Rc), MAT, amb, ctl, outputs(), scratch(60), solve.NO_SNAPSHOTS(60)
    )
    assert st == S_OK
    r3 = np.concatenate(([0.0], 3.0 * v))  # r^3 at faces
    cell_vol = (r3[1:] - r3[:-1]) / 3.0  # current volume / 4 pi
    J = cell_vol / dvref
    phi = 1.0 - 1.0 / J
    solid = np.sum((1.0 - phi) * cell_vol)
    assert solid == pytest.approx(1.0 / 3.0, rel=1e-12)
    # and the fluid actually left: the sphere settled at a_eq to the settle tolerance 1e-5
    assert abs((3 * v[-1]) ** (1 / 3) - aeq) <= 1e-5 * (a0 - aeq)


def _kernel_run(method, snaps, fd_star=1e4, cells=40):
    R_f = grid.reference_faces(cells, "clustered")
    dvref, Rc = grid.geometry(R_f)
    aeq, a0 = a_eq(-5e3, W, ALPHA, CHI), a_eq(0.0, W, ALPHA, CHI)
    v = grid.uniform_state(R_f, a0**3)
    out = outputs()
    ctl = params.control(a0=a0, a_eq=aeq, tol=1e-3, h0=1e-14, t_max=1e6, max_steps=10**6, settle=1e-5)
    amb = params.ambient(mu_star=-5e3, fd_star=fd_star)
    st = solve.solve_scene(method, v, params.Geometry(dvref, Rc), MAT, amb, ctl, out, scratch(cells), snaps)
    obs = out.obs
    return st, v, obs


def test_one_build_for_every_method_and_an_unknown_method_is_refused():
    # solve_scene has one build (kernels/solve.py: why); a method code outside METHODS is refused
    # instead of silently running another stepper
    assert _kernel_run(solve.M_ROS34, solve.NO_SNAPSHOTS(40))[0] == S_OK
    assert _kernel_run(7, solve.NO_SNAPSHOTS(40))[0] == S_METHOD
    assert set(solve.METHODS) == {solve.M_ROS2, solve.M_HEUN, solve.M_ROS34, solve.M_RKC2}


def test_free_drying_maximum_is_at_the_surface_at_t0():
    r = run_scene(Scene(cells=40))
    a0 = r["a0"]
    Js = surface_J(a0, -5e3, W, ALPHA, CHI, 2.0)
    assert r["max_s_theta"] == pytest.approx((a0**2 - 1) / Js, rel=1e-12)
    assert r["max_s_theta"] == pytest.approx(28.7407, abs=1e-4)
    assert r["t_max_s_theta"] == 0.0 and r["r_max_s_theta"] == pytest.approx(a0)
    assert r["t_crossover"] is None


def test_fd_star_1e4_anchor_at_default_settings():
    r = run_scene(Scene(fd_star=1e4))
    assert r["status"] == "ok"
    assert r["max_s_theta"] == pytest.approx(2.93005, rel=1e-3)
    assert r["t_crossover"] == pytest.approx(4.58767e-4, rel=1e-3)


def test_fd_star_1e4_converges_under_grid_refinement_with_order_near_two():
    vals = [run_scene(Scene(fd_star=1e4, cells=c, rtol=1e-4)) for c in (50, 100, 200)]
    m = [r["max_s_theta"] for r in vals]
    tc = [r["t_crossover"] for r in vals]
    p_m = math.log2((m[1] - m[0]) / (m[2] - m[1]))
    p_t = math.log2((tc[1] - tc[0]) / (tc[2] - tc[1]))
    assert 1.6 < p_m < 2.4, (m, p_m)
    assert 1.5 < p_t < 2.5, (tc, p_t)
    # errors shrink toward the converged values
    assert abs(m[2] - 2.93005) < abs(m[1] - 2.93005) < abs(m[0] - 2.93005)
    # Richardson extrapolation of the two finest lands on the converged value
    rich = m[2] + (m[2] - m[1]) / (2**p_m - 1)
    assert rich == pytest.approx(2.93005, rel=1e-4)


@pytest.mark.parametrize("method", ["rosenbrock", "ros2"])
def test_time_step_refinement_converges_and_error_follows_the_tolerance(method):
    """On a fixed grid the error against a tight-tolerance run falls with the tolerance and stays
    below it (tolerance proportionality), for max_s_theta and t_crossover."""
    tight = run_scene(Scene(fd_star=1e4, cells=50, rtol=1e-7, method=method))
    ladder = [run_scene(Scene(fd_star=1e4, cells=50, rtol=r, method=method)) for r in (1e-2, 1e-3, 1e-4)]
    em = [abs(r["max_s_theta"] / tight["max_s_theta"] - 1) for r in ladder]
    et = [abs(r["t_crossover"] / tight["t_crossover"] - 1) for r in ladder]
    for e, tol in zip(em, (1e-2, 1e-3, 1e-4)):
        assert e < tol
    for e, tol in zip(et, (1e-2, 1e-3, 1e-4)):
        assert e < tol
    assert em[2] < em[0] and et[2] < et[1] < et[0]
    # and the steps grow as the tolerance tightens
    assert ladder[0]["steps"] < ladder[1]["steps"] < ladder[2]["steps"]


def test_small_deformations_are_mirror_images():
    """Appendix 'Time-reversibility of small deformations': swelling and drying times nearly equal."""
    sw = run_scene(Scene(mu0=-5e3, mu=-4.3e3, cells=40))
    dr = run_scene(Scene(mu0=-4.3e3, mu=-5e3, cells=40))
    assert sw["status"] == dr["status"] == "ok"
    assert sw["t90"] == pytest.approx(dr["t90"], rel=0.05)
    # while for the large change they are not: free drying is much faster than swelling
    big_sw = run_scene(Scene(mu0=-5e3, mu=0.0, cells=40))
    big_dr = run_scene(Scene(cells=40))
    assert big_dr["t90"] < 0.2 * big_sw["t90"]


def test_requested_times_report_a_and_are_consistent_with_t50():
    r = run_scene(Scene(fd_star=1e3, cells=40, times=(0.0, 1e-3, 2e-3)))
    r2 = run_scene(Scene(fd_star=1e3, cells=40, times=(2e-3, 0.0, 1e-3)))  # order preserved
    assert r["a_at"][0] == pytest.approx(r["a0"])
    assert r2["a_at"] == [r["a_at"][2], r["a_at"][0], r["a_at"][1]]
    # capped phase: a decays linearly at F_d* (the flux plateau), to the integration tolerance
    assert r["a_at"][1] == pytest.approx(r["a0"] - 1e3 * 1e-3, rel=1e-4)
    tight = run_scene(Scene(fd_star=1e3, cells=40, rtol=1e-6, times=(1e-3,)))
    assert tight["a_at"][0] == pytest.approx(r["a0"] - 1e3 * 1e-3, rel=1e-7)
    half = run_scene(Scene(fd_star=1e3, cells=40, times=(r["t50"],)))["a_at"][0]
    assert half == pytest.approx(0.5 * (r["a0"] + r["a_eq"]), rel=1e-6)


def test_explicit_baseline_agrees_with_rosenbrock_on_a_small_problem():
    kw = dict(mu0=-5e3, mu=-4.3e3, cells=12, rtol=1e-4)
    ex = run_scene(Scene(method="explicit", **kw))
    im = run_scene(Scene(method="rosenbrock", **kw))
    assert ex["status"] == im["status"] == "ok"
    assert ex["t90"] == pytest.approx(im["t90"], rel=2e-3)
    assert ex["max_s_theta"] == pytest.approx(im["max_s_theta"], rel=1e-3)
    assert ex["steps"] > 3 * im["steps"]  # the explicit step is held at its stability limit
