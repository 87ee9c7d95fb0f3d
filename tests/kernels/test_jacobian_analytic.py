"""kernels.jacobian.analytic_jacobian against high-accuracy finite differences of rhs_mode."""

import functools
import math

import numpy as np
import pytest

from kernels import grid, params, solve, state
from kernels.fv import AUTO, CAPPED, FREE, rhs_mode
from kernels.jacobian import analytic_jacobian, fd_jacobian
from kernels.laws import a_eq, permeability_J, permeability_J_slope, surface_J, surface_J_slope
from kernels.state import Surf
from kernels.status import S_MAXSTEPS, S_OK

W, ALPHA, MU, FD_STAR = 1.28e-4, 250.0, -5e3, 1e4


def geometry(cells):
    R_f = grid.reference_faces(cells, "clustered")
    dvref, Rc = grid.geometry(R_f)
    return R_f, dvref, Rc


def cell_J(v, dvref):
    return np.diff(np.concatenate(([0.0], v))) / dvref


def perturbed_state(cells, chi, seed=1):
    """The uniform swollen state with each cell's fluid content scaled by a random factor in [0.7, 1.3]."""
    R_f, dvref, Rc = geometry(cells)
    J = cell_J(grid.uniform_state(R_f, a_eq(0.0, W, ALPHA, chi) ** 3), dvref)
    rng = np.random.default_rng(seed)
    J = 1.0 + (J - 1.0) * (1.0 + 0.3 * rng.uniform(-1.0, 1.0, cells))
    return np.cumsum(J * dvref), dvref, Rc


def _solve(cells, chi, beta, fd_star, steps):
    """(status, v, drying fraction (a0 - a)/(a0 - a_eq)) after at most ``steps`` steps of a real solve."""
    R_f, dvref, Rc = geometry(cells)
    a0, aeq = a_eq(0.0, W, ALPHA, chi), a_eq(MU, W, ALPHA, chi)
    v = grid.uniform_state(R_f, a0**3)
    obs = state.OBS.new()
    pb = problem(dvref, Rc, chi, beta, fd_star)
    ctl = params.control(a0=a0, a_eq=aeq, tol=1e-3, h0=1e-14, t_max=1e6, max_steps=steps, settle=1e-5)
    out = params.Outputs(np.zeros(0), np.zeros(0), np.zeros((0, state.NTRACE_COLS)), obs)
    st = solve.solve_scene(
        solve.M_ROS34, v, pb.geo, pb.mat, pb.amb, ctl, out, state.scratch(cells), solve.NO_SNAPSHOTS(cells)
    )
    return st, v, (a0 - (3.0 * v[-1]) ** (1.0 / 3.0)) / (a0 - aeq), int(obs[0]["steps"])


@functools.cache
def _drying_state(cells, chi, beta, fd_star):
    st, _, _, steps = _solve(cells, chi, beta, fd_star, 10**6)
    assert st == S_OK
    lo, hi = 1, steps  # bisect the step budget for the first state at least half-way to a_eq
    while hi - lo > 1:
        mid = (lo + hi) // 2
        st, _, frac, _ = _solve(cells, chi, beta, fd_star, mid)
        if st == S_OK or frac >= 0.5:
            hi = mid
        else:
            lo = mid
    st, v, frac, _ = _solve(cells, chi, beta, fd_star, hi)
    assert st == S_MAXSTEPS and 0.5 <= frac < 0.95
    return v


def drying_state(cells, chi, beta, fd_star):
    """A state of a real solve half-way through drying (a from a0 to a_eq): free or evaporation-limited."""
    _, dvref, Rc = geometry(cells)
    return _drying_state(cells, chi, beta, fd_star).copy(), dvref, Rc


def problem(dvref, Rc, chi, beta, fd_star):
    return params.problem_of(dvref, Rc, w=W, alpha=ALPHA, chi=chi, beta=beta, mu_star=MU, fd_star=fd_star)


def rhs_at(v, dvref, Rc, chi, beta, mode, fd_star=FD_STAR):
    n = v.shape[0]
    work, _, surf, _ = state.scratch(n)
    f = np.zeros(n)
    surf[Surf.JS] = 2.0
    assert rhs_mode(v, problem(dvref, Rc, chi, beta, fd_star), mode, work, surf, f) == 0
    return f, work, surf


