"""Observers computed on the fly from the accepted states (no field storage)."""
import math

from numba import njit

from .fv import capped_surface_state


@njit(cache=True, error_model="numpy")
def hermite(t0, t1, y0, y1, d0, d1, t):
    """Cubic Hermite interpolant of y on [t0, t1] from values and slopes at both ends."""
    h = t1 - t0
    s = (t - t0) / h
    h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s)
    h10 = s * (1.0 - s) * (1.0 - s)
    h01 = s * s * (3.0 - 2.0 * s)
    h11 = s * s * (s - 1.0)
    return h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1


@njit(cache=True, error_model="numpy")
def hermite_crossing(t0, t1, y0, y1, d0, d1, target):
    """First time in [t0, t1] where the Hermite interpolant reaches target (y0, y1 bracket it)."""
    lo = t0
    hi = t1
    up = y1 > y0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        ym = hermite(t0, t1, y0, y1, d0, d1, mid)
        if (ym >= target) == up:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


@njit(cache=True, error_model="numpy")
def surface_state(a, capped, Js_free, mu_star, fd_star, work, w, alpha, chi, beta, tmp):
    """(J_s, mu_s) at the surface: the free state, or the evaporation-limited one with mu_d.

    work holds the cell states of the same state (left by the rhs call that produced surf).
    """
    if capped < 0.5:
        return Js_free, mu_star
    n = work.shape[1]
    mu_d = capped_surface_state(a, fd_star, work[0, n - 1], work[1, n - 1], work[2, n - 1], work[3, n - 1],
                                work[4, n - 1], work[5, n - 1], w, alpha, chi, beta, Js_free, tmp)
    return tmp[0], mu_d


@njit(cache=True, error_model="numpy")
def max_cell_stress(work):
    """(max_i s_t, index) over cell centres (work[6] = s_t)."""
    st = work[6]
    best = -math.inf
    ib = 0
    for i in range(st.shape[0]):
        if st[i] > best:
            best = st[i]
            ib = i
    return best, ib
