"""Space-time fields of one scene (issue #12): run_scene(scene, fields_at=TIMES) -> xarray.Dataset.

Specified: the fields agree with the scene's scalars (the peak of s_theta, a(t), the solid
volume, the final equilibrium); the times are exactly the requested ones, by dense output that
leaves the run itself unchanged; the paper's qualitative statements on free swelling (Sec. IV.A),
free drying (Sec. V.A) and evaporation-limited drying (the crossover, Sec. V.C) hold on the fields.
Small scenes at rtol 1e-2 (grid ladders of 24-96 cells): nothing here depends on accuracy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from kernels.laws import a_eq
from sweep import meta
from sweep.analysis.fields import FieldsError, log_times
from sweep.scene import Scene, run_scene

SWELL = Scene(mu0=-5e3, mu=0.0, rtol=1e-2)
DRY = Scene(mu0=0.0, mu=-5e3, rtol=1e-2)
LIMITED = Scene(mu0=0.0, mu=-5e3, fd_star=1e4, rtol=1e-2)
SWELL_TIMES = list(log_times(1e-6, 1e-1, 6)) + [1e4]


@pytest.fixture(scope="module")
def swell():
    return run_scene(SWELL, fields_at=SWELL_TIMES)


@pytest.fixture(scope="module")
def dry():
    return run_scene(DRY, fields_at=log_times(1e-9, 1e-3, 7))


def test_times_are_exactly_the_requested_ones_and_the_run_is_the_run_without_fields(swell):
    """The time coordinate is the requested times (sorted, once each); asking for fields does not
    change the run: the scalars equal those of run_scene without fields, bit for bit."""
    assert swell.time.values.tolist() == sorted(set(float(t) for t in SWELL_TIMES))
    plain = run_scene(SWELL)
    for k in ("max_s_theta", "t_max_s_theta", "t99", "a_final", "t_final"):
        assert swell.attrs[k] == plain[k], k


def test_dense_output_at_an_accepted_step_is_that_step(swell):
    """Requested at accepted step times of the finest grid, the fields are those states: the
    surface radius equals the trace's a to round-off (the Hermite interpolant ends on the step)."""
    steps = swell.t_step.values[[5, 20, 40]]
    ds = run_scene(SWELL, fields_at=steps)
    a = swell.a.sel(t_step=steps).values
    np.testing.assert_allclose(ds.r.isel(R=-1).values, a, rtol=1e-14, atol=0)


def test_surface_radius_is_a_at_within_its_error(swell):
    """r(time, R = 1) = a(t), the ladder's a_at, within a_at_err."""
    r_s = swell.r.sel(R=1.0).values
    assert np.all(np.abs(r_s - swell.a_at.values) <= swell.a_at_err.values)


def test_solid_volume_of_the_field_is_the_dry_volume(swell, dry):
    """sum over cells of (1 - phi_f) d(r**3)/3 = 1/3 (the dry sphere) to round-off, every time.

    The round-off of this sum as computed here: r_face = cbrt(3 v) (v the faces' cumulative
    volumes), so each r**3/3 carries up to ~3 ulp of v_i, and a cell's share divides it by J_i;
    1 - phi_f = 1/J to eps relative.  Bound per time: eps * sum_i [d_i + 3 (v_i + v_{i-1})/J_i]
    (d_i = d(r**3)/3 of cell i), measured 1e-13..3.4e-12 of 1/3 here, the error 2e-16..1.4e-13:
    the thin dried cells near the surface of free drying (J ~ 1.07 under v ~ 72) dominate both.
    A wrong J or r_face (e.g. a snapshot of the wrong state) is off by far more."""
    eps = np.finfo(float).eps
    for ds in (swell, dry):
        v = ds.r_face.values**3 / 3.0
        d = np.diff(v, axis=1)
        J = ds.J.isel(R=slice(0, -1)).values
        solid = ((1.0 - ds.phi_f.isel(R=slice(0, -1)).values) * d).sum(1)
        bound = eps * (d + 3.0 * (v[:, 1:] + v[:, :-1]) / J).sum(1)
        assert np.all(bound < 1e-11), bound  # the bound itself is round-off sized
        assert np.all(np.abs(solid - 1.0 / 3.0) <= bound), (solid - 1.0 / 3.0, bound)


def test_late_fields_are_the_uniform_equilibrium(swell):
    """At t -> infinity: J = a_eq**3 everywhere (within the settling tolerance 1e-5 |J0 - J_eq|),
    s_r = s_theta = (a_eq**2 - 1)/a_eq**3, sigma_r = sigma_theta = 0 and mu_f = mu*."""
    late = swell.sel(time=1e4)
    ae = a_eq(SWELL.mu, SWELL.omega_ratio, SWELL.alpha, SWELL.chi)
    a0 = swell.attrs["a0"]
    Jeq = ae**3
    dJ = 1e-5 * abs(a0**3 - Jeq)
    assert np.all(np.abs(late.J.values - Jeq) <= dJ)
    s_eq = (ae**2 - 1.0) / Jeq
    for name in ("s_r", "s_theta"):
        np.testing.assert_allclose(late[name].values, s_eq, rtol=1e-4)
    for name in ("sigma_r", "sigma_theta"):
        assert np.all(np.abs(late[name].values) <= 1e-4 * s_eq)
    assert np.all(np.abs(late.mu_f.values - SWELL.mu) <= 1e-6 * abs(SWELL.mu0 - SWELL.mu))


