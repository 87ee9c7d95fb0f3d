"""The critical rate with its uncertainty from fitted parameters (sweep.analysis.uncertainty,
``critical --params FIT.json``): the interval brackets the point value and scales with the
standard errors, the covariance is used when present (else stderr and correlation), and (slow)
fits of a bead with known parameters on repeated noisy data sets give intervals that contain the
critical rate at the true parameters at about the stated confidence."""

import json
import math

import numpy as np
import pytest

from sweep.analysis import fit as fit_mod
from sweep.analysis.critical import critical_rate
from sweep.analysis.fit import Experiment, fit
from sweep.analysis.uncertainty import ParamsError, critical_with_uncertainty, read_fit_params
from sweep.scene import Scene, run_scene
from sweep.units import Scales, mu_from_rh

A_D = 0.80e-3
W = 1.10e-4
K0 = 8.0e-20
SCENE = Scene(mu0=0.0, mu=-5e3)
STRESS = "100 kPa"


def fit_json(tmp_path, params, correlation=None, covariance=None):
    doc = {"params": {n: {"value": v, "stderr": se, "unit": "1"} for n, (v, se) in params.items()}}
    doc["correlation"] = correlation or {a: {b: 1.0 if a == b else 0.0 for b in params} for a in params}
    if covariance is not None:
        doc["covariance"] = covariance
    p = tmp_path / "fit.json"
    p.write_text(json.dumps(doc))
    return p


def test_interval_brackets_the_rate_and_scales_with_the_errors(tmp_path):
    scales = Scales()
    out = []
    for rel in (0.01, 0.02):
        f = read_fit_params(fit_json(tmp_path, {"omega_ratio": (W, rel * W), "k0": (K0, rel * K0), "a_d": (A_D, 0.0)}))
        r = critical_with_uncertainty(SCENE, STRESS, scales, f, 0.95)
        assert r["verdict"] == "critical" and r["uncertainty_method"] == "linearised"
        lo, hi = r["critical_rate_mm_h_interval"]
        assert lo < r["critical_rate_mm_h"] < hi and lo < r["safe_rate_mm_h"] < r["critical_rate_mm_h"]
        assert r["confidence"] == 0.95 and set(r["params_used"]) == {"omega_ratio", "k0", "a_d"}
        out.append(math.log(hi / lo))
    assert out[1] / out[0] == pytest.approx(2.0, rel=0.05)  # linear in the standard errors
    # the rate in mm/h is proportional to k0 at fixed material: its ln-gradient in k0 is 1
    assert r["gradient_ln_rate"]["k0"] == pytest.approx(1.0, rel=1e-6)


def test_covariance_wins_over_stderr_and_correlation(tmp_path):
    names = {"omega_ratio": (W, 0.01 * W), "k0": (K0, 0.01 * K0)}
    cov = {
        "omega_ratio": {"omega_ratio": (0.02 * W) ** 2, "k0": 0.0},
        "k0": {"omega_ratio": 0.0, "k0": (0.02 * K0) ** 2},
    }
    a = read_fit_params(fit_json(tmp_path, names))
    b = read_fit_params(fit_json(tmp_path, names, covariance=cov))
    assert a["covariance_from"] == "stderr and correlation" and b["covariance_from"] == "covariance"
    assert b["cov"]["k0"]["k0"] == pytest.approx(4 * a["cov"]["k0"]["k0"])


@pytest.mark.parametrize(
    "text, words",
    [
        ("{", "not readable JSON"),
        ('{"params": {}}', "no 'params'"),
        ('{"params": {"t_offset": {"value": 1.0, "stderr": 0.1}}}', "fits none of"),
        ('{"params": {"k0": {"value": 8e-20, "stderr": null}}}', "no usable stderr"),
    ],
)
def test_bad_fit_files(tmp_path, text, words):
    p = tmp_path / "f.json"
    p.write_text(text)
    with pytest.raises(ParamsError, match=None) as e:
        read_fit_params(p)
    assert words in str(e.value)


def _swelling_curve(n=30):
    """(t [s], a [m]) of a bead swelling from RH 60 % into water at W, K0, A_D (engine, fine grid)."""
    sc = Scales(a_d=A_D, k0=K0)
    tau = sc.tau(W)
    scene = Scene(mu0=mu_from_rh(0.6, W), mu=0.0, omega_ratio=W)
    t99 = run_scene(scene.replace(cells=48, rtol=1e-4))["t99"]
    t = np.linspace(0.0, 1.2 * t99 * tau, n)
    fine = run_scene(scene.replace(cells=384, rtol=1e-7, times=tuple(t / tau)))
    return t, A_D * np.array(fine["a_at"])


@pytest.mark.slow
def test_interval_covers_the_true_critical_rate_at_the_stated_confidence(tmp_path):
    """20 noisy swelling curves (0.5 % noise) of a bead with known omega_ratio and k0 (a_d known):
    fit omega_ratio and k0, then critical --params at 90 %: the interval contains the critical
    rate at the true parameters in about 90 % of the data sets (at least 15 of 20: P(X <= 14) is
    1.1 % for a binomial(20, 0.9)), and the safe rate (one-sided 90 %) is below it as often."""
    t, a = _swelling_curve()
    truth = critical_rate(SCENE.replace(omega_ratio=W), STRESS, Scales(a_d=A_D, k0=K0))["critical_rate_mm_h"]
    inside = safe_below = 0
    n = 20
    for seed in range(200, 200 + n):
        noisy = a * (1.0 + 0.005 * np.random.default_rng(seed).standard_normal(a.size))
        c = fit_mod.Curve(path="synthetic.csv", t=t, a=noisy, sigma=None)
        res = fit([Experiment(c)], "omega_ratio,k0", {"a_d": A_D}, conditions={"rh0": 0.6, "rh": 1.0})
        assert res.status == "ok", res.message
        p = tmp_path / f"fit{seed}.json"
        p.write_text(json.dumps(res.as_dict()))
        r = critical_with_uncertainty(SCENE, STRESS, Scales(), read_fit_params(p), 0.90)
        lo, hi = r["critical_rate_mm_h_interval"]
        inside += lo <= truth <= hi
        safe_below += r["safe_rate_mm_h"] <= truth
        print(f"seed {seed}: [{lo:.4g}, {hi:.4g}] truth {truth:.4g} safe {r['safe_rate_mm_h']:.4g}")
    print(f"coverage {inside}/{n}, safe below truth {safe_below}/{n}")
    assert inside >= 15 and safe_below >= 15


def test_critical_params_cli_keys(tmp_path, capsys):
    from sweep.cli.commands import main

    p = fit_json(tmp_path, {"omega_ratio": (W, 0.01 * W), "k0": (K0, 0.02 * K0), "a_d": (A_D, 0.01 * A_D)})
    assert main(["critical", "--params", str(p), "--fracture-stress", "100kPa", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    lo, hi = r["critical_rate_mm_h_interval"]
    assert lo < r["critical_rate_mm_h"] < hi and r["safe_rate_mm_h"] < r["critical_rate_mm_h"]
    assert r["confidence"] == 0.95 and r["uncertainty_method"] == "linearised"
    assert main(["critical", "--params", str(p), "--fracture-stress", "100kPa", "--confidence", "1.5"]) == 2
    assert "--confidence" in capsys.readouterr().err
