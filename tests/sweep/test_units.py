"""Lab units (sweep.units): conversions checked against the paper's own numbers, exact round
trips, one-line errors naming the option, the study [scales] table in SI or with units."""

import math
import tomllib

import numpy as np
import pytest
from support import REPO

from kernels.laws import a_eq
from sweep.scene import Scene, run_scene
from sweep.units import (
    Q_,
    Scales,
    UnitsError,
    a_d_from_swollen,
    dimensional_twins,
    mu_from_rh,
    quantity,
    relative_humidity,
    rh_from_mu,
    scales_from_mapping,
)

W_BEADS = 1.09e-4  # Omega_f/Omega_p fitted to the paper's beads (Sec. III.B)
A_D = "0.76 mm"  # the bead of the paper's Fig. 1


def test_tau_of_the_paper_bead():
    """tau = eta a_d**2 Omega_p/(k0 kB T) for a_d = 0.76 mm, w = 1.09e-4 and the paper's Sec. III
    values is ~4.9e5 s (1 %), inside the paper's "tau ~ 4.5e5 s, 20 % spread over the beads"."""
    tau = Scales(a_d=A_D).tau(W_BEADS)
    # the same formula, evaluated independently by pint from the paper's numbers with their units
    ref = (
        Q_("1e-3 Pa s")
        * Q_("0.76 mm") ** 2
        * (Q_("2.99e-29 m^3") / W_BEADS)
        / (Q_("8.0e-20 m^2") * Q_("1.38e-23 J/K") * Q_("295 K"))
    ).m_as("s")
    assert tau == pytest.approx(ref, rel=1e-12)
    assert tau == pytest.approx(4.9e5, rel=0.01)
    assert abs(tau / 4.5e5 - 1.0) <= 0.20
    assert Scales(a_d="1.5 mm").tau(W_BEADS) > 3 * tau  # tau ~ a_d**2: a_d is needed and used


def test_drying_rate_of_the_paper_bead_is_fd_star_50():
    """0.284 mm/h on that bead is F_d* ~ 50.5 (the paper quotes 50.8 for it, Fig. 5)."""
    s = Scales(a_d=A_D)
    fd = s.fd_star("0.284 mm/h", W_BEADS)
    assert fd == pytest.approx(50.5, rel=2e-3)
    assert fd == pytest.approx(50.8, rel=0.01)
    assert s.fd_star("0.284mm/h", W_BEADS) == fd == s.fd_star(Q_(0.284, "mm/h"), W_BEADS)
    assert s.fd_star(0.284e-3 / 3600, W_BEADS) == pytest.approx(fd, rel=1e-15)  # a number is SI (m/s)
    # the stress scale kB T/Omega_p = kB T w/Omega_f needs no dry radius
    assert Scales().stress_scale(W_BEADS) == pytest.approx(1.38e-23 * 295 * W_BEADS / 2.99e-29, rel=1e-15)
    assert Scales().stress_scale(W_BEADS) == pytest.approx(14841, rel=1e-4)


def test_relative_humidity_gives_the_paper_initial_state():
    """mu* = (Omega_p/Omega_f) ln RH (paper Sec. III.A).  The paper starts its beads at RH ~ 0.6 and
    its model at mu*_0 = -5e3: at the beads' w that is RH = 0.58 (0.53 at the figures' w = 1.28e-4),
    and RH = 0.6 is mu* = -4.69e3.  The dry size at RH 0.6 does not depend on w (appendix
    "Equilibrium size in air") and is within 2 % of the paper's a0 = 1.067."""
    mu = mu_from_rh(relative_humidity("60 %", "--rh0"), W_BEADS)
    assert mu == math.log(0.6) / W_BEADS
    assert mu_from_rh(relative_humidity("60%", "--rh0"), W_BEADS) == mu
    assert mu_from_rh(relative_humidity("0.6", "--rh0"), W_BEADS) == mu
    assert mu == pytest.approx(-5e3, rel=0.07)
    assert rh_from_mu(-5e3, W_BEADS) == pytest.approx(0.6, abs=0.025)
    a_dry = [a_eq(mu_from_rh(0.6, w), w, 250.0, 0.4) for w in (W_BEADS, 1.28e-4)]
    assert a_dry[0] == pytest.approx(a_dry[1], rel=1e-5)
    assert a_dry[0] == pytest.approx(1.067, rel=0.02)
    assert relative_humidity("100 %", "--rh0") == 1.0 and mu_from_rh(1.0, W_BEADS) == 0.0


