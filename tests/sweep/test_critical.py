"""The critical drying rate (sweep.analysis.critical): consistent with forward scenes, edge cases in words,
a checked bracket, reuse of solved scenes, and the inverse question (stress at a given rate)."""

import math

import pytest

from sweep.analysis import critical
from sweep.analysis.critical import CriticalError, at_rate, clear_memo, critical_rate
from sweep.scene import Scene, run_scene
from sweep.units import Scales

W = 1.09e-4  # the paper's beads
SCALES = Scales(a_d="0.76 mm")  # the bead of the paper's Fig. 1; the rest from its Sec. III
SCENE = Scene(omega_ratio=W, rtol=1e-2)  # drying from water (mu*_0 = 0) into mu* = -5e3 (RH 0.58)
QS = 2.0 / (3.0 * math.sqrt(3.0))


@pytest.fixture(scope="module")
def crit():
    clear_memo()
    return critical_rate(SCENE, "100 kPa", SCALES)


def max_s(fd, rtol=SCENE.rtol):
    """A forward scene, solved directly (not through the critical-rate memo)."""
    r = run_scene(SCENE.replace(fd_star=fd, rtol=rtol))
    assert r["status"] == "ok"
    return r["max_s_theta"], r["max_s_theta_err"]


def test_critical_rate_is_consistent_with_forward_scenes(crit):
    """At the returned F_d* the stress is below the fracture stress and within the scene's error
    estimate of it; solving at F_d* -+ its error bar brackets the fracture stress.  The bar covers
    the true error: scenes 10x tighter (rtol 1e-3) at F_d* -+ the bar bracket the fracture stress
    even with their own error estimates taken against them, so the tighter scenes' critical rate
    lies inside the bar.  (Measured: the bar is 1.3 % of F_d*, the rtol 1e-2 stress estimate
    through the slope d max_s/d ln F_d* ~ 3.7; the rtol 1e-4 root is 3e-4 from F_d*.  The bar is
    asserted under 2 %, so the bracket is no vacuous check.)"""
    assert crit["verdict"] == "critical"
    fc, err = crit["critical_fd_star"], crit["critical_fd_star_err"]
    s_f = crit["fracture_stress"]
    assert s_f == pytest.approx(1e5 / SCALES.stress_scale(W), rel=1e-15)
    assert crit["max_s_theta_qs"] < s_f < crit["max_s_theta_free"]
    assert 0 < err < 0.02 * fc
    s_c, e_c = max_s(fc)
    assert s_c < s_f
    assert s_f - s_c <= e_c
    assert max_s(fc - err)[0] < s_f < max_s(fc + err)[0]
    (s_lo, e_lo), (s_hi, e_hi) = (max_s(f, rtol=1e-3) for f in (fc - err, fc + err))
    assert s_lo + e_lo < s_f < s_hi - e_hi


def test_error_bar_covers_the_more_accurate_answer(crit):
    """The rtol = 1e-2 answer lies within the error bars of the default-accuracy one (rtol 1e-3),
    and the looser query states the larger bar.  (Measured: against rtol 1e-4 the actual errors
    are 0.1-0.65 of the stated bars at 10-300 kPa, for both rtol.)"""
    fine = critical_rate(SCENE.replace(rtol=1e-3), "100 kPa", SCALES)
    assert fine["verdict"] == "critical"
    diff = abs(crit["critical_fd_star"] - fine["critical_fd_star"])
    assert diff <= crit["critical_fd_star_err"] + fine["critical_fd_star_err"]
    assert crit["critical_fd_star_err"] > 2 * fine["critical_fd_star_err"]


def test_critical_rate_in_lab_units(crit):
    """critical_rate_mm_h = F_d* a_d/tau, its error the same way; tau and the stress scale reported."""
    tau = SCALES.tau(W)
    assert crit["tau_s"] == tau
    assert crit["stress_scale_pa"] == SCALES.stress_scale(W)
    assert crit["fracture_stress_pa"] == pytest.approx(1e5, rel=1e-15)
    assert crit["critical_rate_mm_h"] == pytest.approx(crit["critical_fd_star"] * 0.76e-3 / tau * 3.6e6, rel=1e-14)
    assert crit["critical_rate_mm_h_err"] == pytest.approx(
        crit["critical_fd_star_err"] * 0.76e-3 / tau * 3.6e6, rel=1e-14
    )
    assert crit["critical_rate_m_s"] == pytest.approx(crit["critical_rate_mm_h"] / 3.6e6, rel=1e-14)
    # the inverse question at that rate in mm/h: just below 100 kPa; 1 % faster: above
    below = at_rate(SCENE, f"{crit['critical_rate_mm_h']!r} mm/h", SCALES)
    above = at_rate(SCENE, f"{1.01 * crit['critical_rate_mm_h']!r} mm/h", SCALES)
    assert below["fd_star"] == pytest.approx(crit["critical_fd_star"], rel=1e-14)
    assert below["max_s_theta_pa"] < 1e5 < above["max_s_theta_pa"]
    assert below["max_s_theta_kpa"] == pytest.approx(below["max_s_theta_pa"] / 1e3, rel=1e-15)


