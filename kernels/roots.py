"""Scalar root bracketing shared by the surface solves."""
from numba import njit


@njit(cache=True, error_model="numpy")
def illinois_update(x, fx, lo, hi, flo, fhi, side):
    """One Illinois (modified regula falsi) bracket update for a root of f with f(lo) > 0 > f(hi).

    x, fx: the new point and its value.  Returns the new (lo, hi, flo, fhi, side); the retained
    end's value is halved when the same side moves twice, which keeps the convergence superlinear.
    """
    if fx > 0.0:
        lo = x
        flo = fx
        if side == 1:
            fhi *= 0.5
        side = 1
    else:
        hi = x
        fhi = fx
        if side == -1:
            flo *= 0.5
        side = -1
    return lo, hi, flo, fhi, side