def test_dry_radius_from_the_swollen_radius():
    """The paper's Fig. 1 bead: a_d = 0.76 mm, fully swollen 6.4 a_d.  With w = 1.09e-4 the model's
    a_eq(mu* = 0) is 6.42, so the swollen radius gives back a_d within 0.5 %."""
    assert a_eq(0.0, W_BEADS, 250.0, 0.4) == pytest.approx(6.4, rel=5e-3)
    a_d = a_d_from_swollen(6.4 * 0.76e-3, W_BEADS, 250.0, 0.4)
    assert a_d == pytest.approx(0.76e-3, rel=5e-3)
    assert a_d_from_swollen(6.4 * 0.76e-3, 1.28e-4, 250.0, 0.4) > 1.05 * a_d  # it depends on the material


def _ulps(x, y):
    return abs(x - y) / math.ulp(x)


def test_round_trips_dimensionless_lab_dimensionless_to_one_ulp():
    """x -> SI is one multiplication by a scale and SI -> x one division by it: back within 1 ulp,
    over 17 decades and three materials.  Through lab strings ("... mm/h", "... kPa") the unit
    factor adds one rounding each way (1/3.6e6 is not a power of two): within 2 ulp."""
    rng = np.random.default_rng(11)
    s = Scales(a_d=A_D)
    worst = {}
    for w in (W_BEADS, 1.28e-4, 3.3e-3):
        for x in 10.0 ** rng.uniform(-8, 9, 400):
            x = float(x)
            pairs = {
                "rate": s.fd_star(s.rate_m_s(x, w), w),
                "stress": s.stress_star(s.stress_pa(x, w), w),
                "time": s.time_star(s.time_s(x, w), w),
                "length": s.length_star(s.length_m(x)),
                "rate mm/h": s.fd_star(f"{s.rate_m_s(x, w) * 3.6e6!r} mm/h", w),
                "stress kPa": s.stress_star(f"{s.stress_pa(x, w) / 1e3!r} kPa", w),
                "time h": s.time_star(f"{s.time_s(x, w) / 3600!r} h", w),
                "length mm": s.length_star(f"{s.length_m(x) * 1e3!r} mm"),
            }
            for k, back in pairs.items():
                worst[k] = max(worst.get(k, 0.0), _ulps(x, back))
    for k in ("rate", "stress", "time", "length"):
        assert worst[k] <= 1.0, (k, worst)
    for k in ("rate mm/h", "stress kPa", "time h", "length mm"):
        assert worst[k] <= 2.0, (k, worst)


def test_chemical_potential_round_trip_is_as_exact_as_rh_allows():
    """mu -> RH = exp(w mu) -> ln(RH)/w: RH is rounded to half an ulp, so mu comes back to
    ~ulp(1)/w absolutely (log and exp are not exact inverses); no worse.  (Below w mu ~ -700, RH
    underflows to 0: such air is not a lab condition, and mu cannot come back.)"""
    for w in (W_BEADS, 1e-3):
        for mu in (-1.0, -50.0, -5e3, -4.3e3, -1e5):
            assert w * mu > -700
            back = mu_from_rh(rh_from_mu(mu, w), w)
            assert abs(back - mu) <= 2 * math.ulp(1.0) / w, (w, mu, back)


@pytest.mark.parametrize(
    "value, kind, option, words",
    [
        ("3 s", "length", "--a-d", ["a time", "not a length"]),
        ("5s", "length", "--a-d", ["a time", "not a length"]),
        ("100 mm", "stress", "--fracture-stress", ["a length", "not a stress"]),
        ("0.284 mm", "speed", "--drying-rate", ["a length", "not a drying rate"]),
        ("1 m^2", "volume", "--omega-f", ["an area", "not a volume"]),
        ("0.76", "length", "--a-d", ["no unit", "bare number"]),
        ("100", "stress", "--fracture-stress", ["no unit"]),
        ("5 foo", "length", "--a-d", ["unknown unit", "foo"]),
        ("mm", "length", "--a-d", ["does not start with a number"]),
        ("1 +", "length", "--a-d", ["not a quantity"]),
        ("-1 mm", "length", "--a-d", ["finite and > 0"]),
        ("0 kPa", "stress", "--fracture-stress", ["finite and > 0"]),
        ("nan mm", "length", "--a-d", ["finite and > 0"]),
        ("1e400 mm", "length", "--a-d", ["finite and > 0"]),
        ("-300 degC", "temperature", "--temperature", ["finite and > 0"]),
        ("40 mm", "fraction", "--rh", ["a length"]),
    ],
)
def test_bad_quantity_is_a_one_line_error_naming_the_option(value, kind, option, words):
    with pytest.raises(UnitsError) as e:
        quantity(value, kind, option)
    msg = str(e.value)
    assert msg.startswith(option + ": ") and repr(value) in msg
    assert "\n" not in msg
    assert "; give " in msg  # what is allowed, after what is wrong
    for w in words:
        assert w in msg, (w, msg)


