"""Array log and exp that the compiler can vectorise (the cell loops' transcendental functions).

The cell loops of the right-hand side and the Jacobian spend most of their time in libm's scalar
log and exp (~12 ns a call on a 2-core AMD EPYC: 5 of the ~7 calls a cell needs per right-hand side).  These
array versions split each number into exponent and mantissa with integer operations on an int64
view of the bits and evaluate fdlibm's polynomials (e_log.c, e_exp.c, Sun Microsystems 1993) in
loops without calls, which LLVM turns into SIMD code.  Accuracy: within 1 ulp of libm's results
on the ranges the model uses (tests/kernels/test_vecmath.py).  Domain: finite normal positive x
for vlog; |x| < 708 for vexp (2^k must stay a normal number); the callers guarantee both.

Both work in place: ``x[i]`` is read and written at the same index in one array, which LLVM
vectorises; with a separate ``out`` that is ``x`` itself (every caller's case) it cannot rule out
a shifted overlap, and its run-time check sends the loop to the scalar version, ~2x slower
(docs/kernels.md).  ``ibuf`` is int64 scratch of the same length, another array than ``x`` (a
float64 row of the caller's work array viewed as int64 will do).
"""

import numpy as np
from numba import njit

LN2_HI = 6.93147180369123816490e-01
LN2_LO = 1.90821492927058770002e-10
INV_LN2 = 1.44269504088896338700e00
SQRT2 = 1.41421356237309514547
# e_log.c: log(1 + f) = f - f^2/2 + s (f^2/2 + R(z)),  s = f / (2 + f),  z = s^2
LG1, LG2, LG3 = 6.666666666666735130e-01, 3.999999999940941908e-01, 2.857142874366239149e-01
LG4, LG5, LG6 = 2.222219843214978396e-01, 1.818357216161805012e-01, 1.531383769920937332e-01
LG7 = 1.479819860511658591e-01
# e_exp.c: exp(r) = 1 + r + r c / (2 - c),  c = r - r^2 (P1 + r^2 (P2 + ...))
P1, P2, P3 = 1.66666666666666019037e-01, -2.77777777770155933842e-03, 6.61375632143793436117e-05
P4, P5 = -1.65339022054652515390e-06, 4.13813679705723846039e-08
MANT = 0x000FFFFFFFFFFFFF
ONE_BITS = 0x3FF0000000000000


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def vlog(x, ibuf):
    """x[i] = ln x[i], in place (fdlibm e_log.c; x finite, normal, > 0)."""
    n = x.shape[0]
    xi = x.view(np.int64)
    mb = ibuf.view(np.float64)
    for i in range(n):  # exponent k (into x) and mantissa m in [1, 2) (into ibuf)
        b = xi[i]
        ibuf[i] = (b & MANT) | ONE_BITS
        x[i] = float(((b >> 52) & 0x7FF) - 1023)
    for i in range(n):
        m = mb[i]
        k = x[i]
        if m > SQRT2:  # m in [sqrt(1/2), sqrt 2)
            m = 0.5 * m
            k = k + 1.0
        f = m - 1.0
        s = f / (2.0 + f)
        z = s * s
        w = z * z
        t1 = w * (LG2 + w * (LG4 + w * LG6))
        t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)))
        hfsq = 0.5 * f * f
        x[i] = k * LN2_HI - ((hfsq - (s * (hfsq + t1 + t2) + k * LN2_LO)) - f)


@njit(cache=True, _nrt=False, no_cfunc_wrapper=True, error_model="numpy")
def vexp(x, ibuf):
    """x[i] = e^x[i], in place (fdlibm e_exp.c reduction and polynomial; |x| < 708)."""
    n = x.shape[0]
    sb = ibuf.view(np.float64)
    for i in range(n):
        xv = x[i]
        kf = np.floor(xv * INV_LN2 + 0.5)
        hi = xv - kf * LN2_HI
        lo = kf * LN2_LO
        r = hi - lo
        t = r * r
        c = r - t * (P1 + t * (P2 + t * (P3 + t * (P4 + t * P5))))
        x[i] = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
        ibuf[i] = (np.int64(kf) + 1023) << 52  # the bits of 2^k
    for i in range(n):
        x[i] = x[i] * sb[i]
