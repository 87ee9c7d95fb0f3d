"""The two swelling maps of the paper on the model's fields (issue #12; docs/figures.md): the
space-time stress map (app:stressmap) and the porosity isolines (app:coreshell).

Specified, on free swelling mu*_0 = -5e3 -> mu* = 0 with the paper's material:
- "the outer shell is in a strong and anisotropic state of compression while the inner core is in
  a more isotropic state of tension": the mean total stress is tensile inside and compressive
  outside one zero r0, the surface compression exceeds the core's tension, r0 lies between the
  core-shell interface a_core and the surface once the shell has formed, and the shell's
  int tau dV / int |sigma_mean| dV is several times the core's (sign convention: tension
  positive, sigma = s - p, solver.fields and sweep.meta);
- "for porosities greater than about 0.5, the isolines initially advance and then retreat. For
  smaller porosities, the isolines strictly retreat": on r_phi(t) in the current configuration,
  with a tolerance from phi_f_err (sweep.paper_figures.isoline_tracks), the levels split at one
  threshold between 0.45 and 0.6.
One fields run at rtol 1e-2 and 120 times (~2 s; measured: the same 96/48-cell ladder, the same
classification of every level and the same threshold bracket as the figure's rtol 1e-3, 240 times).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from sweep import paper_figures as pf
from sweep.analysis.fields import isolines, log_times

DATASET_LEVELS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95)
# The compression reaches inside the midway porosity a_core until the shell is ~0.1 a thick:
# measured r0 > a_core from t = 2.2e-6 on (the default ladder and one grid of 768 cells alike;
# at t = 1e-7, r0 = 1.047 < a_core = 1.071, near the phi_f = 0.35 isoline).
SHELL_FORMED = (1e-6, 5e-6)


@pytest.fixture(scope="module")
def swell():
    return pf.swelling_fields(pf.SWELL.replace(rtol=1e-2), log_times(1e-7, 1.0, 120))


@pytest.fixture(scope="module")
def stress(swell):
    st = pf.stress_structure(swell)
    core = np.isfinite(st["a_core"]) & (st["t"] > 0.0)
    assert core.sum() >= 30  # the core-shell structure lives from t = 0+ to ~1e-4
    return {k: v[core] for k, v in st.items()}


def test_mean_stress_is_tensile_inside_and_strongly_compressive_outside_one_zero(stress):
    """At every time with a core: sigma_mean changes sign once along r (over the points where it
    exceeds its error), tensile at the centre, compressive at the surface, and the surface
    compression exceeds the largest tension in the core (measured ratio >= 1.06)."""
    assert np.all(stress["n_sign"] == 1)
    assert np.all(stress["centre"] > 0.0)
    assert np.all(stress["surface"] < 0.0)
    assert np.all(-stress["surface"] > stress["core_max"])
    assert np.all((stress["r0"] > 0.0) & (stress["r0"] < stress["a"]))


def test_zero_mean_stress_lies_between_core_and_surface_once_the_shell_formed(stress):
    """From a time in SHELL_FORMED on, while the core exists: a_core < r0 < a, so the whole core
    r < a_core is in tension; before it, r0 < a_core (the compressive layer reaches into the
    porosity transition: a measured property of the model, stated in docs/figures.md)."""
    inside = stress["r0"] > stress["a_core"]
    k = int(np.argmax(inside))
    assert inside.any() and inside[k:].all() and not inside[:k].any()
    t_formed = stress["t"][k]
    assert SHELL_FORMED[0] < t_formed < SHELL_FORMED[1], t_formed
    assert np.all(stress["core_min"][k:] > 0.0)
    assert np.all(stress["r0"][k:] < stress["a"][k:])


def test_shell_is_anisotropic_and_core_nearly_isotropic(stress):
    """int tau dV / int |sigma_mean| dV over the shell (r > a_core) is at least 3 times the core's
    (r < a_core) at every time with a core (measured >= 5.3), and the shell's is of order one
    (tau comparable to the mean: > 0.5, measured 0.79..1.46)."""
    assert np.all(stress["aniso_shell"] > 3.0 * stress["aniso_core"])
    assert np.all(stress["aniso_shell"] > 0.5)


def test_each_isoline_is_the_only_crossing(swell):
    """phi_f rises outward (low-porosity core, high-porosity shell): at every time each scanned
    level is crossed at most once along R, so isolines' outermost crossing is the isoline."""
    phi = swell.phi_f.values
    for lev in pf.SCAN_LEVELS:
        s = np.sign(phi - lev)
        s = [row[row != 0] for row in s]
        assert max(np.count_nonzero(np.diff(row)) for row in s) <= 1, lev


