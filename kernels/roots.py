"""Scalar root finding shared by the surface solves and the event location.

* ``step_bracket``, ``falsi_point`` and ``illinois_update``: the bracket [0, h] of a search on a
  step length and one Illinois (modified regula falsi) step on it; the release location
  (kernels.release) and the Eulerian surface-mode switch (kernels.eulerian.loop) use them.
* ``falling_root_start``/``falling_root_next``: the root of a decreasing g with g(x0) > 0 on a
  bracket grown upward from x0, then Illinois.  The evaporation-limited surface state is this
  search three times (kernels.fv.capped_surface_state in ln(J_s - 1), capped_surface_mu in mu,
  the paper's scheme in mu), each with its own g.  The search is written once by reverse
  communication: the caller evaluates g where the state says and passes the value back,

      s = falling_root_start(x0, step, anchored)
      while s.phase != DONE:
          s = falling_root_next(s, g(s.x), max_grow, g_tol, max_iter)
      root = s.x

  (numba can pass a compiled g as an argument, but a function compiled with a dispatcher
  argument was, depending on the argument tuple, refused by numba's on-disk cache: "uses
  dynamic globals"; this form has no function argument).
"""

from collections import namedtuple

import numpy as np
from numba import njit

# phases of a falling-root search
START = 0  # s.x = x0 is to be evaluated
GROW = 1  # s.x = s.hi, an upper bracket end, is to be evaluated
ILLINOIS = 2  # s.x, a regula falsi point inside [lo, hi], is to be evaluated
DONE = 3  # s.x is the root

RootSearch = namedtuple(
    "RootSearch", ("x", "lo", "hi", "flo", "fhi", "side", "step", "x0", "anchored", "grown", "iters", "phase")
)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def step_bracket(h, g0, gh):
    """The bracket [0, h] of a root of g on a step length, g(0) = g0 and g(h) = gh of opposite
    signs, as the (lo, hi, flo, fhi, side) of illinois_update (side 0: no end has moved yet)."""
    return 0.0, h, g0, gh, np.int64(0)  # int64, not a literal (one specialisation of illinois_update)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def falsi_point(lo, hi, flo, fhi):
    """The regula falsi point of the bracket [lo, hi] with values flo, fhi of opposite signs."""
    return (lo * fhi - hi * flo) / (fhi - flo)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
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


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def falling_root_start(x0, step, anchored):
    """A search for the root above x0 of a decreasing g (module docstring): evaluate g at x0 first.

    The upper end of the bracket is tried at x0 + step, then, while g stays positive, 2, 4, ...
    times step further: from x0 itself (``anchored``) or from the previous end."""
    return RootSearch(x0, x0, x0, 0.0, 0.0, 0, step, x0, anchored, 0, 0, START)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def falling_root_next(s, gx, max_grow, g_tol, max_iter):
    """The search state after gx = g(s.x).  Done (s.phase == DONE, the root in s.x) when
    |g| <= g_tol, the bracket has closed to 1e-15 relative, or after max_iter Illinois points;
    at once, with s.x = x0, when g(x0) is not > 0 (no root above x0).  The bracket grows at most
    max_grow times; the last point evaluated is always the one returned."""
    if s.phase == START:
        if not (gx > 0.0):
            return RootSearch(s.x, s.lo, s.hi, gx, s.fhi, s.side, s.step, s.x0, s.anchored, s.grown, s.iters, DONE)
        hi = s.x0 + s.step
        return RootSearch(hi, s.x0, hi, gx, 0.0, 0, s.step, s.x0, s.anchored, 0, 0, GROW)
    if s.phase == GROW:
        if gx > 0.0 and s.grown < max_grow:
            lo = s.hi
            step = s.step * 2.0
            hi = (s.x0 if s.anchored else lo) + step
            return RootSearch(hi, lo, hi, gx, 0.0, 0, step, s.x0, s.anchored, s.grown + 1, 0, GROW)
        x = falsi_point(s.lo, s.hi, s.flo, gx)
        return RootSearch(x, s.lo, s.hi, s.flo, gx, 0, s.step, s.x0, s.anchored, s.grown, 0, ILLINOIS)
    iters = s.iters + 1
    if abs(gx) <= g_tol or abs(s.hi - s.lo) <= 1e-15 * (abs(s.lo) + abs(s.hi)) or iters >= max_iter:
        return RootSearch(s.x, s.lo, s.hi, s.flo, s.fhi, s.side, s.step, s.x0, s.anchored, s.grown, iters, DONE)
    lo, hi, flo, fhi, side = illinois_update(s.x, gx, s.lo, s.hi, s.flo, s.fhi, s.side)
    return RootSearch(
        falsi_point(lo, hi, flo, fhi), lo, hi, flo, fhi, side, s.step, s.x0, s.anchored, s.grown, iters, ILLINOIS
    )
