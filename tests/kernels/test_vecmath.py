"""Vectorised log and exp (kernels/vecmath.py) and the cell states computed with them."""

import math

import numpy as np
import pytest

from kernels import fv, grid, params, state
from kernels.laws import osmotic_pressure, permeability_J
from kernels.vecmath import vexp, vlog

RNG = np.random.default_rng(7)


def ulps(got, want):
    return np.max(np.abs(got - want) / np.spacing(np.maximum(np.abs(want), 1e-300)))


@pytest.mark.parametrize(
    "x",
    [
        np.exp(RNG.uniform(-690.0, 690.0, 100_000)),  # the whole normal range
        1.0 + RNG.uniform(-0.3, 0.3, 100_000),  # near 1, where log cancels
        1.0 + 10.0 ** RNG.uniform(-15, -1, 10_000),
        RNG.uniform(1.0, 2000.0, 100_000),  # J, 3 v and 1.5 (v_lo + v_hi) of the model
    ],
)
def test_vlog_is_within_one_ulp_of_libm(x):
    out, ib = x.copy(), np.empty(x.size, np.int64)
    vlog(out, ib)
    assert ulps(out, np.array([math.log(t) for t in x])) <= 1.0


def test_vlog_exact_values_in_place_on_a_row():
    x = np.array([1.0, 2.0, 0.5, 1024.0, 2.0**-1000])
    out, ib = x.copy(), np.empty(x.size, np.int64)
    vlog(out, ib)
    np.testing.assert_array_equal(out[:1], [0.0])
    np.testing.assert_allclose(out[1:], [math.log(t) for t in x[1:]], rtol=2e-16)
    work = np.zeros((2, x.size))  # as the kernels call it: a row, another row as int64 scratch
    work[0] = x
    vlog(work[0], work[1].view(np.int64))
    np.testing.assert_array_equal(work[0], out)


@pytest.mark.parametrize(
    "x",
    [
        RNG.uniform(-700.0, 700.0, 100_000),
        RNG.uniform(-1.0, 1.0, 100_000),
        RNG.uniform(-1e-10, 1e-10, 10_000),
        RNG.uniform(-5.0, 30.0, 100_000),  # ln r_c, beta ln J, 2/3 ln 3v
    ],
)
def test_vexp_is_within_one_ulp_of_libm(x):
    out, ib = x.copy(), np.empty(x.size, np.int64)
    vexp(out, ib)
    assert ulps(out, np.array([math.exp(t) for t in x])) <= 1.0


def test_vexp_exact_values_in_place_on_a_row():
    x = np.array([0.0, math.log(2.0), -math.log(2.0) * 10])
    out, ib = x.copy(), np.empty(x.size, np.int64)
    vexp(out, ib)
    assert out[0] == 1.0
    np.testing.assert_allclose(out[1:], [2.0, 2.0**-10], rtol=2e-16)
    work = np.zeros((2, x.size))
    work[0] = x
    vexp(work[0], work[1].view(np.int64))
    np.testing.assert_array_equal(work[0], out)


def test_cell_states_match_the_scalar_laws():
    # a drying profile from the swollen core (J ~ 215) to a dry skin (J -> 1+)
    n = 300
    R_f = grid.reference_faces(n)
    dvref, Rc = grid.geometry(R_f)
    J = np.concatenate((np.full(150, 215.0), np.geomspace(200.0, 1.0 + 1e-6, 150)))
    v = np.cumsum(J * dvref)
    w, al, ch, be = 1.28e-4, 250.0, 0.4, 1.5
    work = np.zeros((state.N_WORK_ROWS, n))
    pb = params.problem_of(dvref, Rc, w=w, alpha=al, chi=ch, beta=be, mu_star=0.0, fd_star=math.inf)
    assert fv.cell_states(v, pb, work) == 0
    Jc, rc, lnr, m, g, k, st = work[: state.Work.Q]  # the rows J..ST
    vlo = np.concatenate(([0.0], v[:-1]))
    J_ref = (v - vlo) / dvref
    rc_ref = (1.5 * (vlo + v)) ** (1.0 / 3.0)
    lam_t = rc_ref / Rc
    lam_r = J_ref / lam_t**2
    sr = (lam_r**2 - 1.0) / J_ref
    st_ref = (lam_t**2 - 1.0) / J_ref
    pi = np.array([osmotic_pressure(x, w, al, ch) for x in J_ref])
    k_ref = np.array([permeability_J(x, be) for x in J_ref])
    np.testing.assert_array_equal(Jc, J_ref)
    np.testing.assert_allclose(rc, rc_ref, rtol=4e-16)
    np.testing.assert_allclose(lnr, np.log(rc_ref), rtol=1e-15, atol=1e-16)
    # J^beta = e^(beta ln J) in both: an ulp of ln J (~5.4 here) is amplified by beta ln J, so two
    # correct evaluations may differ by ~2 (1 + beta ln J) eps ~ 2.3e-15
    np.testing.assert_allclose(k, k_ref, rtol=3e-15)
    np.testing.assert_allclose(st, st_ref, rtol=1e-14, atol=1e-300)
    # m = s_r - Pi cancels near equilibrium, and Pi's own terms (1/J + ln(1 - 1/J) ~ -1/(2 J^2)
    # ...) cancel in the swollen core: compare against the size of the terms, ~ |s_r| + 2/(w J)
    scale = np.abs(sr) + 2.0 / (w * J_ref)
    assert np.max(np.abs(m - (sr - pi)) / scale) < 1e-14
    np.testing.assert_allclose(g, sr - st_ref, rtol=1e-13, atol=1e-15 * np.max(np.abs(sr)))


def test_cell_states_still_reject_states_outside_the_domain():
    n = 20
    R_f = grid.reference_faces(n)
    dvref, Rc = grid.geometry(R_f)
    J = np.full(n, 50.0)
    J[7] = 0.999
    v = np.cumsum(J * dvref)
    work = np.zeros((state.N_WORK_ROWS, n))
    pb = params.problem_of(dvref, Rc, w=1.28e-4, alpha=250.0, chi=0.4, beta=1.5, mu_star=0.0, fd_star=math.inf)
    assert fv.cell_states(v, pb, work) == 1
