"""The covariance of a least-squares optimum as a pure function of the Jacobian and the residuals
(sweep.analysis.fit.covariance): exact linear least squares, where cov = (J^T J)^-1 s^2 is known in
closed form, known uncertainties (no rescaling), and rank-deficient Jacobians that say so."""

import numpy as np
import pytest

from sweep.analysis.fit import covariance


def _linear_problem(seed=3, n=40):
    """y = 2 + 0.5 t - 0.1 t^2 + noise: the least-squares residuals at the exact optimum (lstsq)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 4.0, n)
    J = np.column_stack([np.ones(n), t, t**2])
    y = 2.0 + 0.5 * t - 0.1 * t**2 + rng.normal(0.0, 0.05, n)
    beta, *_ = np.linalg.lstsq(J, y, rcond=None)
    r = J @ beta - y  # residual = model - data, as the fit's
    return J, r


def test_exact_linear_least_squares():
    """cov = (J^T J)^-1 r.r/(n - p) of an exactly solved linear problem, to round-off."""
    J, r = _linear_problem()
    n, p = J.shape
    c = covariance(J, r, n - p)
    s2 = (r @ r) / (n - p)
    expected = np.linalg.inv(J.T @ J) * s2
    assert np.allclose(c.matrix, expected, rtol=1e-10, atol=0.0)
    assert np.array_equal(c.matrix, c.matrix.T)
    assert c.variance == pytest.approx(s2, rel=1e-15) and c.chi2 == pytest.approx(r @ r, rel=1e-15)
    assert not c.rank_deficient and c.undetermined == frozenset() and c.dof == n - p
    assert np.allclose(c.stderr, np.sqrt(np.diag(expected)), rtol=1e-10)


def test_orthogonal_columns_closed_form():
    """Orthogonal columns: cov is diagonal, s^2/|J_k|^2 exactly (the straight line through
    centred times: intercept variance s^2/n, slope variance s^2/sum t^2)."""
    t = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
    J = np.column_stack([np.ones(5), t])
    r = np.array([0.1, -0.2, 0.0, 0.3, -0.2])
    r = r - J @ np.linalg.lstsq(J, r, rcond=None)[0]  # make r orthogonal to the columns (an optimum)
    c = covariance(J, r, dof=3)
    s2 = (r @ r) / 3
    assert c.matrix[0, 0] == pytest.approx(s2 / 5, rel=1e-13)
    assert c.matrix[1, 1] == pytest.approx(s2 / 10, rel=1e-13)
    assert abs(c.matrix[0, 1]) < 1e-15 * s2


def test_units_of_the_columns_do_not_matter():
    """Scaling a parameter by k scales its Jacobian column by 1/k and its variance by k^2."""
    J, r = _linear_problem()
    k = 1e7
    c1 = covariance(J, r, 37)
    c2 = covariance(J * np.array([1.0, 1.0 / k, 1.0]), r, 37)
    assert c2.matrix[1, 1] == pytest.approx(c1.matrix[1, 1] * k**2, rel=1e-10)
    assert c2.matrix[0, 2] == pytest.approx(c1.matrix[0, 2], rel=1e-10)


def test_sigma_given_is_not_rescaled():
    """Residuals already divided by sigma: cov = (J^T J)^-1, whatever chi^2 is."""
    J, r = _linear_problem()
    c = covariance(J, 10.0 * r, 37, sigma_given=True)
    assert c.variance == 1.0
    assert np.allclose(c.matrix, np.linalg.inv(J.T @ J), rtol=1e-10, atol=0.0)


def test_rank_deficient_jacobian_says_so():
    """Two identical columns: one null direction, (1, -1)/sqrt 2, both parameters undetermined;
    the third column stays determined."""
    J, r = _linear_problem()
    Jd = np.column_stack([J[:, 0], J[:, 1], J[:, 1], J[:, 2]])
    c = covariance(Jd, r, 36)
    assert c.rank_deficient
    assert len(c.null_vectors) == 1
    sv, v = c.null_vectors[0]
    assert sv <= 1e-8 * c.singular_values[0]
    assert abs(abs(v[1]) - 2**-0.5) < 1e-8 and abs(v[1] + v[2]) < 1e-8 and abs(v[0]) < 1e-8 and abs(v[3]) < 1e-8
    assert c.undetermined == frozenset({1, 2})
    assert np.isnan(c.stderr[1]) and np.isnan(c.stderr[2]) and np.isfinite(c.stderr[0])


def test_zero_column_is_undetermined():
    J, r = _linear_problem()
    Jz = np.column_stack([J, np.zeros(J.shape[0])])
    c = covariance(Jz, r, 36)
    assert c.rank_deficient and 3 in c.undetermined and 0 not in c.undetermined
    assert np.all(np.isfinite(c.matrix))


def test_nearly_dependent_columns_against_the_tolerance():
    """A column that differs from another by 1e-6 relative: determined at rank_tol 1e-8 (with a
    huge variance), undetermined at rank_tol 1e-4."""
    J, r = _linear_problem()
    rng = np.random.default_rng(0)
    Jn = np.column_stack([J, J[:, 1] * (1.0 + 1e-6 * rng.standard_normal(J.shape[0]))])
    assert not covariance(Jn, r, 36, rank_tol=1e-8).rank_deficient
    loose = covariance(Jn, r, 36, rank_tol=1e-4)
    assert loose.rank_deficient and {1, 3} <= loose.undetermined


def test_bad_shapes_and_dof():
    J, r = _linear_problem()
    with pytest.raises(ValueError, match="jac must be"):
        covariance(J, r[:-1], 36)
    with pytest.raises(ValueError, match="degree of freedom"):
        covariance(J, r, 0)
    assert covariance(J, r, 0, sigma_given=True).variance == 1.0
