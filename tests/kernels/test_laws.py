"""Constitutive laws and equilibria (eq:PiMix_nondim, eq:sigprime, eq:permeability, eq. 29)."""

import math

import numpy as np
import pytest

from kernels import laws

W, ALPHA, CHI = 1.28e-4, 250.0, 0.4


def pi_numpy(J, w=W, alpha=ALPHA, chi=CHI):
    """Slow, obviously-correct twin of laws.osmotic_pressure."""
    J = np.asarray(J, dtype=float)
    return -(1 / w) * (1 / J + np.log(1 - 1 / J) - 1 / (alpha * J) + chi / J**2)


@pytest.mark.parametrize("J", [1.0 + 1e-9, 1.07, 1.2154, 2.0, 30.0, 215.4, 1e4])
def test_osmotic_pressure_matches_numpy_twin(J):
    assert laws.osmotic_pressure(J, W, ALPHA, CHI) == pytest.approx(float(pi_numpy(J)), rel=1e-12)


@pytest.mark.parametrize("J", [1.001, 1.2, 5.0, 216.0])
def test_osmotic_stiffness_is_minus_dPi_dJ(J):
    h = 1e-6 * J
    fd = -(pi_numpy(J + h) - pi_numpy(J - h)) / (2 * h)
    assert laws.osmotic_stiffness(J, W, ALPHA, CHI) == pytest.approx(float(fd), rel=1e-6)


def test_effective_stresses_vanish_in_the_dry_state_and_match_definition():
    assert laws.s_r(1.0, 1.0) == 0.0 and laws.s_t(1.0, 1.0) == 0.0
    assert laws.s_t(2.0, 3.0) == pytest.approx((4 - 1) / 3)


def test_permeability_both_forms_agree():
    for J in (1.01, 1.5, 200.0):
        phi = 1 - 1 / J
        assert laws.permeability_J(J, 1.5) == pytest.approx(phi / (1 - phi) ** 1.5, rel=1e-12)
        assert laws.permeability(phi, 1.85) == pytest.approx(laws.permeability_J(J, 1.85), rel=1e-12)


@pytest.mark.parametrize("mu, expected", [(0.0, 5.99444), (-4.3e3, 1.078054), (-5e3, 1.067191)])
def test_equilibrium_radius_anchor_numbers(mu, expected):
    a = laws.a_eq(mu, W, ALPHA, CHI)
    assert a == pytest.approx(expected, abs=5e-6 if expected > 2 else 5e-7)
    assert abs(laws.equilibrium_residual(a, mu, W, ALPHA, CHI)) < 1e-9


def test_surface_state_of_free_drying_gives_the_t0_stress():
    a0 = laws.a_eq(0.0, W, ALPHA, CHI)
    Js = laws.surface_J(a0, -5e3, W, ALPHA, CHI, 2.0)
    assert Js == pytest.approx(1.215463, abs=2e-6)
    assert (a0**2 - 1) / Js == pytest.approx(28.7407, abs=1e-4)
    # the same root from any starting guess (the residual is monotone)
    for guess in (1.0000001, 1.5, 50.0, 1e5):
        assert laws.surface_J(a0, -5e3, W, ALPHA, CHI, guess) == pytest.approx(Js, rel=1e-13)


def test_surface_state_at_equilibrium_is_the_uniform_state():
    for mu in (0.0, -5e3, -2e4):
        a = laws.a_eq(mu, W, ALPHA, CHI)
        # the swollen state is soft (d residual/dJ ~ 1e-3 at J = 216), so round-off of ~1e-16 in
        # the residual's O(30) terms moves the root by ~1e-12 relative
        assert laws.surface_J(a, mu, W, ALPHA, CHI, 2.0) == pytest.approx(a**3, rel=1e-10)


def test_relative_humidity_round_trip():
    mu = laws.mu_from_rh(0.6, W)
    assert mu == pytest.approx(math.log(0.6) / W)
    assert laws.rh_from_mu(mu, W) == pytest.approx(0.6)


def test_unique_equilibrium_count():
    assert laws.count_equilibria(-5e3, W, ALPHA, CHI) == 1
    assert laws.count_equilibria(0.0, W, ALPHA, CHI) == 1
