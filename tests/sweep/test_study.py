"""Study files: expansion of axes, validation messages that name the key, the shipped studies."""

import math
import tomllib

import numpy as np
import pytest
from support import REPO, write_study

from sweep import scene as scene_mod
from sweep.cli import commands as cli
from sweep.pipeline.study import StudyError, expand_axis, load_study, parse_study

STUDIES = REPO / "studies"


def base_doc(**axes):
    return {
        "study": {"title": "t"},
        "tolerance": {"cells": 24, "rtol": 1e-2},
        "axes": axes or {"fd_star": [1e4, math.inf]},
    }


def test_per_decade_gives_exact_decades():
    v = expand_axis("fd_star", {"start": 1e1, "stop": 1e7, "per_decade": 6})
    assert len(v) == 6 * 6 + 1
    for d in (1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7):
        assert d in v  # exact, not approximately
    r = np.diff(np.log10(v))
    assert np.allclose(r, 1 / 6)


def test_linear_log_explicit_and_extra():
    assert expand_axis("beta", {"start": 1.5, "stop": 1.8, "num": 4}) == pytest.approx((1.5, 1.6, 1.7, 1.8))
    lg = expand_axis("omega_ratio", {"start": 1e-4, "stop": 1e-2, "num": 3, "spacing": "log"})
    assert lg == pytest.approx((1e-4, 1e-3, 1e-2))
    assert expand_axis("fd_star", [1e5, 1e3]) == (1e3, 1e5)  # sorted coordinates
    v = expand_axis("fd_star", {"values": [1e3], "extra": [math.inf]})
    assert v == (1e3, math.inf)
    assert expand_axis("cells", [24, 48]) == (24, 48) and isinstance(expand_axis("cells", [24.0])[0], int)


@pytest.mark.parametrize(
    "doc_change, key",
    [
        ({"axes": {"fd_stra": [1e3]}}, "fd_stra"),  # unknown parameter
        ({"axes": {"beta": []}}, "axes.beta"),  # empty list
        ({"axes": {"fd_star": [1e3, 0.0]}}, "axes.fd_star"),  # fd_star <= 0
        ({"axes": {"fd_star": [-5.0]}}, "axes.fd_star"),
        ({"axes": {"fd_star": {"start": 1, "stop": 10, "nmu": 3}}}, "nmu"),
        ({"axes": {"fd_star": {"start": 1, "stop": 10}}}, "axes.fd_star"),
        ({"axes": {"fd_star": {"start": 2, "stop": 10, "per_decade": 3}}}, "axes.fd_star.start"),
        ({"axes": {"beta": [1.5, 1.5]}}, "axes.beta"),  # repeated coordinate
        ({"axes": {"beta": [1.5, 9.0]}}, "axes.beta[1]"),  # outside the Scene range
        ({"axes": {"chi": [0.4, 0.6]}}, "axes.chi[1]"),  # above the critical chi
        ({"axes": {"times": [1.0]}}, "times"),  # not an axis parameter
        ({"tolerence": {"rtol": 1e-3}}, "tolerence"),  # typo at top level
        ({"tolerance": {"rtl": 1e-3}}, "rtl"),  # typo in a section
        ({"scene": {"fd_star": 1e3}}, "scene.fd_star"),  # both fixed and an axis
        ({"study": {"title": "t", "observables": ["max_s_thta"]}}, "max_s_thta"),
        ({"study": {"title": "t", "kind": "map"}}, "study.kind"),
        ({"tolerance": {"refine": True}}, "tolerance.refine"),  # refine without cells
        ({"scales": {"a_d": 1e-3}}, "scales.k0"),
        ({"scene": {"mu": "wet"}}, "scene.mu"),
    ],
)
def test_bad_study_is_refused_naming_the_key(doc_change, key):
    doc = base_doc(fd_star=[1e4, math.inf])
    for sec, val in doc_change.items():
        if sec == "tolerance" and "refine" in val:
            doc["tolerance"] = dict(val)
        elif sec == "axes" and "fd_star" not in val:
            doc["axes"] = {"fd_star": [1e4], **val}
        else:
            doc[sec] = val
    with pytest.raises(StudyError) as e:
        parse_study(doc)
    assert key in str(e.value), str(e.value)


def test_typo_suggests_the_key():
    with pytest.raises(StudyError, match="did you mean 'fd_star'"):
        parse_study(base_doc(fd_stra=[1e3]))


def test_invalid_grid_point_combination_is_named():
    # chi = 0.52 is fine for alpha = 250 (critical 0.565) but not for alpha = 1e6 (critical 0.501)
    doc = base_doc(alpha=[250.0, 1e6], chi=[0.3, 0.52])
    with pytest.raises(StudyError) as e:
        parse_study(doc)
    assert "alpha=1000000.0" in str(e.value) and "chi=0.52" in str(e.value)


