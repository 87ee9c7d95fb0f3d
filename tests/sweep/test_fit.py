"""Fitting the model to measured a(t) (sweep.analysis.fit, issue #13): recovery of known parameters from
synthetic data made by the engine (on a finer grid and tolerance than the fit's, with its own
mapping to lab units written out here, not fit.py's), standard errors that match the scatter,
identifiability warnings, and one-line errors naming file, line and column for bad data."""

import math

import numpy as np
import pytest

from kernels.laws import a_eq
from sweep.analysis import fit as fit_mod
from sweep.analysis.fit import (
    CurveError,
    Experiment,
    FitInputError,
    fit,
    load_experiment,
    noise_estimate,
    omega_ratio_from_size,
    read_curve,
)
from sweep.scene import Scene, run_scene
from sweep.units import Scales, mu_from_rh

A_D = 0.80e-3  # m
W = 1.10e-4  # omega_ratio, near the paper's beads (1.09e-4)
K0 = 8.0e-20  # m^2, the paper's
RATE = 0.28e-3 / 3600  # m/s, the paper's bead drying rates are 0.23-0.28 mm/h
SWELL = {"rh0": 0.6, "rh": 1.0}
DRY = {"rh0": 1.0, "rh": 0.4}


def engine_curve(kind, n=40, *, w=W, k0=K0, a_d=A_D, rate=RATE, t_shift=0.0, t_end=None):
    """(t [s], a [m]) from the engine at known parameters, written out independently of sweep.analysis.fit:
    tau = Scales.tau, F_d* = rate/(a_d/tau), mu* = ln(RH)/w; 768 cells (swelling) at rtol 1e-7, finer
    than any grid the fit picks.  t_shift: the ambient changed t_shift before the data clock's zero."""
    sc = Scales(a_d=a_d, k0=k0)
    tau = sc.tau(w)
    if kind == "swelling":
        scene = Scene(mu0=mu_from_rh(0.6, w), mu=0.0, omega_ratio=w)
    else:
        scene = Scene(mu0=0.0, mu=mu_from_rh(0.4, w), fd_star=rate / sc.rate_scale(w), omega_ratio=w)
    r = run_scene(scene.replace(cells=48, rtol=1e-4))
    if t_end is None:
        t_end = (1.2 * r["t99"] if kind == "swelling" else 1.3 * r["t_final"]) * tau
    t = np.linspace(0.0, t_end, n)
    fine = run_scene(
        scene.replace(cells=768 if kind == "swelling" else 384, rtol=1e-7, times=tuple((t + t_shift) / tau))
    )
    assert fine["status"] == "ok"
    return t, a_d * np.array(fine["a_at"])


def noisy(a, seed, rel=0.005):
    return a * (1.0 + rel * np.random.default_rng(seed).standard_normal(a.size))


def write_csv(path, t, a, sigma=None, header="time [min], radius [mm]", ft=60.0, fl=1e-3):
    rows = [header] + [
        f"{float(ti) / ft!r}, {float(ai) / fl!r}" + ("" if sigma is None else f", {float(si) / fl!r}")
        for ti, ai, si in zip(t, a, sigma if sigma is not None else a)
    ]
    path.write_text("\n".join(rows) + "\n")
    return path


@pytest.fixture(scope="module")
def swelling():
    return engine_curve("swelling")


@pytest.fixture(scope="module")
def drying():
    return engine_curve("drying")


def curve(t, a, sigma=None, path="synthetic.csv"):
    return fit_mod.Curve(
        path=path,
        t=np.asarray(t, float),
        a=np.asarray(a, float),
        sigma=None if sigma is None else np.asarray(sigma, float),
    )


def within_three(res, truth):
    for name, true in truth.items():
        se = res.stderr[name]
        assert se is not None and 0 < se < 0.05 * true, (name, se)  # an error bar that means something
        assert abs(res.values[name] - true) < 3 * se, (name, res.values[name], true, se)


