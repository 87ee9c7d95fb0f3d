"""Dense output of kernels.solve inside an accepted step: a(t) at the requested times, the
crossings t50..t99 on the same monotone cubic, and the state at the requested field times.
"""

from numba import njit

from .observe import hermite, hermite_crossing, monotone_slopes

FRACTIONS = (0.5, 0.9, 0.99)  # of the change a0 -> a_eq: t50, t90, t99


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def report_times(t, t_new, a, a_new, da_old, da_new, out, it_times, a_lo, a_hi):
    """a(t) at the requested times (out.times into out.a_at) inside the accepted step [t, t_new]:
    the Hermite cubic with monotone slopes, clipped to [a_lo, a_hi].  Returns the index of the
    next requested time."""
    times = out.times
    a_at = out.a_at
    while it_times < times.shape[0] and times[it_times] <= t_new:
        a_at[it_times] = min(a_hi, max(a_lo, hermite(t, t_new, a, a_new, da_old, da_new, times[it_times])))
        it_times += 1
    return it_times


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy", inline="always")
def fractions(o, nfr, a0, a_eq, t, t_new, a, a_new, da_old, da_new):
    """t50, t90, t99 (FRACTIONS) that a crosses inside the accepted step, on the same cubic.
    nfr: how many were found before; returns how many are found now."""
    while nfr < 3:
        target = a0 + FRACTIONS[nfr] * (a_eq - a0)
        if (a_new - target) * (a_eq - a0) >= 0.0:
            tf = hermite_crossing(t, t_new, a, a_new, da_old, da_new, target)
            if nfr == 0:
                o.t50 = tf
            elif nfr == 1:
                o.t90 = tf
            else:
                o.t99 = tf
            nfr += 1
        else:
            break
    return nfr


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def snapshot(t, t_new, v, vnew, f, fnew, snaps, k):
    """Dense output for the requested field times in (t, t_new]: per cell, the cubic Hermite of its
    volume v_i - v_{i-1} from the values and right-hand sides at both ends of the accepted step,
    slopes limited to a monotone interpolant (observe.monotone_slopes), and the faces' cumulative
    volumes v_i as the running sums.  A monotone interpolant stays between its end values, so
    every cell keeps J > 1; the faces interpolated one by one did not (neighbouring faces crossed
    over the long late steps of free swelling on 384 cells: a cell of volume -0.14 at t = 3e-3).
    The step sequence is the one a run without snapshots takes, bit for bit.  snaps:
    kernels.params.Snapshots.  Returns the next k."""
    snap_t = snaps.t
    snap_v = snaps.v
    while k < snap_t.shape[0] and snap_t[k] <= t_new:
        acc = 0.0
        p0 = 0.0
        p1 = 0.0
        q0 = 0.0
        q1 = 0.0
        for i in range(v.shape[0]):
            y0 = v[i] - p0
            y1 = vnew[i] - p1
            d0, d1 = monotone_slopes(t, t_new, y0, y1, f[i] - q0, fnew[i] - q1)
            acc += hermite(t, t_new, y0, y1, d0, d1, snap_t[k])
            snap_v[k, i] = acc
            p0 = v[i]
            p1 = vnew[i]
            q0 = f[i]
            q1 = fnew[i]
        k += 1
    return k
