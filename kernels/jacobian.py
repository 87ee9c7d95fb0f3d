"""Tridiagonal Jacobian of kernels.fv.rhs by finite differences with three colours (3 RHS calls)."""
from numba import njit

from .fv import rhs_mode


@njit(cache=True, error_model="numpy")
def fd_jacobian(v, f0, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf,
                delta, vp, fp, lo, di, up):
    """lo/di/up of d(dv/dt)/dv at v (f0 = rhs(v), whose call left the cell J in work[0]).

    Column j perturbs v[j] by 1e-7 of the smaller fluid volume of its two cells, which keeps
    both cells' J > 1.  Columns j, j+3, j+6, ... share one RHS call.  Returns 0 or rhs status.
    """
    n = v.shape[0]
    J = work[0]
    for j in range(n):
        fl_lo = (J[j] - 1.0) * dvref[j]
        fl_hi = (J[j + 1] - 1.0) * dvref[j + 1] if j < n - 1 else fl_lo
        delta[j] = 1e-7 * min(fl_lo, fl_hi)
    for i in range(n):
        lo[i] = 0.0
        di[i] = 0.0
        up[i] = 0.0
    guess = surf[2]
    for colour in range(3):
        for j in range(n):
            vp[j] = v[j]
        for j in range(colour, n, 3):
            vp[j] = v[j] + delta[j]
        surf[2] = guess
        st = rhs_mode(vp, dvref, Rc, w, alpha, chi, beta, mu_star, fd_star, mode, work, surf, fp)
        if st != 0:
            surf[2] = guess
            return st
        for j in range(colour, n, 3):
            inv = 1.0 / delta[j]
            di[j] = (fp[j] - f0[j]) * inv
            if j > 0:
                up[j - 1] = (fp[j - 1] - f0[j - 1]) * inv
            if j < n - 1:
                lo[j + 1] = (fp[j + 1] - f0[j + 1]) * inv
    surf[2] = guess
    return 0