def test_swelling_recovers_omega_ratio_and_k0_within_three_standard_errors(swelling):
    """Swelling from RH 60 % into water, 40 points, 0.5 % Gaussian noise (seed 1): omega_ratio and k0
    within 3 standard errors of the truth, from a start (the paper's procedure) that is not the truth."""
    t, a = swelling
    res = fit([Experiment(curve(t, noisy(a, 1)))], "omega_ratio,k0", {"a_d": A_D}, conditions=SWELL)
    assert res.status == "ok" and res.warnings == []
    within_three(res, {"omega_ratio": W, "k0": K0})
    assert res.start["k0"] != res.values["k0"] and res.start["omega_ratio"] != res.values["omega_ratio"]
    assert res.stderr_from == "residual variance" and res.chi2 is None
    # residual RMS ~ the noise (0.5 % of radii 0.87..5.1 mm)
    assert 0.5 * 0.005 * np.sqrt(np.mean(a**2)) < res.rms < 1.5 * 0.005 * np.sqrt(np.mean(a**2))
    c = res.correlation
    assert c["k0"]["omega_ratio"] == c["omega_ratio"]["k0"] and abs(c["k0"]["omega_ratio"]) < 0.99
    assert res.solves > 0 and res.wall_s > 0


def test_drying_recovers_rate_and_omega_ratio_within_three_standard_errors_with_sigma(drying):
    """Evaporation-limited drying from water into RH 40 % at 0.28 mm/h, 40 points with a sigma column
    (0.5 %, the noise drawn): drying rate and omega_ratio within 3 standard errors; with sigma the
    errors come from it (chi^2, not rescaled) and chi^2/dof is near 1."""
    t, a = drying
    sig = 0.005 * a
    res = fit([Experiment(curve(t, noisy(a, 2), sig))], "omega_ratio,drying_rate", {"a_d": A_D}, conditions=DRY)
    assert res.status == "ok" and res.warnings == []
    within_three(res, {"omega_ratio": W, "drying_rate": RATE})
    assert res.stderr_from.startswith("sigma") and 0.5 < res.chi2 / res.dof < 1.6
    assert res.units == {"omega_ratio": "1", "drying_rate": "m/s"}
    assert res.experiments[0]["fd_star_fit"] == pytest.approx(50.8, rel=0.03)  # the paper's first bead: 50.8


def test_standard_errors_scale_with_the_noise(swelling):
    """Twice the noise, twice the standard errors (within 25 %): they come from the residuals."""
    t, a = swelling
    se = [
        fit([Experiment(curve(t, noisy(a, 5, rel)))], "omega_ratio,k0", {"a_d": A_D}, conditions=SWELL).stderr
        for rel in (0.005, 0.01)
    ]
    for name in ("omega_ratio", "k0"):
        assert se[1][name] / se[0][name] == pytest.approx(2.0, rel=0.25)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["swelling", "drying"])
def test_standard_errors_match_the_scatter_over_20_noise_seeds(kind, swelling, drying):
    """Over 20 noise seeds the mean standard error is within a factor 2 of the standard deviation of
    the fitted values, and at most one seed in 20 lands beyond 3 standard errors."""
    t, a = swelling if kind == "swelling" else drying
    free, truth, cond = (
        ("omega_ratio,k0", {"omega_ratio": W, "k0": K0}, SWELL)
        if kind == "swelling"
        else ("omega_ratio,drying_rate", {"omega_ratio": W, "drying_rate": RATE}, DRY)
    )
    vals = {n: [] for n in truth}
    errs = {n: [] for n in truth}
    for seed in range(100, 120):
        sig = 0.005 * a if kind == "drying" else None
        r = fit([Experiment(curve(t, noisy(a, seed), sig))], free, {"a_d": A_D}, conditions=cond)
        assert r.status == "ok", r.message
        for n in truth:
            vals[n].append(r.values[n])
            errs[n].append(r.stderr[n])
    for n, true in truth.items():
        v, e = np.array(vals[n]), np.array(errs[n])
        ratio = e.mean() / v.std(ddof=1)
        print(f"{kind} {n}: mean stderr / scatter = {ratio:.3f}, max |z| = {np.max(np.abs(v - true) / e):.2f}")
        assert 0.5 < ratio < 2.0
        assert np.sum(np.abs(v - true) > 3 * e) <= 1