def test_good_quantities():
    assert quantity("0.76mm", "length", "x") == quantity("0.76 mm", "length", "x") == pytest.approx(7.6e-4, rel=1e-15)
    assert quantity(7.6e-4, "length", "x") == 7.6e-4  # a number is SI
    assert quantity("22 degC", "temperature", "x") == pytest.approx(295.15, rel=1e-15)
    assert quantity("100kPa", "stress", "x") == quantity("1e5 Pa", "stress", "x") == 1e5
    assert quantity("1 cP", "viscosity", "x") == pytest.approx(1e-3, rel=1e-15)
    assert quantity("8e-20 m^2", "area", "x") == pytest.approx(8e-20, rel=1e-15)
    assert relative_humidity("40 %", "x") == relative_humidity("40%", "x") == relative_humidity("0.4", "x") == 0.4
    with pytest.raises(UnitsError, match="above 100 %"):
        relative_humidity("40", "--rh")  # a bare 40 is not 40 %


def test_study_scales_table_in_si_or_with_units():
    """The [scales] table of studies/fracture_map.toml (SI floats) gives exactly its numbers; the
    same table written with units gives the same scales; unknown keys and unitless strings are
    refused naming the key."""
    doc = tomllib.loads((REPO / "studies" / "fracture_map.toml").read_text())["scales"]
    s = scales_from_mapping(doc)
    for k in ("a_d", "k0", "eta", "T", "Omega_f", "kB"):
        assert getattr(s, k) == doc[k]
    assert s.source == doc["source"]
    u = scales_from_mapping(
        {
            "a_d": "0.76 mm",
            "k0": "8.0e-20 m^2",
            "eta": "1 mPa s",
            "T": "295 K",
            "Omega_f": "2.99e-29 m^3",
            "kB": "1.38e-23 J/K",
        }
    )
    assert u.tau(1.28e-4) == pytest.approx(s.tau(1.28e-4), rel=1e-15)
    assert u.stress_scale(1.28e-4) == pytest.approx(s.stress_scale(1.28e-4), rel=1e-15)
    assert scales_from_mapping({"T": "300 K"}).T == 300.0 and scales_from_mapping({}).a_d is None
    with pytest.raises(UnitsError, match=r"^scales\.a_x: unknown scale"):
        scales_from_mapping({"a_x": 1.0})
    with pytest.raises(UnitsError, match=r"^scales\.a_d: '0\.76e-3' has no unit"):
        scales_from_mapping({"a_d": "0.76e-3"})
    with pytest.raises(UnitsError, match=r"^scales\.T: .*not a temperature"):
        Scales(T="295 m")
    with pytest.raises(UnitsError, match="needs the dry radius"):
        Scales().tau(1e-4)


def test_dimensional_twins_of_a_scene():
    """Every observable with a twin kind in sweep.meta gets SI and lab twins equal to value x scale;
    None stays None; without a dry radius only the stress twins exist."""
    scales = Scales(a_d=A_D)
    scene = Scene(fd_star=1e3, omega_ratio=W_BEADS, cells=24, rtol=1e-2, times=(1e-3, 2e-3))
    r = run_scene(scene)
    t = dimensional_twins(r, scales, scene)
    tau, ss = scales.tau(W_BEADS), scales.stress_scale(W_BEADS)
    assert t["fd_star"] == 1e3 and t["tau_s"] == tau and t["stress_scale_pa"] == ss
    assert t["max_s_theta_pa"] == r["max_s_theta"] * ss
    assert t["max_s_theta_kpa"] == pytest.approx(r["max_s_theta"] * ss / 1e3, rel=1e-15)
    assert t["t_crossover_s"] == r["t_crossover"] * tau
    assert t["t_crossover_h"] == pytest.approx(r["t_crossover"] * tau / 3600, rel=1e-15)
    assert t["a_eq_mm"] == pytest.approx(r["a_eq"] * 0.76, rel=1e-15)
    assert t["a_at_m"] == [a * 0.76e-3 for a in r["a_at"]]
    assert t["fd_star_mm_h"] == pytest.approx(1e3 * 0.76 / tau * 3600, rel=1e-14)
    assert t["fd_max_mm_h"] == pytest.approx(r["fd_max"] * 0.76 / tau * 3600, rel=1e-14)
    assert t["rh0"] == 1.0 and t["rh"] == pytest.approx(math.exp(-5e3 * W_BEADS), rel=1e-15)
    free = Scene(omega_ratio=W_BEADS, cells=24, rtol=1e-2)
    tf = dimensional_twins(run_scene(free), scales, free)
    assert tf["t_crossover"] is None and tf["t_crossover_s"] is None and tf["t_crossover_h"] is None
    bare = dimensional_twins(r, Scales(), scene)
    assert "max_s_theta_pa" in bare and "tau_s" not in bare and "t_crossover_s" not in bare
