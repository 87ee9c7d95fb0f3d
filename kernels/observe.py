"""Observers computed on the fly from the accepted states (no field storage), and the settling rule."""

import math

import numpy as np
from numba import njit

from .fv import AUTO, capped_surface_state, rhs_mode
from .state import Surf, Work


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def hermite(t0, t1, y0, y1, d0, d1, t):
    """Cubic Hermite interpolant of y on [t0, t1] from values and slopes at both ends."""
    h = t1 - t0
    s = (t - t0) / h
    h00 = (1.0 + 2.0 * s) * (1.0 - s) * (1.0 - s)
    h10 = s * (1.0 - s) * (1.0 - s)
    h01 = s * s * (3.0 - 2.0 * s)
    h11 = s * s * (s - 1.0)
    return h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def monotone_slopes(t0, t1, y0, y1, d0, d1):
    """Slopes (d0, d1) limited so that the cubic Hermite on [t0, t1] is monotone between y0 and y1
    (Fritsch & Carlson, SIAM J. Numer. Anal. 17, 1980; alpha = d0/delta, beta = d1/delta with delta
    the secant slope): unchanged where the cubic already is monotone (their exact region), else
    negative ratios set to 0 and (alpha, beta) scaled into the circle alpha^2 + beta^2 <= 9.

    Why: a(t) is monotone, but the step control lets a step span several relaxation times once
    the gel is nearly settled (the L-stable steppers allow it), and there the slopes are no longer
    those of a cubic through the step: free drying, 48 cells, a step 3.5e-4 -> 4.3e-4 with
    h d0 = 3.9 (y1 - y0) overshot a_eq; at rest (y1 = y0 to round-off) the slopes are round-off of
    the rhs (|da/dt| ~ 1e-8..1e-6), and h d0 across a step of 1e5 moved a by up to 0.23
    (kernels.solve stops there, and this keeps the last steps before it monotone;
    tests/kernels/test_a_at.py).
    """
    delta = (y1 - y0) / (t1 - t0)
    if delta == 0.0:
        return 0.0, 0.0
    al = d0 / delta
    be = d1 / delta
    if al >= 0.0 and be >= 0.0:
        s = al + be - 2.0
        if (
            s <= 0.0
            or 2.0 * al + be <= 3.0
            or al + 2.0 * be <= 3.0
            or (al - (2.0 * al + be - 3.0) ** 2 / (3.0 * s) >= 0.0)
        ):
            return d0, d1  # already monotone (Fritsch-Carlson's exact region): unchanged, bit for bit
    if not (al >= 0.0):
        al = 0.0
    if not (be >= 0.0):
        be = 0.0
    r2 = al * al + be * be
    if r2 > 9.0:
        tau = 3.0 / math.sqrt(r2)
        al *= tau
        be *= tau
    return al * delta, be * delta


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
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


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def surface_state(a, capped, Js_free, amb, work, mat, tmp):
    """(J_s, mu_s) at the surface: the free state, or the evaporation-limited one with mu_d.

    work holds the cell states of the same state (left by the rhs call that produced surf);
    amb, mat: the AMBIENT and MATERIAL records (kernels.params).
    """
    if capped < 0.5:
        return Js_free, amb.mu_star
    mu_d = capped_surface_state(a, amb.fd_star, work, mat, Js_free, tmp)
    return tmp[0], mu_d


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def snapshot_rows(v_all, which, initial, pb0, pb, cells, surface, sc):
    """Raw field rows of the snapshot states v_all[which] (eq:phi_law surface in mode AUTO, eq:mustar).

    cells[:, row]: J, r_c, ln r_c, m = s_r - Pi, g = s_r - s_t, s_t of the cells; surface[:, row]:
    a, capped, J_s, mu_s, F_d.  initial[k]: state k is before the ambient change (its surface
    sees pb0's ambient, mu0 and no limit), else pb's (kernels.params.Problem each).  sc: a
    kernels.params.Scratch (its vec's first row holds the rhs).  Returns -1, or the first row
    whose state is outside the model's domain.
    """
    n = v_all.shape[1]
    work = sc.work
    surf = sc.surf
    dvdt = sc.vec[0]
    for row in range(which.shape[0]):
        k = which[row]
        p = pb0 if initial[k] else pb
        surf[:] = 0.0
        surf[Surf.JS] = 2.0  # the surface solve's first guess, as for a first rhs call
        if rhs_mode(v_all[k], p, np.int64(AUTO), work, surf, dvdt) != 0:  # int64: as the loop's modes
            return row
        # element by element: a row assigned from an array would compile numba's shape-mismatch
        # error with its string formatting (docs/kernels.md, "Cold compile of the default build")
        for i in range(n):
            cells[0, row, i] = work[Work.J, i]
            cells[1, row, i] = work[Work.RC, i]
            cells[2, row, i] = work[Work.LNR, i]
            cells[3, row, i] = work[Work.M, i]
            cells[4, row, i] = work[Work.G, i]
            cells[5, row, i] = work[Work.ST, i]
        a = surf[Surf.A]
        capped = surf[Surf.CAPPED]
        Js, mu_s = surface_state(a, capped, surf[Surf.JS], p.amb, work, p.mat, sc.tmp)
        surface[0, row] = a
        surface[1, row] = capped
        surface[2, row] = Js
        surface[3, row] = mu_s
        surface[4, row] = -dvdt[n - 1] / (a * a)
    return -1


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def max_index(x):
    """(max_i x_i, its first index i); (-inf, 0) if empty or all NaN."""
    best = -math.inf
    ib = 0
    for i in range(x.shape[0]):
        if x[i] > best:
            best = x[i]
            ib = i
    return best, ib


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def max_cell_stress(work):
    """(max_i s_t, index) over cell centres (the work row ST)."""
    return max_index(work[Work.ST])


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def settled(v, dvref, a, a0, a_eq, settle):
    """The settling rule of every Lagrangian run (kernels.solve, kernels.reference): |a - a_eq|
    and max |J - J_eq| within settle of their initial distances."""
    if abs(a - a_eq) > settle * abs(a0 - a_eq):
        return False
    Jeq = a_eq * a_eq * a_eq
    J0 = a0 * a0 * a0
    lim = settle * abs(J0 - Jeq)
    vlo = 0.0
    for i in range(v.shape[0]):
        J = (v[i] - vlo) / dvref[i]
        if abs(J - Jeq) > lim:
            return False
        vlo = v[i]
    return True


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def reset(obs, init):
    """Every field of the 1-element record array obs set to its initial value (init: a
    kernels.state Layout's ``init``, in field order); returns the record."""
    flat = obs.view(np.float64)
    for i in range(len(init)):
        flat[i] = init[i]
    return obs[0]


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def close_run(o, a, t, steps, rejects, nrhs):
    """The run's last state (a, t) and its step counts into the observables record o (either loop's)."""
    o.a_final = a
    o.t_final = t
    o.steps = steps
    o.rejected = rejects
    o.rhs_evals = nrhs