def test_shared_k0_and_one_omega_ratio_per_bead_from_spec_files(tmp_path):
    """Two beads (diameters in mm against hours) with their dry radius and initial RH in a spec file
    beside each: omega_ratio@each,k0 recovers both omega_ratios and the one k0."""
    beads = {"b1": (0.76e-3, 1.05e-4), "b2": (0.90e-3, 1.15e-4)}
    paths = []
    for j, (name, (a_d, w)) in enumerate(beads.items()):
        t, a = engine_curve("swelling", 25, w=w, a_d=a_d)
        p = write_csv(tmp_path / f"{name}.csv", t, 2 * noisy(a, 20 + j), header="time [h], diameter [mm]", ft=3600.0)
        (tmp_path / f"{name}.toml").write_text(f'a_d = "{a_d * 1e3!r} mm"\nrh0 = "60 %"\n')
        paths.append(p)
    res = fit(paths, "omega_ratio@each,k0")
    assert res.names == ["omega_ratio@b1", "omega_ratio@b2", "k0"]
    within_three(res, {"omega_ratio@b1": 1.05e-4, "omega_ratio@b2": 1.15e-4, "k0": K0})
    assert [e["measured"] for e in res.experiments] == ["diameter", "diameter"]
    assert all(e["spec"].endswith(".toml") for e in res.experiments)
    assert [e["fixed"]["a_d"]["value"] for e in res.experiments] == pytest.approx([0.76e-3, 0.90e-3], rel=1e-12)
    assert set(res.correlation) == set(res.names)


def test_no_time_origin_warns_that_a_d_and_t_offset_cannot_be_separated():
    """The linear, evaporation-limited part of drying with the clock started 2 h after the bead left
    the water: a(t) = a_d a0(w) - rate (t - t_offset), so a_d and t_offset trade exactly: the fit
    warns that the pair is not determined and gives no error bars for it.  With a_d fixed, t_offset
    alone is found (within 3 standard errors of -2 h) and nothing is reported."""
    t, a = engine_curve("drying", 20, t_shift=7200.0, t_end=4.0 * 3600)
    c = curve(t, noisy(a, 3))
    bad = fit([Experiment(c)], "a_d,t_offset", {"omega_ratio": W, "drying_rate": RATE}, conditions=DRY)
    assert any("a_d" in m and "t_offset" in m and ("not determined" in m or "correlated" in m) for m in bad.warnings), (
        bad.warnings
    )
    assert bad.stderr["a_d"] is None and bad.stderr["t_offset"] is None
    good = fit([Experiment(c)], "t_offset,drying_rate", {"omega_ratio": W, "a_d": A_D}, conditions=DRY)
    assert good.warnings == []
    within_three(good, {"drying_rate": RATE})
    assert abs(good.values["t_offset"] + 7200.0) < 3 * good.stderr["t_offset"]


def test_a_parameter_the_data_do_not_see_warns():
    """k0 does not enter the lab-unit curve of the linear, evaporation-limited part (the rate in m/s
    is fixed; F_d* moves with k0 but stays capped): freeing it warns that it is not determined."""
    t, a = engine_curve("drying", 20, t_end=4.0 * 3600)
    res = fit([Experiment(curve(t, noisy(a, 4)))], "drying_rate,k0", {"omega_ratio": W, "a_d": A_D}, conditions=DRY)
    assert any("k0" in m and ("not determined" in m or "bound" in m) for m in res.warnings), res.warnings


def test_k0_columns_of_swelling_cost_no_extra_solve(swelling, monkeypatch):
    """In swelling k0 only rescales time: the residuals at x + h e_k0 come from the scene already solved
    at x (its times added to the same solve), so a Jacobian costs one solve (the omega_ratio column)."""
    t, a = swelling
    exps = fit_mod._resolve_experiments([Experiment(curve(t, a))], SWELL)
    pb = fit_mod._Problem(exps, [("omega_ratio", False), ("k0", False)], {"a_d": A_D}, Scales(), 1e-3, None)
    x = np.array([math.log(W), math.log(K0)])
    pts, hs = pb.steps(x, np.full(2, -np.inf), np.full(2, np.inf))
    before = pb.solves
    base, k0_col = pb.evaluate([x, pts[1]])
    assert pb.solves - before == 1
    assert not np.array_equal(base[0], k0_col[0])  # a different curve, from the same solve
    pb.evaluate([pts[0]])
    assert pb.solves - before == 2


def test_closed_form_start_inverts_the_equilibrium_size():
    """omega_ratio from the final size: a_eq(mu*(RH, w), w) = a/a_d, with mu* = ln(RH)/w moving with w."""
    for rh in (1.0, 0.97, 0.4):
        a = a_eq(mu_from_rh(rh, W), W, 250.0, 0.4)
        assert omega_ratio_from_size(a, ("rh", rh), 250.0, 0.4) == pytest.approx(W, rel=1e-9)
    assert omega_ratio_from_size(a_eq(-2e3, W, 250.0, 0.4), ("mu", -2e3), 250.0, 0.4) == pytest.approx(W, rel=1e-9)
    assert omega_ratio_from_size(0.9, ("rh", 1.0), 250.0, 0.4) is None  # smaller than dry: no w gives it