def test_isolines_above_half_advance_then_retreat_and_below_only_retreat(swell):
    """The Dataset's levels: 0.6..0.95 advance (r_phi rises above its birth radius by more than
    its tolerance, then falls below its maximum, one maximum, within tolerance) and 0.2..0.5 only
    retreat (never above the birth radius minus tolerance, non-increasing within tolerance).
    The tracks are the Dataset's r_phi."""
    rp, tol = pf.isoline_tracks(swell, DATASET_LEVELS)
    np.testing.assert_array_equal(rp, swell.r_phi.values)
    assert np.all(tol[np.isfinite(rp)] > 0.0)
    t, a0 = swell.time.values, swell.attrs["a0"]
    kinds = [pf.isoline_motion(t, rp[:, j], tol[:, j], a0)["kind"] for j in range(len(DATASET_LEVELS))]
    assert kinds == [pf.RETREAT] * 4 + [pf.ADVANCE] * 5, kinds


def test_threshold_is_about_one_half_and_the_tolerance_covers_the_converged_one(swell):
    """Scanning 0.20..0.94 by 0.02: the levels split at one threshold (retreat below, advance
    above, only within-tolerance levels between), bracketed within [0.45, 0.6] (the paper's
    "about 0.5"), the bracket at most 0.1 wide (measured (0.5, 0.56)).  On one grid of 768 cells
    (no tolerance) the net advance changes sign once, inside that bracket (measured 0.515..0.52):
    the tolerance is not hiding a different threshold."""
    _, bracket = pf.isoline_threshold(swell)
    assert bracket is not None
    lo, hi = bracket
    assert 0.45 <= lo < hi <= 0.6 and hi - lo <= 0.1 + 1e-12, bracket
    conv = pf.converged_threshold(768)
    assert conv is not None and lo <= conv[0] < conv[1] <= hi, (conv, bracket)


def test_core_interface_is_the_midway_isoline_and_advances_then_retreats(swell):
    """a_core is the isoline of (phi_0 + phi_eq)/2 = 0.586, above the threshold: it advances
    then retreats (the shadowgraph's core grows, then shrinks), within its tolerance."""
    phi0, phi_eq = 1.0 - 1.0 / swell.attrs["a0"] ** 3, 1.0 - 1.0 / swell.attrs["a_eq"] ** 3
    mid = 0.5 * (phi0 + phi_eq)
    rp, tol = pf.isoline_tracks(swell, (mid,))
    ac = swell.a_core.values
    np.testing.assert_array_equal(rp[:, 0], ac)
    np.testing.assert_array_equal(rp[:, 0], isolines(swell.R.values, swell.r.values, swell.phi_f.values, (mid,))[:, 0])
    mo = pf.isoline_motion(swell.time.values, ac, tol[:, 0], swell.attrs["a0"])
    assert mo["kind"] == pf.ADVANCE, mo
    assert mid > pf.isoline_threshold(swell)[1][1]


def test_both_figures_are_drawn(swell, tmp_path):
    """The drawing functions write the two PNGs from the one Dataset."""
    motion, bracket = pf.isoline_threshold(swell)
    pf.draw_stress_map(swell, tmp_path / "stress.png")
    pf.draw_isolines(swell, tmp_path / "iso.png", motion, bracket)
    for name in ("stress.png", "iso.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_kind_refuses_an_out_that_is_not_a_directory(tmp_path):
    """python -m sweep.paper_figures swelling_maps OUT: OUT must be an existing directory; else
    one line on stderr, exit 2, nothing written (before any work)."""
    out = tmp_path / "missing"
    p = subprocess.run(
        [sys.executable, "-m", "sweep.paper_figures", "swelling_maps", str(out)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m sweep.paper_figures swelling_maps: error:"), p.stderr
    assert "directory" in lines[0]
    assert list(tmp_path.iterdir()) == []
