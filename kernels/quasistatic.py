"""Closed-form quasi-static model of strongly evaporation-limited drying (appendix Quasi-static model).

The sphere stays uniform and isotropic: a_qs(t) = a0 - F_d* t until a_eq, and the effective
stress is s_qs = (a_qs^2 - 1)/a_qs^3 (eq. 29 with a_eq -> a_qs(t)), maximal 2/(3 sqrt 3) at
a = sqrt 3.  Valid when F_d* is far below the rate internal transport can supply (test:
tests/kernels/test_quasistatic.py measures where it agrees with the full model).
"""

import math

from numba import njit

SQRT3 = math.sqrt(3.0)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def s_qs(a):
    """Uniform effective stress (a^2 - 1)/a^3   (eq. 29)."""
    return (a * a - 1.0) / (a * a * a)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def quasistatic_scene(a0, a_eq, fd_star, out):
    """Observables of the quasi-static model for drying (a0 > a_eq) or flux-limited swelling.

    out: [max_s_theta, t_max_s_theta, a at the max, t_crossover = t_eq, t50, t90, t99].
    """
    rate = fd_star if a_eq < a0 else -fd_star  # da/dt = -F_d*
    t_eq = abs(a0 - a_eq) / fd_star
    lo = min(a0, a_eq)
    hi = max(a0, a_eq)
    a_best = a0
    if s_qs(a_eq) > s_qs(a_best):
        a_best = a_eq
    if lo < SQRT3 < hi and s_qs(SQRT3) > s_qs(a_best):
        a_best = SQRT3
    out[0] = s_qs(a_best)
    out[1] = (a0 - a_best) / rate if rate != 0.0 else 0.0
    out[2] = a_best
    out[3] = t_eq
    out[4] = 0.5 * t_eq
    out[5] = 0.9 * t_eq
    out[6] = 0.99 * t_eq