def test_noise_estimate_from_the_data_alone(swelling, drying):
    """Without sigma the noise is estimated from the points against their neighbours: the median over
    10 seeds within 20 % of the truth at 0.2 % and 1 % noise (the curvature of early swelling does not
    count as noise); with sigma it is the median sigma/radius."""
    for t, a in (swelling, drying):
        for rel in (0.002, 0.01):
            est = [noise_estimate(curve(t, noisy(a, seed, rel))) / rel for seed in range(10)]
            assert np.median(est) == pytest.approx(1.0, abs=0.2)
        assert noise_estimate(curve(t, a, 0.003 * a)) == pytest.approx(0.003, rel=1e-12)


def test_read_curve_units_diameter_sigma_comments(tmp_path):
    """Units are converted (h, um), a diameter is halved (and its sigma), '#' lines and blank lines are
    skipped, and line numbers are kept for messages."""
    p = tmp_path / "d.csv"
    p.write_text(
        "# bead 3\ndiameter [um], time [h], sigma [um]\n\n1600, 0, 8\n1700, 0.5, 8\n# a note\n"
        "1800, 1, 8\n1900, 1.5, 8\n2000, 2, 8\n"
    )
    c = read_curve(p)
    assert c.measured == "diameter" and c.length_unit == "um" and c.time_unit == "h"
    np.testing.assert_allclose(c.t, [0, 1800, 3600, 5400, 7200])
    np.testing.assert_allclose(c.a, [8e-4, 8.5e-4, 9e-4, 9.5e-4, 1e-3])
    np.testing.assert_allclose(c.sigma, 4e-6)
    assert c.lines == (4, 5, 7, 8, 9) and c.trend == "swelling"


GOOD = "time [min], radius [mm]\n0, 1.0\n1, 1.5\n2, 2.0\n3, 2.4\n4, 2.7\n"


@pytest.mark.parametrize(
    "content, expected",
    [
        ("time [min], radius\n0, 1\n1, 2\n2, 3\n3, 4\n4, 5\n", ["line 1, column 2", "no unit", "radius [mm]"]),
        ("time, radius [mm]\n0, 1\n1, 2\n2, 3\n3, 4\n4, 5\n", ["line 1, column 1", "no unit", "s, min, h"]),
        ("time [min], radius [zorkmid]\n0, 1\n", ["line 1, column 2", "'zorkmid' is not a unit", "mm"]),
        ("time [mm], radius [mm]\n0, 1\n", ["line 1, column 1", "'mm' is a length, not a time"]),
        ("time [min], radius [s]\n0, 1\n", ["line 1, column 2", "'s' is a time, not a length"]),
        ("time [min], size [mm]\n0, 1\n", ["line 1, column 2", "unknown column 'size'", "radius"]),
        (
            "time [min], radius [mm]\n0, 1\n1, 2\n3, 3\n2, 4\n4, 5\n",
            ["line 5, column 1", "2 min is not after 3 min (line 4)", "increase strictly"],
        ),
        ("time [min], radius [mm]\n0, 1\n1, 2\n2, 2\n2, 4\n4, 5\n", ["line 5, column 1", "increase strictly"]),
        ("time [min], radius [mm]\n0, 1\n1, 2\n2, -3\n3, 4\n4, 5\n", ["line 4, column 2", "-3 mm is not > 0"]),
        ("time [min], radius [mm]\n0, 1\n1, 2\n2, 0\n3, 4\n4, 5\n", ["line 4, column 2", "not > 0"]),
        ("time [min], radius [mm]\n0, 1\n1, 2\n2, 3\n", ["line 4", "3 data rows", "at least 5"]),
        ("time [min], radius [mm]\n0, 1\n1, 2\n2, abc\n3, 4\n4, 5\n", ["line 4, column 2", "'abc' is not a number"]),
        ("time [min], radius [mm]\n0, 1\n1, 2\n2, nan\n3, 4\n4, 5\n", ["line 4, column 2", "not a finite number"]),
        ("time [min], radius [mm]\n0, 1\n1, \n2, 3\n3, 4\n4, 5\n", ["line 3, column 2", "empty cell"]),
        ("time [min], radius [mm]\n0, 1\n1, 2, 7\n2, 3\n3, 4\n4, 5\n", ["line 3", "3 cells", "2 columns"]),
        ("time [min]; radius [mm]\n0; 1\n1; 2\n", ["line 1", "one column", "commas"]),
        ('{"time": [0, 1, 2], "radius": [1, 2, 3]}\n', ["line 1, column 1", "not 'name [unit]'"]),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", ["line 1", "not a CSV text file"]),
        (b"time [min], radius [mm]\n0, 1\n\xff\xfe, 2\n", ["line 3", "not a CSV text file"]),
        ("", ["no header and no data"]),
    ],
)
def test_bad_data_one_line_naming_file_line_column(tmp_path, content, expected):
    p = tmp_path / "bead.csv"
    (p.write_bytes if isinstance(content, bytes) else p.write_text)(content)
    with pytest.raises(CurveError) as e:
        read_curve(p)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(str(p))
    for piece in expected:
        assert piece in msg, (piece, msg)