def test_cli_refuses_bad_study_before_any_scene(tmp_path, capsys, monkeypatch):
    def must_not_run(*a, **k):
        raise AssertionError("a scene ran for an invalid study")

    monkeypatch.setattr(scene_mod, "run_scene", must_not_run)
    monkeypatch.setattr(scene_mod, "run_batch", must_not_run)
    bad = write_study(tmp_path / "bad.toml", axes="fd_star = [1e4, 0.0]\nbeta = [1.5]")
    out = tmp_path / "r.nc"
    rc = cli.main(["run", str(bad), "--out", str(out), "--workers", "0"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "axes.fd_star" in err and "(0, inf]" in err and "Traceback" not in err
    assert not out.exists() and not (tmp_path / "r.nc.partial").exists()


def test_hash_tracks_the_normalised_study(tmp_path):
    a = load_study(write_study(tmp_path / "a.toml"))
    b = load_study(write_study(tmp_path / "b.toml"))
    c = load_study(write_study(tmp_path / "c.toml", axes="fd_star = [1e4, 1e5, inf]\nbeta = [1.5, 1.8]"))
    assert a.hash == b.hash
    assert a.hash != c.hash


def test_shipped_small_studies():
    smoke = load_study(STUDIES / "smoke.toml")
    assert len(smoke.scenes) >= 12 and set(smoke.axes) == {"fd_star", "beta"}
    fm = load_study(STUDIES / "fracture_map.toml")
    fd = fm.axes["fd_star"]
    for d in (1e3, 1e4, 1e5, 1e6):
        assert d in fd
    assert min(fd) == 1e1 and max(x for x in fd if math.isfinite(x)) == 1e7
    assert sum(1e3 <= x < 1e4 for x in fd) >= 6
    assert len(fm.axes["beta"]) == 15 and {1.5, 1.75, 1.85} <= set(fm.axes["beta"])  # issue #11: 1.5..1.85
    msc = load_study(STUDIES / "max_stress_curve.toml")
    fd = msc.axes["fd_star"]
    assert min(fd) == 1e0 and 1e7 in fd and math.inf in fd
    assert sum(1e0 <= x < 1e1 for x in fd) >= 6
    # converged curve: the solver's grid ladder chooses the cells and carries the error bars
    assert "cells" not in msc.axes and msc.fixed.get("cells") is None
    assert "max_s_theta_err" in msc.observables
    for s in (smoke, fm, msc):
        assert s.scales is not None and s.fracture is not None


def test_cluster_large_has_10000_scenes():
    # Axis expansion; the test below builds and validates all 10,000 Scenes (< 1 s: the
    # equilibrium-uniqueness check is cached per material).
    doc = tomllib.loads((STUDIES / "cluster_large.toml").read_text())
    n = math.prod(len(expand_axis(k, v)) for k, v in doc["axes"].items())
    assert n >= 10_000
    assert set(doc["axes"]) == {"fd_star", "beta", "omega_ratio", "chi"}


def test_cluster_large_validates():
    s = load_study(STUDIES / "cluster_large.toml")
    assert len(s.scenes) >= 10_000


def test_scales_and_fracture_stresses_take_quantities_with_units():
    """[scales] and [fracture] accept lab units (issue #11): the same study written with unit
    strings gives the same SI scales and stresses; a wrong dimension names the key, exit-2 style."""
    base = (REPO / "studies" / "fracture_map.toml").read_text()
    si = parse_study(tomllib.loads(base), base)
    lab_text = (
        base.replace("a_d = 0.76e-3", 'a_d = "0.76 mm"')
        .replace("k0 = 8.0e-20", 'k0 = "8e-20 m^2"')
        .replace("T = 295.0", 'T = "295 K"')
        .replace("stresses_pa = [1e4, 3e4, 1e5, 3e5, 1e6]", 'stresses_pa = ["10 kPa", 3e4, "100kPa", 3e5, "1 MPa"]')
    )
    assert lab_text != base
    lab = parse_study(tomllib.loads(lab_text), lab_text)
    assert lab.scales == si.scales
    assert lab.fracture["stresses_pa"] == si.fracture["stresses_pa"]
    with pytest.raises(StudyError, match=r"scales\.a_d: '0\.76 s' is a time, not a length"):
        parse_study(tomllib.loads(base.replace("a_d = 0.76e-3", 'a_d = "0.76 s"')), "")
    with pytest.raises(StudyError, match=r"fracture\.stresses_pa\[0\]"):
        parse_study(tomllib.loads(base.replace("stresses_pa = [1e4,", 'stresses_pa = ["10 mm",')), "")