def test_free_swelling_as_the_paper_says(swell):
    """Sec. IV.A: u_s > 0 (t > 0, R > 0), both effective stresses tensile everywhere, the total
    azimuthal stress compressive in the outer region while swelling goes on (t <= t90; by t = 0.1
    the gel is at equilibrium to 1e-6, where every total stress is ~0)."""
    during = swell.sel(time=slice(1e-7, 1e-1))
    assert np.all(during.u_s.values > 0.0)
    assert np.all(during.s_r.values > 0.0) and np.all(during.s_theta.values > 0.0)
    during = during.sel(time=slice(None, swell.attrs["t90"]))
    assert during.time.size >= 4
    assert np.all(during.sigma_theta.sel(R=1.0).values < 0.0)
    # and the outer region, not only the surface: the outer tenth of the current radius (measured:
    # compressive from r/a = 0.89, 0.83, 0.78, 0.72 at t = 1e-6..1e-3)
    outer = during.sigma_theta.where(during.r > 0.9 * during.r.isel(R=-1))
    assert np.all(outer.max("R").values < 0.0)


def test_free_drying_front_moves_in_ahead_of_a_quiescent_core_at_rising_pressure(dry):
    """Sec. V.A: a drying front moves inward (the core-shell interface a_core falls); ahead of it
    the core keeps its initial J (and so its effective stresses) while the pressure rises,
    uniformly across the core and monotonically in time."""
    before = dry.sel(time=slice(1e-9, 1e-6))  # the front is still outside R = 0.5 (it reaches R ~ 0.55 at 1e-5)
    core = before.where(before.R < 0.5, drop=True)
    J0 = dry.attrs["a0"] ** 3
    np.testing.assert_allclose(core.J.values, J0, rtol=1e-9)
    p = core.p.values
    np.testing.assert_allclose(p, np.broadcast_to(p[:, :1], p.shape), rtol=1e-9)  # uniform across the core
    p0 = dry.p.sel(time=0.0).values[0]
    assert np.all(np.diff(np.concatenate(([p0], p[:, 0]))) > 0.0)
    front = dry.a_core.sel(time=slice(1e-9, 1e-4)).values
    assert np.all(np.diff(front) < 0.0)


def test_peak_of_the_field_is_max_s_theta():
    """max over R of s_theta at t_max_s_theta equals max_s_theta within max_s_theta_err plus the
    field's own error estimate there (evaporation-limited drying, F_d* = 1e4: an interior-time peak)."""
    plain = run_scene(LIMITED)
    ds = run_scene(LIMITED, fields_at=[plain["t_max_s_theta"]])
    st = ds.s_theta.isel(time=0)
    i = int(np.argmax(st.values))
    err = ds.attrs["max_s_theta_err"] + float(ds.s_theta_err.isel(time=0).values[i])
    assert abs(float(st.values[i]) - plain["max_s_theta"]) <= err


def test_crossover_is_when_the_surface_porosity_reaches_equilibrium():
    """Sec. V.C: t_crossover agrees (within 2 %) with the first accepted step at which the surface
    porosity phi_s comes within 1 % of its total change of the equilibrium porosity."""
    ds = run_scene(LIMITED, fields_at=[0.0])
    phi0 = 1.0 - 1.0 / ds.attrs["a0"] ** 3
    phi_eq = 1.0 - 1.0 / ds.attrs["a_eq"] ** 3
    near = ds.phi_s.values - phi_eq <= 0.01 * (phi0 - phi_eq)
    t_near = float(ds.t_step.values[np.argmax(near)])
    assert near.any()
    assert abs(t_near - ds.attrs["t_crossover"]) <= 0.02 * ds.attrs["t_crossover"]


def test_every_field_variable_has_declared_units_and_names(swell):
    """Units, long_name (no units in it) from sweep.meta, twins from Scales in their units."""
    for name in list(swell.data_vars) + list(swell.coords):
        assert "long_name" in swell[name].attrs, name
        assert swell[name].attrs["units"] == meta.attrs_of(name)["units"], name


def test_dimensional_twins_with_scales():
    """With Scales (a_d given): stress fields in Pa = value * kB T/Omega_p, lengths in m, times in s."""
    from sweep.analysis.fields import scene_fields
    from sweep.units import Scales

    sc = Scales(a_d=0.76e-3)
    ds = scene_fields(SWELL, [0.0, 1e-3], scales=sc)
    k = sc.stress_scale(SWELL.omega_ratio)
    np.testing.assert_allclose(ds.s_theta_pa.values, ds.s_theta.values * k, rtol=1e-15)
    np.testing.assert_allclose(ds.r_m.values, ds.r.values * 0.76e-3, rtol=1e-15)
    np.testing.assert_allclose(ds.time_s.values, ds.time.values * sc.tau(SWELL.omega_ratio), rtol=1e-15)
    assert ds.s_theta_pa.attrs["units"] == "Pa" and ds.r_m.attrs["units"] == "m"