def analytic(v, dvref, Rc, chi, beta, mode, fd_star=FD_STAR):
    """(lo, di, up) of analytic_jacobian after the rhs_mode call it needs; checks work/surf are untouched."""
    n = v.shape[0]
    f0, work, surf = rhs_at(v, dvref, Rc, chi, beta, mode, fd_star)
    work0, surf0, f00 = work.copy(), surf.copy(), f0.copy()
    lo, di, up = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    jac = params.Tridiag(lo, di, up)
    assert analytic_jacobian(v, problem(dvref, Rc, chi, beta, fd_star), mode, work, surf, jac) == 0
    assert np.array_equal(work, work0) and np.array_equal(surf, surf0) and np.array_equal(f0, f00)
    return lo, di, up


def dense(lo, di, up):
    return np.diag(di) + np.diag(lo[1:], -1) + np.diag(up[:-1], 1)


def reference_jacobian(v, dvref, Rc, chi, beta, mode, fd_star=FD_STAR):
    """Richardson extrapolation of central differences (error O(h^4)), h = 1e-3 of the smaller fluid
    volume of the two cells a face bounds; the three colours j mod 3 share one perturbation."""
    n = v.shape[0]
    J = cell_J(v, dvref)
    fl = (J - 1.0) * dvref
    h = 1e-3 * np.minimum(fl, np.append(fl[1:], fl[-1]))
    A = np.zeros((n, n))

    def central(cols, s):
        vp, vm = v.copy(), v.copy()
        vp[cols] += s * h[cols]
        vm[cols] -= s * h[cols]
        return rhs_at(vp, dvref, Rc, chi, beta, mode, fd_star)[0] - rhs_at(vm, dvref, Rc, chi, beta, mode, fd_star)[0]

    for colour in range(3):
        cols = np.arange(colour, n, 3)
        d1, d2 = central(cols, 1.0), central(cols, 0.5)
        for j in cols:
            rows = slice(max(j - 1, 0), min(j + 2, n))
            A[rows, j] = (4.0 * d2[rows] / h[j] - d1[rows] / (2.0 * h[j])) / 3.0
    return A


def row_scaled_error(A, R):
    scale = np.max(np.abs(R), axis=1, keepdims=True)
    assert np.all(scale > 0.0)
    return np.max(np.abs(A - R) / scale)


CASES = [(n, chi, beta) for n in (20, 100) for chi in (0.0, 0.4) for beta in (1.0, 1.5, 2.5)]


@pytest.mark.parametrize("mode", [FREE, CAPPED])
@pytest.mark.parametrize("cells,chi,beta", CASES)
def test_matches_richardson_fd_on_perturbed_swollen_state(cells, chi, beta, mode):
    for seed in (1, 2):
        v, dvref, Rc = perturbed_state(cells, chi, seed)
        A = dense(*analytic(v, dvref, Rc, chi, beta, mode))
        R = reference_jacobian(v, dvref, Rc, chi, beta, mode)
        assert row_scaled_error(A, R) < 1e-6


@pytest.mark.parametrize("fd_star", [math.inf, FD_STAR])
@pytest.mark.parametrize("mode", [FREE, CAPPED])
@pytest.mark.parametrize("cells,chi,beta", CASES)
def test_matches_richardson_fd_midway_through_drying(cells, chi, beta, mode, fd_star):
    v, dvref, Rc = drying_state(cells, chi, beta, fd_star)
    # the CAPPED right-hand side needs a finite cap; use the scene's own, or F_d* at a free-drying state
    fd = fd_star if math.isfinite(fd_star) else FD_STAR
    A = dense(*analytic(v, dvref, Rc, chi, beta, mode, fd))
    R = reference_jacobian(v, dvref, Rc, chi, beta, mode, fd)
    assert row_scaled_error(A, R) < 1e-6


