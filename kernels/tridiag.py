"""Tridiagonal linear algebra for the implicit and stabilised steps (no pivoting: I - gamma h Jac
is diagonally dominant for the diffusive operator)."""

from numba import njit


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def thomas_factor(lo, di, up, c, d):
    """LU of the tridiagonal matrix (lo: sub, di: diag, up: super).  c, d: factors for thomas_solve.

    Returns 0, or 1 on a zero pivot.
    """
    n = di.shape[0]
    piv = di[0]
    if piv == 0.0:
        return 1
    d[0] = 1.0 / piv
    c[0] = up[0] * d[0] if n > 1 else 0.0
    for i in range(1, n):
        piv = di[i] - lo[i] * c[i - 1]
        if piv == 0.0 or piv != piv:
            return 1
        d[i] = 1.0 / piv
        c[i] = up[i] * d[i] if i < n - 1 else 0.0
    return 0


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def thomas_solve(lo, c, d, b, x):
    """Solve with the factors of thomas_factor; b and x may be the same array."""
    n = b.shape[0]
    x[0] = b[0] * d[0]
    for i in range(1, n):
        x[i] = (b[i] - lo[i] * x[i - 1]) * d[i]
    for i in range(n - 2, -1, -1):
        x[i] -= c[i] * x[i + 1]


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def gershgorin_radius(lo, di, up):
    """Upper bound on the spectral radius of a tridiagonal matrix (Gershgorin discs)."""
    n = di.shape[0]
    rho = 0.0
    for i in range(n):
        s = abs(di[i])
        if i > 0:
            s += abs(lo[i])
        if i < n - 1:
            s += abs(up[i])
        if s > rho:
            rho = s
    return rho


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def tridiag_matvec(lo, di, up, x, out):
    """out = T x for the tridiagonal T (lo: sub, di: diag, up: super)."""
    n = di.shape[0]
    for i in range(n):
        s = di[i] * x[i]
        if i > 0:
            s += lo[i] * x[i - 1]
        if i < n - 1:
            s += up[i] * x[i + 1]
        out[i] = s


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def factor_shifted(lo, di, up, gh, mlo, mdi, mup, c, d):
    """Form M = I - gh T (T tridiagonal) in mlo/mdi/mup and factor it for thomas_solve.

    The one matrix of every Rosenbrock stage.  Returns 0, or 1 on a zero pivot.
    """
    n = di.shape[0]
    for i in range(n):
        mlo[i] = -gh * lo[i]
        mdi[i] = 1.0 - gh * di[i]
        mup[i] = -gh * up[i]
    return thomas_factor(mlo, mdi, mup, c, d)