@pytest.mark.parametrize(
    "times, words",
    [([], "no field times"), ([-1.0], "not finite and >= 0"), ([math.nan], "not finite"), (["x"], "must be numbers")],
)
def test_bad_times_are_refused_before_any_work(times, words):
    with pytest.raises(FieldsError, match=words):
        run_scene(SWELL, fields_at=times)


def test_fields_of_all_times_at_once_are_the_fields_of_each_state():
    """solver.fields.level_fields (every snapshot through kernels.observe.snapshot_rows, then the
    fields of all times in array operations) equals state_fields state by state, bit for bit, for
    the t = 0 state (its surface sees mu0) and the later ones (mu*, evaporation-limited here);
    and the coarse/fine error is |fine - coarse interpolated| r/(r^2 - 1) with np.interp's
    interpolation, point for point."""
    from solver.fields import FIELD_NAMES, ladder_fields, level_fields, state_fields
    from solver.policy import DEFAULT_POLICY
    from solver.resolution import run
    from sweep.analysis.fields import _field_runs

    times = np.array([0.0, 1e-5, 1e-4, 1e-3])
    sc = LIMITED.replace(times=tuple(times))
    out = run(sc, 0, DEFAULT_POLICY, fields_at=times)
    fine, coarse = _field_runs(out)
    f = level_fields(fine, sc)
    assert f["capped"].tolist()[:2] == [0.0, 1.0]  # t = 0 free (mu0), then limited by F_d*
    for k, t in enumerate(times):
        one = state_fields(fine["snap_v"][k], fine["R_f"], sc, initial=t <= 0.0)
        for name in FIELD_NAMES + ("r_face",):
            assert np.array_equal(f[name][k], one[name]), (name, t)
        assert f["F_d"][k] == one["F_d"] and f["capped"][k] == one["capped"]
    lf = ladder_fields(fine, coarse, sc)
    c = level_fields(coarse, sc)
    q = fine["cells"] / coarse["cells"]
    for name in ("phi_f", "s_theta", "mu_f"):
        for k in range(times.size):
            want = q / (q * q - 1.0) * np.abs(f[name][k] - np.interp(f["R"], c["R"], c[name][k]))
            np.testing.assert_allclose(lf[name + "_err"][k], want, rtol=1e-12, atol=1e-14 * np.abs(f[name][k]).max())


def test_isolines_are_the_outermost_crossing_of_each_level():
    """sweep.analysis.fields.isolines against the definition, row by row: the last sign change of
    phi - level between neighbouring points (a flat run at the level is no crossing), r linear
    between them; NaN where no crossing (or the row is NaN)."""
    from sweep.analysis.fields import isolines

    rng = np.random.default_rng(7)
    phi = rng.uniform(0.0, 1.0, (40, 15))
    phi[3] = np.nan
    phi[5, 4:9] = 0.5
    phi[6] = np.linspace(0.6, 0.9, 15)  # crosses none of 0.2..0.5
    r = np.cumsum(rng.uniform(0.1, 1.0, (40, 15)), axis=1)
    levels = (0.2, 0.5, 0.55)
    got = isolines(None, r, phi, levels)
    for k in range(phi.shape[0]):
        for j, lev in enumerate(levels):
            d = phi[k] - lev
            idx = [i for i in range(14) if np.sign(d[i]) * np.sign(d[i + 1]) <= 0 and d[i] != d[i + 1]]
            if not idx:
                assert math.isnan(got[k, j]), (k, lev)
                continue
            i = idx[-1]
            want = r[k, i] + d[i] / (d[i] - d[i + 1]) * (r[k, i + 1] - r[k, i])
            assert got[k, j] == pytest.approx(want, rel=1e-14), (k, lev)


def test_dense_output_keeps_every_cell_inside_the_model_over_long_steps():
    """Free swelling on one grid of 384 cells, fields at 60 times to 1e-2: the late steps are long
    (90 accepted steps in all) and the faces' volumes, interpolated one by one, crossed (a cell
    of volume -0.14 at t = 3e-3: 'a snapshot state is outside the model's domain').  Interpolating
    each cell's volume with a monotone cubic keeps it between its values at the step's ends, so
    J > 1 everywhere: J no lower than the run's own min_J over its accepted steps (the core dips
    6e-7 below J_0 = a_0**3 while the shell swells) and no higher than J_eq = a_eq**3."""
    ds = run_scene(Scene(mu0=-5e3, mu=0.0, cells=384), fields_at=log_times(1e-7, 1e-2, 60))
    J = ds.J.values
    assert np.all(np.isfinite(J)) and J.min() > 1.0
    assert J.min() >= ds.attrs["min_J"] * (1.0 - 1e-12)
    assert J.max() <= ds.attrs["a_eq"] ** 3