@pytest.mark.parametrize("mode", [FREE, CAPPED])
@pytest.mark.parametrize("cells,chi,beta", [(20, 0.4, 1.5), (100, 0.0, 2.5), (100, 0.4, 1.0)])
def test_agrees_with_fd_jacobian(cells, chi, beta, mode):
    # the difference is fd_jacobian's error (forward difference, 1e-7 of a cell's fluid volume): up to
    # ~4e-5 here, largest in the surface row, where that step is ~1e-12 of v[N-1] and roundoff dominates
    for v, dvref, Rc in (
        perturbed_state(cells, chi),
        drying_state(cells, chi, beta, FD_STAR),
        drying_state(cells, chi, beta, math.inf),
    ):
        n = v.shape[0]
        lo, di, up = analytic(v, dvref, Rc, chi, beta, mode)
        f0, work, surf = rhs_at(v, dvref, Rc, chi, beta, mode)
        flo, fdi, fup = np.zeros(n), np.zeros(n), np.zeros(n)
        assert (
            fd_jacobian(
                v,
                f0,
                problem(dvref, Rc, chi, beta, FD_STAR),
                mode,
                work,
                surf,
                np.zeros((3, n)),
                params.Tridiag(flo, fdi, fup),
            )
            == 0
        )
        assert row_scaled_error(dense(lo, di, up), dense(flo, fdi, fup)) < 1e-4


def test_auto_follows_the_state_mode():
    chi, beta = 0.4, 1.5
    v, dvref, Rc = drying_state(20, chi, beta, FD_STAR)
    f_free = rhs_at(v, dvref, Rc, chi, beta, FREE)[2][0]
    for fd_star, as_mode in ((0.5 * f_free, CAPPED), (2.0 * f_free, FREE)):
        _, _, surf = rhs_at(v, dvref, Rc, chi, beta, AUTO, fd_star)
        assert surf[Surf.CAPPED] == (1.0 if as_mode == CAPPED else 0.0)
        auto = analytic(v, dvref, Rc, chi, beta, AUTO, fd_star)
        same = analytic(v, dvref, Rc, chi, beta, as_mode, fd_star)
        for x, y in zip(auto, same):
            assert np.array_equal(x, y)


def test_capped_surface_row():
    """CAPPED: Q_s = a^2 F_d* depends on v[N-1] alone, d(-Q_s)/dv = -2 F_d*/a; lo[0] = up[N-1] = 0."""
    chi, beta = 0.4, 1.5
    v, dvref, Rc = perturbed_state(20, chi)
    lo, di, up = analytic(v, dvref, Rc, chi, beta, CAPPED)
    a = (3.0 * v[-1]) ** (1.0 / 3.0)
    assert lo[-1] == 0.0 and di[-1] == pytest.approx(-2.0 * FD_STAR / a, rel=1e-14)
    assert lo[0] == 0.0 and up[-1] == 0.0
    lo, di, up = analytic(v, dvref, Rc, chi, beta, FREE)
    assert lo[0] == 0.0 and up[-1] == 0.0


@pytest.mark.parametrize("chi", [0.0, 0.4])
@pytest.mark.parametrize("mu_s", [0.0, -5e3, -1e5])
def test_surface_J_slope_is_the_implicit_derivative(chi, mu_s):
    for a in (1.05, 1.5, 4.0):
        h = 1e-5 * a
        d = (surface_J(a + h, mu_s, W, ALPHA, chi, 2.0) - surface_J(a - h, mu_s, W, ALPHA, chi, 2.0)) / (2 * h)
        Js = surface_J(a, mu_s, W, ALPHA, chi, 2.0)
        # near the dry state J_s - 1 is tiny and the difference quotient carries ~eps J_s / h
        assert surface_J_slope(Js, a, W, ALPHA, chi) == pytest.approx(d, rel=1e-7, abs=10.0 * 2.2e-16 * Js / h)


@pytest.mark.parametrize("beta", [0.0, 1.0, 1.5, 2.5])
def test_permeability_J_slope(beta):
    for J in (1.001, 1.2, 4.0, 215.0):
        Jp, Jm = J + 1e-4 * (J - 1.0), J - 1e-4 * (J - 1.0)
        d = (permeability_J(Jp, beta) - permeability_J(Jm, beta)) / (Jp - Jm)
        assert permeability_J_slope(J, permeability_J(J, beta), beta) == pytest.approx(d, rel=1e-7)
