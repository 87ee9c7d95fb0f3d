"""The paper's Eulerian scheme on its uniformly stretched grid (kernels/eulerian, solver.schemes.solve_paper).

An independent second discretisation; these tests check its own properties (conservation to
its truncation level, positivity, fixed point, the grid-dependence of the free-drying flux,
the quasi-static limit), not agreement with the converged Lagrangian solver.
"""

import math

import numpy as np
import pytest

from kernels import params
from kernels.eulerian import model as pg
from kernels.fv import CAPPED, FREE
from kernels.laws import a_eq
from solver.schemes import solve_paper
from sweep.scene import Scene

W, ALPHA, CHI, BETA = 1.28e-4, 250.0, 0.4, 1.5


@pytest.fixture(scope="module")
def free20():
    return solve_paper(Scene(), 20, rtol=1e-3)


@pytest.fixture(scope="module")
def free40():
    return solve_paper(Scene(), 40, rtol=1e-3)


@pytest.fixture(scope="module")
def free80():
    return solve_paper(Scene(), 80, rtol=1e-3)


def paper_problem(xf, xc, vol, mu_star, fd_star):
    mat = params.material(w=W, alpha=ALPHA, chi=CHI, beta=BETA)
    return params.Problem(params.EulerGeometry(xf, xc, vol), mat, params.ambient(mu_star=mu_star, fd_star=fd_star))


def _state(n, a, phi):
    y = np.empty(n + 1)
    y[:n] = phi
    y[n] = a
    return y


def test_semidiscrete_scheme_conserves_solid_to_round_off():
    """d/dt sum V_i (1 - phi_i) = 0 for any state: the fluxes telescope to B_N = a^2 da/dt."""
    n = 20
    xf, xc, vol = pg.geometry(n)
    rng = np.random.default_rng(1)
    y = _state(n, 4.0, 0.2 + 0.79 * rng.random(n))
    work = np.zeros((pg.N_WORK_ROWS, n))
    surf = np.zeros(pg.N_SURF)
    surf[pg.Surf.JS] = 2.0
    f = np.zeros(n + 1)
    for mode, fd in ((FREE, math.inf), (CAPPED, 3e4)):
        assert pg.rhs(y, mode, paper_problem(xf, xc, vol, -5e3, fd), work, surf, f) == 0
        a = y[n]
        dsolid = -(a**3) * np.sum(vol * f[:n]) + 3.0 * a**2 * f[n] * np.sum(vol * (1.0 - y[:n]))
        scale = a**2 * abs(f[n])  # the fluid outflow rate
        assert scale > 1.0
        assert abs(dsolid) <= 1e-12 * scale


def test_solid_drift_is_small_and_shrinks_with_n(free20, free40, free80):
    """Solid volume is not a linear function of (phi, a): an RK step conserves it only to the
    time-integration error.  Measured at rtol 1e-3 (step tolerance 1e-5): 3.4e-4, 2.4e-4, 1.3e-4."""
    d = [r["solid_drift"] for r in (free20, free40, free80)]
    assert all(x < 1e-3 for x in d)
    assert d[0] > d[1] > d[2]
    # and it is a time error: a tighter tolerance reduces it
    tight = solve_paper(Scene(), 20, rtol=1e-4)
    assert tight["solid_drift"] < 0.5 * d[0]


def test_free_drying_keeps_phi_in_unit_interval_and_settles(free20):
    r = free20
    assert r["status"] == "ok", r["message"]
    assert 0.0 < r["phi_min"] and r["phi_max"] < 1.0
    assert abs(r["a_final"] - r["a_eq"]) <= 1e-4 * abs(r["a0"] - r["a_eq"])
    # the surface value at t = 0+ does not depend on the grid: (a0^2 - 1)/J_s(a0) (MODEL.md)
    assert r["max_s_theta_surface"] == pytest.approx(28.740729, abs=1e-5)
    assert r["t_max_s_theta_surface"] == 0.0
    # the cell-centred maximum is far below it on this coarse grid
    assert r["max_s_theta_cells"] < 5.0


def test_uniform_equilibrium_is_a_fixed_point():
    n = 20
    xf, xc, vol = pg.geometry(n)
    for mu in (0.0, -5e3):
        a = a_eq(mu, W, ALPHA, CHI)
        y = _state(n, a, 1.0 - 1.0 / a**3)
        work = np.zeros((pg.N_WORK_ROWS, n))
        surf = np.zeros(pg.N_SURF)
        surf[pg.Surf.JS] = a**3
        f = np.zeros(n + 1)
        assert pg.rhs(y, FREE, paper_problem(xf, xc, vol, mu, math.inf), work, surf, f) == 0
        # scale: the same state driven out of equilibrium by a drop of mu_star by 1
        g = np.zeros(n + 1)
        pg.rhs(y, FREE, paper_problem(xf, xc, vol, mu - 1.0, math.inf), work, surf, g)
        assert np.max(np.abs(g)) > 1.0
        assert np.max(np.abs(f)) <= 1e-9 * np.max(np.abs(g))


def test_free_drying_initial_flux_scales_with_surface_cell_width(free20, free40):
    """F_d(0+) = a0^2 k(phi_s) |dmu/dr| over the outer half cell (width a0/(2N)): ~ N."""
    ratio = free40["fd_initial"] / free20["fd_initial"]
    assert ratio == pytest.approx(2.0, rel=2e-3)
    assert free20["fd_initial"] == free20["fd_free_initial"]
    # the flux rises after t = 0+ on the grid (paper: 1.2e5 -> 1.5e5), relatively less on finer grids
    g20 = free20["fd_max"] / free20["fd_initial"]
    g40 = free40["fd_max"] / free40["fd_initial"]
    assert g20 > g40 > 1.0


def test_cap_above_the_grid_initial_flux_is_free_drying_at_t0(free20):
    """F_d* between the grid's F_d(0+) and its peak: not capped at t = 0+, so the surface sees
    mu_star at once and the maximum is the free-drying one; the cap binds later (two switches)."""
    fd = 0.5 * (free20["fd_initial"] + free20["fd_max"])
    r = solve_paper(Scene(fd_star=fd), 20, rtol=1e-3)
    assert r["status"] == "ok", r["message"]
    assert not r["capped_at_start"]
    assert r["max_s_theta"] == pytest.approx(free20["max_s_theta"], rel=1e-12)
    assert r["events"] >= 2
    assert r["fd_max"] <= fd * (1.0 + 2e-3)
    below = solve_paper(Scene(fd_star=0.9 * free20["fd_initial"]), 20, rtol=1e-3)
    assert below["capped_at_start"]
    # just below the grid's F_d(0+) the surface sees mu_d > mu_star: lower (17.88 measured), and
    # continuous as F_d* -> F_d(0+) (mu_d -> mu_star), but steep: the paper's "jump"
    assert below["max_s_theta"] < 0.75 * r["max_s_theta"]
    nearer = solve_paper(Scene(fd_star=0.99 * free20["fd_initial"]), 20, rtol=1e-3)
    assert below["max_s_theta"] < nearer["max_s_theta"] < r["max_s_theta"]


def test_quasi_static_limit():
    """F_d* = 1: stress ~ uniform (a^2 - 1)/a^3, max 2/(3 sqrt 3) = 0.3849 at a = sqrt 3."""
    r = solve_paper(Scene(fd_star=1.0), 20, rtol=1e-3)
    assert r["status"] == "ok", r["message"]
    assert r["max_s_theta"] == pytest.approx(2.0 / (3.0 * math.sqrt(3.0)), abs=1e-2)
    assert r["t_crossover"] is not None
