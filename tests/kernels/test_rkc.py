"""RKC2 (kernels/rkc.py) on linear diffusion with a known solution, and on the model RHS.

Test problem: u_t = u_xx on (0, 1), u = 0 at both ends, N interior points, the standard
3-point Laplacian A.  Its eigenvectors are sin(k pi x_i) with eigenvalues
lambda_k = -(4/dx^2) sin^2(k pi dx/2), so the semi-discrete system has the exact solution
sum_k c_k exp(lambda_k t) sin(k pi x_i) and a known spectral radius rho = -lambda_N: the
time-stepping error is measured alone (no spatial error).
"""

import math

import numpy as np
import pytest

from kernels import params, state
from kernels.rkc import S_MAX, rkc2_beta, rkc2_h_max, rkc2_stages, rkc2_step, rkc2_step_tridiag
from kernels.state import Surf

N = 50
DX = 1.0 / (N + 1)
X = DX * np.arange(1, N + 1)
LO = np.full(N, 1.0 / DX**2)
UP = LO.copy()
DI = np.full(N, -2.0 / DX**2)
MODES = (1, 2, 3)
COEF = (1.0, 0.5, 0.25)
RHO = 4.0 / DX**2 * math.sin(N * math.pi * DX / 2.0) ** 2


def lam(k):
    return -4.0 / DX**2 * math.sin(k * math.pi * DX / 2.0) ** 2


def exact(t):
    return sum(c * math.exp(lam(k) * t) * np.sin(k * math.pi * X) for k, c in zip(MODES, COEF))


def apply_A(y):
    out = DI * y
    out[1:] += LO[1:] * y[:-1]
    out[:-1] += UP[:-1] * y[1:]
    return out


class Stepper:
    """Caller-allocated scratch, as a driver would hold it."""

    def __init__(self):
        self.sc = state.scratch(N)
        self.new = np.zeros((2, N))
        self.vnew, self.fnew, self.errv = self.new[0], self.new[1], self.sc.vec[state.Vec.ERR]
        # the model's problem types, unused by the tridiagonal operator (one compiled recursion)
        self.pb = params.problem_of(LO, LO, w=1.0, alpha=1.0, chi=0.0, beta=1.0, mu_star=0.0, fd_star=math.inf)

    def step(self, y, f0, h, s):
        st = rkc2_step_tridiag(y, f0, h, s, params.Tridiag(LO, DI, UP), self.pb, self.sc, self.new)
        assert st == 0
        return self.vnew.copy(), self.fnew.copy()

    def integrate(self, y, T, nsteps, s):
        h = T / nsteps
        f = apply_A(y)
        for _ in range(nsteps):
            y, f = self.step(y, f, h, s)
        return y


def test_fnew_is_rhs_of_vnew():
    st = Stepper()
    y0 = exact(0.0)
    y1, f1 = st.step(y0, apply_A(y0), 1e-4, 4)
    np.testing.assert_allclose(f1, apply_A(y1), rtol=1e-14, atol=1e-14 * np.abs(f1).max())


@pytest.mark.parametrize("s", [5, 10, 40])
def test_observed_order_two(s):
    """Global error at T falls by ~4 per halving of h at a fixed stage count (all h stable: h rho <= 10.5)."""
    T = 0.02
    st = Stepper()
    errs = [np.abs(st.integrate(exact(0.0), T, n, s) - exact(T)).max() for n in (20, 40, 80, 160)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(3)]
    assert all(1.9 < p < 2.15 for p in orders), (errs, orders)
    # not vacuous: the error is well above round-off and falls with h
    assert errs[-1] > 1e-12 and errs[0] > 10 * errs[-1]


def test_order_two_with_stage_rule():
    """With s = rkc2_stages(h, rho) (s changes with h), the error still falls at second order overall."""
    T = 0.02
    st = Stepper()
    errs = []
    for n in (10, 20, 40, 80, 160):
        h = T / n
        s = rkc2_stages(h, RHO, S_MAX)
        errs.append(np.abs(st.integrate(exact(0.0), T, n, s) - exact(T)).max())
    p = math.log2(errs[0] / errs[-1]) / 4.0
    assert 1.6 < p < 2.4, errs


@pytest.mark.parametrize("h", [3e-3, 1e-3, 3e-4, 1e-4])
def test_stage_rule_within_stability_boundary(h):
    s = rkc2_stages(h, RHO, S_MAX)
    assert h * RHO <= rkc2_beta(s)
    assert s == 2 or h * RHO > rkc2_beta(s - 1) * 0.5  # not wildly more stages than needed
    assert rkc2_h_max(RHO, s) >= h


def test_beta_grows_like_0653_s_squared():
    assert rkc2_beta(2) == pytest.approx(1.963, abs=2e-3)
    for s in (10, 100, 1000):
        assert 0.645 < rkc2_beta(s) / s**2 < 0.654
    assert rkc2_stages(1e300, 1.0, S_MAX) == S_MAX
    assert rkc2_stages(math.inf, 1.0, S_MAX) == S_MAX


