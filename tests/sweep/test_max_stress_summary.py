"""The numbers of the max-stress figure (sweep.paper_figures.max_stress_summary, issue #12), from
real study results written by `python -m sweep run` (in process, --workers 0) and read back.

Specified: the converged curve's quasi-static end is 2/(3 sqrt 3) within its error estimate, its
free-drying end is the free-drying scene's maximum, no finite F_d* has its maximum at t = 0, and
the paper-grid twin is found beside the converged file and summarised per cell count.  Small
studies at rtol 1e-2 (nothing here depends on accuracy)."""

from __future__ import annotations

import math

import pytest

from sweep.cli import commands as cli
from sweep.paper_figures import max_stress_summary

COMMON = """
[scene]
mu0 = 0.0
mu = -5e3

[tolerance]
rtol = 1e-2
"""

CONVERGED = (
    """
[study]
title = "max-stress summary test, converged"
kind = "max_stress_curve"
observables = ["max_s_theta", "max_s_theta_err", "t_max_s_theta", "resolved"]
"""
    + COMMON
    + """
[axes]
fd_star = [1.0, 1e3, 1e4, inf]
"""
)

PAPER = (
    """
[study]
title = "max-stress summary test, paper grid"
kind = "max_stress_curve"
observables = ["max_s_theta", "t_max_s_theta"]
"""
    + COMMON
    + """grid = "paper"

[axes]
fd_star = [1e3, 1e4, 1e5, inf]
cells = [50, 100]
"""
)


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    d = tmp_path_factory.mktemp("msc")
    for name, text in (("msc", CONVERGED), ("msc_paper", PAPER)):
        (d / f"{name}.toml").write_text(text)
        rc = cli.main(["run", str(d / f"{name}.toml"), "--out", str(d / f"{name}.nc"), "--workers", "0"])
        assert rc == 0
    return max_stress_summary(d / "msc.nc")


def test_converged_ends_are_the_quasi_static_limit_and_free_drying(summary):
    s1, e1, _ = summary["converged 1"]
    assert abs(s1 - 2.0 / (3.0 * math.sqrt(3.0))) <= max(e1, 1e-3)  # the closed form, 0.3849
    sf, ef, tf = summary["converged free"]
    assert sf == pytest.approx(28.74, rel=1e-2) and tf == 0.0  # free drying: its maximum at t = 0+
    assert summary["smallest F_d* with the maximum at t = 0"] is None
    assert summary["converged 1e+03"][0] < summary["converged 1e+04"][0] < sf
    assert summary["resolved"][1] == 4


def test_paper_grid_twin_is_summarised_per_cell_count(summary):
    for n in (50, 100):
        p = summary[f"paper grid {n} cells"]
        assert p["free"] == pytest.approx(28.74, rel=1e-2)
        lo, hi, s_lo, s_hi = p["largest jump"]
        assert lo < hi and s_lo < s_hi
