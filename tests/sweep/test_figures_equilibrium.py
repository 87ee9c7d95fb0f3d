"""The dry-size appendix and the small swelling/drying pair, on the model's numbers (issue #12).

Specified (the paper's statements, app:drysize and app:smallswelling):
- the equilibrium size in air is effectively independent of Omega_f/Omega_p, because for
  mu* below about -1e2 the mechanical contributions (p, sigma') are negligible next to the
  chemical ones (mu*, Pi); the Omega_f/Omega_p -> 0 limit (sweep.paper_figures.fh_limit_a) is the
  limit of the full equilibrium (kernels.laws.a_eq), approached at first order;
- a_eq = 1.067 at mu* = -5e3 and 1.078 at mu* = -4.3e3;
- small changes of size swell and dry as mirror images; large ones do not.
The equilibrium map is algebra (no time integration, ~0.1 s); the four scenes of the pairs run at
rtol 1e-2 (measured: their progress differences and t50 agree with rtol 1e-3's to 3e-6 and 1e-3).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from kernels.laws import a_eq, mixing_bracket
from sweep.paper_figures import (
    DRY_RH,
    LARGE_PAIR,
    MU_NEGLIGIBLE,
    S_ELASTIC_MAX,
    SMALL_PAIR,
    diffusivity_change,
    drysize_map,
    equilibrium_contributions,
    equilibrium_material,
    fh_limit_a,
    pair_progress,
)
from sweep.units import mu_from_rh

M = equilibrium_material()
# mu* = -1e2: the leading-order bound S_ELASTIC_MAX/(3 |mu*|) on |a_air/a_air(0) - 1| (see
# sweep.paper_figures.drysize_leading) is 1.283e-3 there
BOUND_AT_MINUS_100 = S_ELASTIC_MAX / (3.0 * abs(MU_NEGLIGIBLE))


@pytest.fixture(scope="module")
def dmap():
    return drysize_map()


def test_limit_solver_solves_the_flory_huggins_condition():
    """fh_limit_a(RH) has B = 1/J + ln(1 - 1/J) - 1/(alpha J) + chi/J^2 = ln RH (J = a^3) to the
    round-off of a and of the sum, 4 eps (a |dB/da| + the sum of the terms' magnitudes) with
    dB/da = 3 (1/(J - 1) + 1/alpha - 2 chi/J) (near dry, J - 1 = 2.5e-4 at RH 1e-3, that is 3e-12),
    for every RH of the figure and at the extremes 1e-3 and 0.9999; a_air(0) rises with RH; RH
    outside (0, 1) (no finite size in air) is refused."""
    eps = np.finfo(float).eps
    rhs = (1e-3, *DRY_RH, 0.9999)
    a = [fh_limit_a(rh, M.alpha, M.chi) for rh in rhs]
    for rh, ai in zip(rhs, a):
        J = ai**3
        x = 1.0 / J
        dB_da = 3.0 * (1.0 / (J - 1.0) + 1.0 / M.alpha - 2.0 * M.chi / J)
        terms = x + abs(math.log1p(-x)) + x / M.alpha + M.chi * x * x + abs(math.log(rh))
        tol = 4 * eps * (ai * abs(dB_da) + terms)
        res = mixing_bracket(x, math.log1p(-x), x / M.alpha, M.chi) - math.log(rh)
        assert abs(res) <= tol, (rh, res, tol)
    assert all(np.diff(a) > 0), a
    for bad in (0.0, 1.0, 1.2):
        with pytest.raises(ValueError):
            fh_limit_a(bad, M.alpha, M.chi)


def test_full_equilibrium_converges_to_the_limit_at_first_order_in_omega():
    """a_eq(ln(RH)/w, w) -> fh_limit_a(RH) as w -> 0 (the elastic term of eq. 29 times w is first
    order in w): on w = 1e-2, 1e-3, 1e-4, 1e-5 the observed order log10(err(w)/err(w/10)) is 1
    within 0.1 on every decade, the deviation falls with w (a second-order term; measured at RH
    0.99: 0.082, 0.0094, 0.00096) and is below 0.01 on the last decade.  An elastic term of
    another order, or a limit solver solving another equation (a constant error), fails."""
    ws = np.array([1e-2, 1e-3, 1e-4, 1e-5])
    for rh in (0.5, 0.9, 0.99):
        lim = fh_limit_a(rh, M.alpha, M.chi)
        err = np.array([abs(a_eq(mu_from_rh(rh, w), w, M.alpha, M.chi) / lim - 1.0) for w in ws])
        order = np.log10(err[:-1] / err[1:])
        dev = np.abs(order - 1.0)
        assert np.all(dev < 0.1) and np.all(np.diff(dev) < 0) and dev[-1] < 0.01, (rh, order)


def test_paper_anchors_a_eq_1067_and_1078():
    """a_eq = 1.067 for mu* = -5e3 (the paper's drying end point, 'a_eq = 1.07') and 1.078 for
    mu* = -4.3e3 (the small pair), to the paper's three decimals."""
    assert round(a_eq(-5e3, M.omega_ratio, M.alpha, M.chi), 3) == 1.067
    assert round(a_eq(-4.3e3, M.omega_ratio, M.alpha, M.chi), 3) == 1.078


def test_air_size_is_independent_of_omega_below_mu_minus_100(dmap):
    """On the figure's grid (7 RH x 41 w in 1e-6..1e-2): the relative difference
    e = a_air(w)/a_air(0) - 1 is negative (elasticity pulls the network in), no larger than the
    leading-order term -s/(3 J K) and within 20 % of it (measured 0.81..1.00), and that term obeys
    the bound S_ELASTIC_MAX/(3 |mu*|).  So where mu* < -1e2, |e| < 1.283e-3 (measured max 5.2e-4),
    and |e| falls with |mu*| at each RH (first order in w = ln(RH)/mu*)."""
    e, lead, mu = dmap["err"], dmap["lead"], dmap["mu"]
    assert np.all(e < 0)
    assert np.all(np.abs(e) <= np.abs(lead))
    assert np.all(e / lead > 0.8), (e / lead).min()
    assert np.all(np.abs(lead) <= S_ELASTIC_MAX / (3.0 * np.abs(mu)))
    below = mu < MU_NEGLIGIBLE
    assert below.sum() > 0.8 * below.size  # most of the grid; the rest is the comparison below
    assert np.abs(e[below]).max() < BOUND_AT_MINUS_100
    for i in range(len(dmap["rh"])):
        order = np.argsort(np.abs(mu[i]))
        assert np.all(np.diff(np.abs(e[i][order])) < 0), dmap["rh"][i]


def test_air_size_does_depend_on_omega_above_mu_minus_100(dmap):
    """The test above distinguishes: where mu* > -1e2 the difference is not negligible.  Its
    largest value exceeds 1 % (measured 4.2 % at RH 0.99, w 1e-2, mu* = -1.0) and every point with
    mu* > -10 (13 of them) exceeds the mu* = -1e2 bound 1.283e-3 (measured min 4.5e-3, RH 0.95,
    mu* = -8.1)."""
    e, mu = np.abs(dmap["err"]), dmap["mu"]
    above = mu > MU_NEGLIGIBLE
    assert e[above].max() > 1e-2, e[above].max()
    wet = mu > -10.0
    assert wet.sum() >= 3
    assert e[wet].min() > BOUND_AT_MINUS_100, e[wet].min()


def test_mechanical_contributions_are_negligible_below_mu_minus_100():
    """Top panel at w = 1.28e-4: p = sigma' (sigma_r = 0 at equilibrium) and Pi = sigma' - mu*; for
    mu* < -1e2, sigma'/|mu*| < S_ELASTIC_MAX/1e2 = 0.385 % (measured 0.381 % at -1e2), while near
    mu* = -0.1 the mechanical term is comparable to the chemical one (sigma' > |mu*| for
    mu* > -0.2, measured)."""
    top = equilibrium_contributions()
    s, mu = top["s"], top["mu"]
    np.testing.assert_allclose(top["Pi"], s - mu, rtol=1e-9)
    below = mu < MU_NEGLIGIBLE
    assert np.all(s[below] / -mu[below] < S_ELASTIC_MAX / 1e2)
    assert s[mu > -0.15].min() > -mu[mu > -0.15].max()


@pytest.fixture(scope="module")
def pairs():
    return {"small": pair_progress(SMALL_PAIR, rtol=1e-2), "large": pair_progress(LARGE_PAIR, rtol=1e-2)}


def test_small_swelling_and_drying_are_mirror_images(pairs):
    """Small pair mu* -5e3 <-> -4.3e3 (a 1.067 <-> 1.078): the normalised progress
    (a - a_0)/(a_eq - a_0) of swelling and of drying differ by at most 0.02 at any of the 97
    common times 1e-12..1 (measured 0.0077 at t = 1.8e-5; the ladder error of the progress is
    <= 0.0016), and t50_swell/t50_dry = 1 within |dD|/D = 0.039, the relative change of the
    effective diffusivity across the pair (measured 1.029): with a constant D the two progress
    curves are identical (one linear diffusion problem), and the asymmetry is of the order of the
    nonlinearity."""
    p = pairs["small"]
    assert p["swell"]["status_code"] == 0 and p["dry"]["status_code"] == 0
    assert p["max_diff"] < 0.02, p["max_diff"]
    dD = diffusivity_change(SMALL_PAIR)
    assert dD < 0.05, dD  # the pair is small: D changes by 3.9 %
    assert abs(p["t50_ratio"] - 1.0) < dD, (p["t50_ratio"], dD)


def test_large_swelling_and_drying_are_not(pairs):
    """Large pair mu* -5e3 <-> 0 (a 1.067 <-> 5.994): swelling is more than 100 times slower than
    drying at half progress (measured t50 2.1e-3 against 8.9e-6, ratio 238) and the progress
    curves differ by more than 0.5 (measured 0.82)."""
    p = pairs["large"]
    assert p["swell"]["status_code"] == 0 and p["dry"]["status_code"] == 0
    assert p["t50_ratio"] > 100.0, p["t50_ratio"]
    assert p["max_diff"] > 0.5, p["max_diff"]