@pytest.mark.parametrize("s", [2, 4, 10, 30])
def test_stability_at_and_beyond_beta(s):
    """h rho <= beta(s): rough data stays bounded for 300 steps; h rho = 1.3 beta(s) blows up."""
    rng = np.random.default_rng(s)
    st = Stepper()
    y0 = rng.standard_normal(N)
    b = rkc2_beta(s)
    for fac, bounded in ((0.999, True), (1.3, False)):
        y = y0.copy()
        f = apply_A(y)
        h = fac * b / RHO
        with np.errstate(over="ignore", invalid="ignore"):
            for _ in range(300):
                y, f = st.step(y, f, h, s)
                if not np.all(np.isfinite(y)) or np.abs(y).max() > 1e12:
                    break
        amp = np.abs(y).max() / np.abs(y0).max() if np.all(np.isfinite(y)) else math.inf
        if bounded:
            assert amp <= 1.0, (s, fac, amp)
        else:
            assert amp > 1e6, (s, fac, amp)


@pytest.mark.parametrize("h", [1e-3, 3e-4, 1e-4, 3e-5])
def test_error_estimate_tracks_local_error(h):
    """One step from the exact solution: the SSV98 estimate within a factor 10 of the true local error."""
    st = Stepper()
    t0 = 1e-3
    y = exact(t0)
    s = rkc2_stages(h, RHO, S_MAX)
    st.step(y, apply_A(y), h, s)
    true = np.abs(st.vnew - exact(t0 + h)).max()
    est = np.abs(st.errv).max()
    assert 0.1 < est / true < 10.0, (h, s, est, true)


def test_model_rhs_step_agrees_with_fine_heun():
    """rkc2_step on kernels.fv.rhs: small swelling scene mu -5e3 -> -4.3e3, 30 cells, state at t ~ 1e-5.

    Against 4000 Heun substeps (far inside Heun's limit 2/rho): local error O(h^3) (ratio ~64 for
    4x the step), the SSV98 estimate within a factor 10 of it, fnew = rhs(vnew) with work/surf left there.
    """
    from kernels import grid
    from kernels.fv import AUTO, rhs
    from kernels.jacobian import fd_jacobian
    from kernels.laws import a_eq
    from kernels.steppers import heun_step
    from kernels.tridiag import gershgorin_radius

    w, al, ch, be = 1.28e-4, 250.0, 0.4, 1.5
    mu0, mu, fd = -5e3, -4.3e3, math.inf
    n = 30
    R_f = grid.reference_faces(n, "clustered")
    dvref, Rc = grid.geometry(R_f)
    v = grid.uniform_state(R_f, a_eq(mu0, w, al, ch) ** 3)
    sc = state.scratch(n)
    work, surf = sc.work, sc.surf
    surf[Surf.JS] = 2.0
    f0 = np.zeros(n)
    lo, di, up, yn = (np.zeros(n) for _ in range(4))
    jac = params.Tridiag(lo, di, up)
    pb = params.problem_of(dvref, Rc, w=w, alpha=al, chi=ch, beta=be, mu_star=mu, fd_star=fd)

    def f_of(y, out):
        assert rhs(y, pb, work, surf, out) == 0

    def heun(y, f, h):
        assert heun_step(y, f, h, AUTO, pb, sc, yn) == 0
        y[:] = yn
        f_of(y, f)

    f_of(v, f0)
    assert fd_jacobian(v, f0, pb, AUTO, work, surf, np.zeros((3, n)), jac) == 0
    rho = gershgorin_radius(lo, di, up)
    t = 0.0
    while t < 1e-5:  # leave the initial layer (the surface jump at t = 0+)
        heun(v, f0, 0.5 / rho)
        t += 0.5 / rho
    assert fd_jacobian(v, f0, pb, AUTO, work, surf, np.zeros((3, n)), jac) == 0
    rho = gershgorin_radius(lo, di, up)
    new = np.zeros((2, n))
    vnew, fnew, fchk = new[0], new[1], np.zeros(n)
    errs = []
    for hr in (50.0, 200.0):
        h = hr / rho
        s = rkc2_stages(h, rho, S_MAX)
        assert s >= 9  # really beyond the explicit limit
        assert rkc2_step(v, f0, h, s, AUTO, pb, sc, new) == 0
        errv = sc.vec[state.Vec.ERR].copy()  # the Heun steps below reuse that row
        a_new = surf[Surf.A]
        f_of(vnew, fchk)
        np.testing.assert_allclose(fnew, fchk, rtol=1e-12, atol=1e-12 * np.abs(fchk).max())
        assert a_new == surf[Surf.A]
        y = v.copy()
        f = f0.copy()
        m = 4000
        for _ in range(m):
            heun(y, f, h / m)
        err = np.abs(vnew - y).max()
        assert 0.0 < err < 1e-2 * np.abs(vnew - v).max()
        assert 0.1 < np.abs(errv).max() / err < 10.0, (hr, np.abs(errv).max(), err)
        errs.append(err)
    assert 30.0 < errs[1] / errs[0] < 100.0, errs  # local error ~ h^3
