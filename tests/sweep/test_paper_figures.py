"""The measured early-time swelling power law (docs/figures.md, issue #12)."""

import math

from sweep.paper_figures import POWER_HALVES, POWER_WINDOW, swelling_exponents


def test_swelling_power_law_is_one_exponent_over_its_window():
    """Free swelling mu*_0 = -5e3 -> 0: (a/a_d - 1) ~ t**n on POWER_WINDOW (1e-5..1e-3) is one power
    law: the exponents fitted on its two decades separately agree within 0.03 (measured 0.395,
    0.380), and the whole-window exponent lies between them and within 0.03 of the paper's ~0.38
    for the model (measured 0.391).  A curve bending in the window (e.g. a window reaching the
    saturation near t = 1e-2, where the local exponent is 0.06) fails."""
    assert POWER_HALVES[0][0] == POWER_WINDOW[0] and POWER_HALVES[-1][1] == POWER_WINDOW[1]
    r, tr, n, (n1, n2) = swelling_exponents()
    assert r["status_code"] == 0
    assert all(math.isfinite(x) for x in (n, n1, n2))
    assert abs(n1 - n2) < 0.03, (n1, n2)
    assert min(n1, n2) <= n <= max(n1, n2), (n, n1, n2)
    assert abs(n - 0.38) < 0.03, n
