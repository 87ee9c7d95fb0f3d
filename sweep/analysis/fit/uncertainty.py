"""The covariance of least-squares parameters from the Jacobian and the residuals at the optimum.

A pure function of arrays (no fit state): for residuals r(x) with Jacobian J at the optimum,
``cov = (J^T J)^-1 s^2`` with the residual variance ``s^2 = r.r/dof``, or ``(J^T J)^-1`` when the
residuals are already divided by each point's given standard uncertainty (``sigma_given``: chi^2
is not rescaled).  Computed by the SVD of the column-scaled Jacobian (each column divided by its
norm, so the rank test does not depend on the parameters' units); singular values at or below
``rank_tol`` times the largest are treated as zero: their right singular vectors are combinations
of the parameters the data do not determine, and the covariance is the pseudo-inverse's on the
rest.  tests/sweep/test_fit_covariance.py: an exact linear least-squares case and rank-deficient
ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Covariance", "covariance"]


@dataclass(frozen=True)
class Covariance:
    """The covariance of least-squares parameters and what the Jacobian says about it.

    Attributes
    ----------
    matrix : numpy.ndarray
        (p, p) covariance in the coordinates of the Jacobian's columns; symmetric.  On a rank
        deficient Jacobian, the pseudo-inverse's (finite, but not an uncertainty for the
        ``undetermined`` parameters).
    singular_values : numpy.ndarray
        Of the column-scaled Jacobian, descending.
    null_vectors : tuple of (float, numpy.ndarray)
        (singular value, right singular vector) of each direction the data do not determine.
    undetermined : frozenset of int
        Columns in a null vector (component above 0.05 in size) or of zero norm.
    chi2 : float
        The residual sum of squares r.r.
    variance : float
        The factor s^2 applied: r.r/dof, or 1 when ``sigma_given``.
    dof : int
        Degrees of freedom n - p.
    """

    matrix: np.ndarray
    singular_values: np.ndarray
    null_vectors: tuple
    undetermined: frozenset
    chi2: float
    variance: float
    dof: int

    @property
    def rank_deficient(self) -> bool:
        """Whether some combination of the parameters is not determined by the data."""
        return bool(self.null_vectors) or bool(self.undetermined)

    @property
    def stderr(self) -> np.ndarray:
        """sqrt of the diagonal (NaN for the undetermined columns)."""
        sig = np.sqrt(np.maximum(np.diag(self.matrix), 0.0))
        for k in self.undetermined:
            sig[k] = np.nan
        return sig


NULL_COMPONENT = 0.05  # a column takes part in a null direction above this component


def covariance(jac, residuals, dof: int, *, sigma_given: bool = False, rank_tol: float = 1e-8) -> Covariance:
    """The covariance of the parameters of a least-squares optimum.

    Parameters
    ----------
    jac : array_like, shape (n, p)
        The Jacobian of the residuals at the optimum.
    residuals : array_like, shape (n,)
        The residuals at the optimum.
    dof : int
        Degrees of freedom (n - p, or fewer when constraints are counted); >= 1 unless ``sigma_given``.
    sigma_given : bool, optional
        True when the residuals are divided by known standard uncertainties: then cov =
        (J^T J)^-1, chi^2 not rescaled.  Default False: cov = (J^T J)^-1 r.r/dof.
    rank_tol : float, optional
        Relative singular-value threshold of the column-scaled Jacobian below which a direction
        counts as undetermined (the relative accuracy of the Jacobian's columns; default 1e-8).

    Returns
    -------
    Covariance

    Examples
    --------
    >>> J = np.array([[1.0, 0.0], [1.0, 1.0], [1.0, 2.0]])
    >>> r = np.array([0.1, -0.2, 0.1])
    >>> c = covariance(J, r, dof=1)
    >>> np.allclose(c.matrix, np.linalg.inv(J.T @ J) * (r @ r))
    True
    """
    J = np.asarray(jac, dtype=float)
    r = np.asarray(residuals, dtype=float)
    if J.ndim != 2 or r.shape != (J.shape[0],):
        raise ValueError(f"jac must be (n, p) and residuals (n,); got {J.shape} and {r.shape}")
    if not sigma_given and dof < 1:
        raise ValueError(f"dof = {dof}: the residual variance needs at least one degree of freedom")
    norms = np.linalg.norm(J, axis=0)
    norms_safe = np.where(norms > 0, norms, 1.0)
    _, s, Vt = np.linalg.svd(J / norms_safe, full_matrices=False)
    smax = s[0] if s.size else 0.0
    null = s <= rank_tol * smax
    chi2 = float(r @ r)
    var = 1.0 if sigma_given else chi2 / dof
    s_ok = np.where(null, np.inf, s)
    cov = ((Vt.T / s_ok**2) @ Vt * var) / np.outer(norms_safe, norms_safe)
    cov = 0.5 * (cov + cov.T)  # symmetric to the last bit (a correlation table reads both ways)
    null_vectors = tuple((float(s[k]), Vt[k].copy()) for k in np.nonzero(null)[0])
    undetermined = {k for _, v in null_vectors for k, c in enumerate(v) if abs(c) > NULL_COMPONENT}
    undetermined |= {int(k) for k in np.nonzero(norms == 0)[0]}
    return Covariance(cov, s, null_vectors, frozenset(undetermined), chi2, var, int(dof))