def test_a_dimensionless_fracture_stress_is_in_units_of_the_stress_scale(crit):
    r = critical_rate(SCENE, crit["fracture_stress"], SCALES)
    assert r["verdict"] == "critical"
    assert r["critical_fd_star"] == pytest.approx(crit["critical_fd_star"], rel=1e-3)
    assert r["fracture_stress_pa"] == pytest.approx(1e5, rel=1e-14)


def test_second_call_reuses_every_solved_scene(crit):
    assert crit["solves"] >= 4  # free drying, two bracket ends, root iterations
    again = critical_rate(SCENE, "100 kPa", SCALES)
    assert again["solves"] == 0
    assert {k: v for k, v in again.items() if k != "wall_s"} == {
        k: v for k, v in crit.items() if k not in ("wall_s", "solves")
    } | {"solves": 0}


def test_below_the_quasi_static_stress_it_cracks_at_any_rate():
    """1 kPa is below the quasi-static maximum 2/(3 sqrt 3) (5.7 kPa here): no solve needed."""
    r = critical_rate(SCENE, "1 kPa", SCALES)
    assert r["verdict"] == "cracks-at-any-rate"
    assert r["max_s_theta_qs"] == pytest.approx(QS, rel=1e-12)
    assert r["critical_fd_star"] is None and r["critical_rate_mm_h"] is None
    assert r["solves"] == 0
    assert "any drying rate" in r["message"]


def test_above_the_free_drying_maximum_it_never_cracks():
    r = critical_rate(SCENE, "1 MPa", SCALES)
    assert r["verdict"] == "never-cracks"
    assert r["fracture_stress"] > r["max_s_theta_free"] > 10 * QS
    assert r["critical_fd_star"] is None
    assert "never cracks" in r["message"]


def test_just_above_the_quasi_static_stress_the_critical_rate_is_slow():
    """1 % above the quasi-static maximum: a small critical F_d* (the stress excess grows ~F_d*)."""
    r = critical_rate(SCENE, QS * 1.01)
    assert r["verdict"] == "critical"
    assert r["critical_fd_star"] < 1e3
    assert max_s(r["critical_fd_star"])[0] < QS * 1.01 < max_s(1.05 * r["critical_fd_star"])[0]
    assert r["critical_rate_mm_h"] is None  # no dry radius given


def test_no_bracket_is_said_in_words(monkeypatch):
    """If the search range ends before the stress reaches the fracture stress, the verdict is
    "failed" and the message says where the critical rate lies; nothing is invented."""
    monkeypatch.setattr(critical, "FD_MAX", 1e3)
    r = critical_rate(SCENE, "100 kPa", SCALES)
    assert r["verdict"] == "failed"
    assert r["critical_fd_star"] is None
    assert "no bracket" in r["message"] and "above 1000" in r["message"]
    assert max(p[0] for p in r["points"] if math.isfinite(p[0])) == 1e3


def test_a_failed_scene_fails_the_query(monkeypatch):
    real = critical.run_scene

    def flaky(scene):
        r = real(scene)
        if math.isfinite(scene.fd_star):
            r = dict(r, status="max_steps", status_code=2, message="step budget exhausted")
        return r

    clear_memo()
    monkeypatch.setattr(critical, "run_scene", flaky)
    r = critical_rate(SCENE, "100 kPa", SCALES)
    clear_memo()
    assert r["verdict"] == "failed"
    assert "failed" in r["message"] and "max_steps" in r["message"]


def test_refused_inputs():
    with pytest.raises(CriticalError, match="drying scene"):
        critical_rate(Scene(mu0=-5e3, mu=0.0), "100 kPa")
    with pytest.raises(CriticalError, match="finite and > 0"):
        critical_rate(SCENE, -1.0)
    with pytest.raises(ValueError, match="fracture stress: '100 mm' is a length, not a stress"):
        critical_rate(SCENE, "100 mm")


def test_at_rate_of_the_paper_bead():
    """0.284 mm/h (F_d* = 50.5): the max stress and crossover time of the forward scene, with their
    lab twins; quasi-static here (F_d* << 1e2), so the max stress is ~ 2/(3 sqrt 3)."""
    r = at_rate(SCENE, "0.284 mm/h", SCALES)
    assert r["fd_star"] == pytest.approx(50.5, rel=2e-3)
    direct = run_scene(SCENE.replace(fd_star=r["fd_star"]))
    assert r["max_s_theta"] == direct["max_s_theta"] == pytest.approx(QS, rel=0.02)
    assert r["max_s_theta_pa"] == r["max_s_theta"] * SCALES.stress_scale(W)
    assert r["t_crossover_h"] == pytest.approx(direct["t_crossover"] * SCALES.tau(W) / 3600, rel=1e-15)
    assert 10 < r["t_crossover_h"] < 20  # the paper's beads take ~15 h to dry
    assert r["rate_mm_h"] == pytest.approx(0.284, rel=1e-14)
    assert at_rate(SCENE, r["fd_star"], SCALES)["max_s_theta"] == r["max_s_theta"]