def test_a_good_file_reads_and_a_missing_one_is_named(tmp_path):
    p = tmp_path / "bead.csv"
    p.write_text(GOOD)
    assert read_curve(p).n == 5
    with pytest.raises(CurveError, match=r"nope\.csv: no such file"):
        read_curve(tmp_path / "nope.csv")


@pytest.fixture
def no_solves(monkeypatch):
    """Bad input must be refused before any scene is solved."""

    def refuse(*a, **k):
        raise AssertionError("a scene was solved for bad input")

    monkeypatch.setattr(fit_mod, "_run_scene", refuse)


@pytest.mark.parametrize(
    "free, fixed, cond, expected",
    [
        ("omega_ratio,kk", {"a_d": A_D}, SWELL, ["'kk' is not a parameter", "allowed: omega_ratio, k0"]),
        ("omega_ratio@all", {"a_d": A_D}, SWELL, ["@each"]),
        ("omega_ratio,k0,k0", {"a_d": A_D}, SWELL, ["k0 is given twice"]),
        ("omega_ratio,k0", {"a_d": A_D, "k0": 8e-20}, SWELL, ["k0 is both free", "and fixed"]),
        ("omega_ratio,k0", {"a_d": "0.8 s"}, SWELL, ["a time, not a length"]),
        ("omega_ratio,k0", {"a_d": "0.8"}, SWELL, ["no unit"]),
        ("omega_ratio,k0", {"zeta": 1.0}, SWELL, ["'zeta' is not a parameter"]),
        ("omega_ratio,k0", {}, SWELL, ["the dry radius a_d is needed"]),
        ("omega_ratio,k0", {"a_d": A_D, "chi": 0.9}, SWELL, ["chi = 0.9 is at or above 0.565246"]),
        ("omega_ratio,k0", {"a_d": A_D, "fd_star": 40.0, "drying_rate": "1 mm/h"}, SWELL, ["free or fix one of them"]),
        ("omega_ratio,drying_rate", {"a_d": A_D}, SWELL, ["no curve dries"]),
        ("omega_ratio,k0", {"a_d": A_D}, DRY, ["the radius grows", "give drying"]),
        ("omega_ratio,k0", {"a_d": A_D}, {"rh0": "160 %"}, ["above 100 %"]),
        ("omega_ratio,k0", {"a_d": A_D}, {"kind": "drying"}, ["kind drying", "grows"]),
    ],
)
def test_bad_fit_input_is_refused_before_any_solve(tmp_path, no_solves, free, fixed, cond, expected):
    p = tmp_path / "bead.csv"
    p.write_text(GOOD)
    with pytest.raises(FitInputError) as e:
        fit([p], free, fixed, conditions=cond)
    msg = str(e.value)
    assert "\n" not in msg
    for piece in expected:
        assert piece in msg, (piece, msg)


def test_spec_file_beside_the_data_and_its_unknown_keys(tmp_path):
    p = tmp_path / "bead.csv"
    p.write_text(GOOD)
    (tmp_path / "bead.toml").write_text('rh0 = "55 %"\na_d = "0.8 mm"\n')
    e = load_experiment(p)
    assert e.rh0 == "55 %" and e.fixed == {"a_d": "0.8 mm"} and e.spec == str(tmp_path / "bead.toml")
    (tmp_path / "bead.toml").write_text('rh0 = "55 %"\nad = "0.8 mm"\n')
    with pytest.raises(FitInputError, match=r"bead\.toml: unknown key 'ad'; allowed: kind, rh0"):
        load_experiment(p)
