"""The experiment figures' model curves in lab units (docs/figures.md, issue #12): the paper's
statements about its beads (Sec. III.B, III.C/IV.B, app:freedrying) asserted on the model.

The bead: alpha 250, chi 0.4, omega = Omega_f/Omega_p = 1.09e-4, RH 0.6 in air, a_d = 0.76 mm (the
paper's Fig. 1 bead), the paper's scales (sweep.units.Scales).  Each test solves its scenes once on
the default ladder at rtol 1e-3 (as the figures do; measured: swelling 0.6 s, drying 0.1 s, free
drying 0.3 s once compiled)."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from sweep import paper_figures as pf


def test_tau_of_the_paper_bead_is_the_papers():
    """tau = eta a_d**2 Omega_p / (k0 kB T) for a_d = 0.76 mm and omega 1.09e-4 lies within the
    paper's 20 % of its 4.5e5 s (measured 4.865e5 s, +8 %); and the figures' scales are the CLI's:
    `gelsweep scene --a-d 0.76mm --rh 60% --omega-ratio 1.09e-4 --fd-star 50.8 --json`
    reports the same tau_s, RH, a0 and a_eq in mm and F_d* in mm/h as the drying figure."""
    scales = pf.experiment_scales()
    tau = scales.tau(pf.EXP_OMEGA)
    assert abs(tau / pf.EXP_TAU_S - 1.0) < 0.2, tau
    proc = subprocess.run(
        [sys.executable, "-m", "sweep", "scene", "--a-d", "0.76mm", "--rh", "60%", "--mu0", "0"]
        + ["--omega-ratio", "1.09e-4", "--fd-star", "50.8", "--rtol", "1e-2", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    cli = json.loads(proc.stdout)
    scene = pf.experiment_scene("drying", 50.8)
    assert cli["tau_s"] == pytest.approx(tau, rel=1e-12)
    assert cli["rh"] == pytest.approx(pf.EXP_RH, rel=1e-12)
    r = pf.lab_run(scene)
    for key in ("a0_mm", "a_eq_mm", "fd_star_mm_h", "rate_scale_m_s"):
        assert cli[key] == pytest.approx(r[key], rel=1e-9), key


def test_swelling_bead_reaches_the_papers_swollen_size_with_the_models_exponent():
    """Swelling of the dry bead (RH 0.6 -> water): the swollen radius is the paper's ~6.4 a_d
    (Fig. 1) within 2 % (measured a_eq 6.4194 a_d = 4.879 mm, and the run ends at it within 1e-4);
    the early-time (a/a_d - 1) ~ t**n has one exponent on POWER_WINDOW (its two decades agree
    within 0.03; measured 0.387, 0.380) within 0.03 of the paper's ~0.38 for the model (measured
    0.386); swelling is done (t99) in hours, of order the paper's ~5 h: within a factor 2
    (measured 3.73 h)."""
    s = pf.swelling_experiment_numbers()
    assert s["status_code"] == 0
    assert abs(s["a_eq"] / pf.EXP_SWOLLEN - 1.0) < 0.02, s["a_eq"]
    assert abs(s["a_final"] / s["a_eq"] - 1.0) < 1e-4, (s["a_final"], s["a_eq"])
    assert s["a_eq_mm"] == pytest.approx(s["a_eq"] * 0.76, rel=1e-12)
    n1, n2 = s["n_halves"]
    assert abs(n1 - n2) < 0.03, (n1, n2)
    assert abs(s["n"] - 0.38) < 0.03, s["n"]
    assert 5.0 / 2 < s["t99_h"] < 5.0 * 2, s["t99_h"]
    # the lab trace is the dimensionless one times the scales: t in h from 0, a in mm from a0
    assert s["t_h"][0] == 0.0 and s["a_mm"][0] == pytest.approx(s["a0_mm"], rel=1e-12)
    assert s["t_h"][-1] == pytest.approx(s["trace"][-1, pf.T] * s["tau_h"], rel=1e-12)


def test_evaporation_limited_drying_at_50_8_falls_linearly_at_the_papers_rate_for_about_15_h():
    """Drying of the swollen bead in air (RH 0.6) at the paper's F_d* = 50.8: F_d* in lab units
    is 50.8 a_d/tau = 0.2857 mm/h, within 3 % of the paper's 0.284 mm/h (+0.6 %); until the
    crossover the flux is F_d* on every step and a(t) in mm is a straight line of slope -0.2857
    mm/h (least squares, to 1e-3, largest gap from the line below 1e-3 mm); the drying (t99)
    takes 14.05 h, of order the experiments' ~15 h: within 15 % of it; the crossover t_c (14.19
    h) comes after t99, i.e. the whole drying is evaporation-limited, as the paper's linear
    data."""
    r = pf.lab_run(pf.experiment_scene("drying", 50.8))
    assert r["status_code"] == 0
    rate = r["fd_star_mm_h"]
    assert rate == pytest.approx(pf.experiment_scales().rate_m_s(50.8, pf.EXP_OMEGA) * pf.MS_TO_MM_H, rel=1e-12)
    assert abs(rate / pf.EXP_RATE_MM_H[0] - 1.0) < 0.03, rate
    tc = r["t_crossover_h"]
    m = r["t_h"] < tc
    assert m.sum() >= 10
    slope, icpt = np.polyfit(r["t_h"][m], r["a_mm"][m], 1)
    assert abs(-slope / rate - 1.0) < 1e-3, (slope, rate)
    assert np.max(np.abs(r["a_mm"][m] - (icpt + slope * r["t_h"][m]))) < 1e-3
    fm = r["fd_t_s"] * pf.S_TO_H < tc
    assert np.max(np.abs(r["fd_mm_h"][fm] / rate - 1.0)) < 1e-6
    assert abs(r["t99_h"] / pf.EXP_DRY_H - 1.0) < 0.15, r["t99_h"]
    assert r["t99_h"] < tc, (r["t99_h"], tc)


def test_free_drying_of_the_same_bead_takes_about_a_minute_at_fluxes_far_above_the_data():
    """The same swollen bead dried freely (F_d* -> inf, app:freedrying): it is done (t99) "in a
    matter of minutes": between 10 s and 1 h (measured 64.1 s); its drying flux is orders of
    magnitude above the experiments' 0.284 mm/h: the mean over the drying, 0.99 (a0 - a_eq)/t99,
    is above 100 x 0.284 mm/h (measured 225 mm/h, 794 x), and the peak flux (fd_max, at the first
    step: grid-dependent, 1.1e7 mm/h) and the plotted trace's peak above that mean."""
    r = pf.free_drying_experiment_numbers()
    assert r["status_code"] == 0 and math.isinf(r["fd_star"])
    assert 10.0 < r["t99_s"] < 3600.0, r["t99_s"]
    assert r["fd_mean_mm_h"] > 100 * pf.EXP_RATE_MM_H[0], r["fd_mean_mm_h"]
    assert r["fd_max_mm_h"] > r["fd_mean_mm_h"]
    assert np.max(r["fd_mm_h"]) > r["fd_mean_mm_h"]  # the plotted trace (finest grid) too
