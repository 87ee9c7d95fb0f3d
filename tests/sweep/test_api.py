"""The Python API as a user sees it: ``sweep.__all__`` and cheap imports, typed results (attribute
access, the ``--json`` keys of ``to_dict()``, units from sweep.meta, ``to_xarray()``), fields only
from ``scene_fields``, studies built in Python without a file."""

import copy
import json
import math
import pickle
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from support import REPO

import sweep
from sweep import meta
from sweep.cli import commands as cli

FAST = dict(fd_star=1e4, cells=24, rtol=1e-2)


def test_public_names_import_from_sweep_with_numpydoc_docstrings():
    from sweep import Scales, Scene, critical_rate, fit, run_scene, run_study, scene_fields  # noqa: F401

    assert set(sweep.__all__) >= {"Scene", "run_scene", "scene_fields", "run_study", "critical_rate", "at_rate"}
    assert set(sweep.__all__) >= {"fit", "Scales", "SceneResult", "Study", "CriticalResult", "FitResult"}
    assert sorted(sweep.__all__) == sorted(sweep._EXPORTS)
    for name in sweep.__all__:
        obj = getattr(sweep, name)
        doc = obj.__doc__ or ""
        if isinstance(obj, type) and issubclass(obj, Exception):
            assert doc.strip(), name
            continue
        assert "Examples\n    --------" in doc, f"{name}: no Examples section"
        sections = ("Parameters\n    ----------", "Attributes\n    ----------", "Returns\n    -------")
        assert any(s in doc for s in sections), f"{name}: no Parameters/Attributes/Returns section"
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        sweep.nope  # noqa: B018


def test_import_sweep_is_cheap():
    """``import sweep`` loads none of numba, xarray, dask, matplotlib (each name loads its module
    when first used)."""
    code = (
        "import sys, sweep\n"
        "heavy = [m for m in ('numba', 'xarray', 'dask', 'distributed', 'matplotlib', 'scipy') if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == ""


@pytest.fixture(scope="module")
def result():
    return sweep.run_scene(sweep.Scene(**FAST, times=(1e-3, 1e-2)))


def test_scene_result_attributes_equal_keys(result):
    assert isinstance(result, sweep.SceneResult)
    for k in result:
        if k.isidentifier():
            assert getattr(result, k) is result[k]
    assert result.max_s_theta == result["max_s_theta"] and result.status == "ok"
    assert result.scene == sweep.Scene(**FAST, times=(1e-3, 1e-2))
    with pytest.raises(AttributeError, match="no field 'max_stress'.*max_s_theta"):
        result.max_stress  # noqa: B018


def test_scene_result_is_read_only_and_to_dict_is_an_independent_copy(result):
    with pytest.raises(AttributeError, match="read-only"):
        result.max_s_theta = 1.0
    with pytest.raises(TypeError):
        result["max_s_theta"] = 1.0  # a Mapping, not a dict
    d = result.to_dict()
    assert type(d) is dict and d == dict(result) and result == d
    d["a_at"].append(99.0)
    d["max_s_theta"] = -1.0
    assert result.a_at != d["a_at"] and result.max_s_theta > 0
    back = pickle.loads(pickle.dumps(result))
    assert back == result and back.scene == result.scene and isinstance(back, sweep.SceneResult)
    assert copy.deepcopy(result) == result


def test_to_dict_has_exactly_the_scene_json_keys_and_values(result, capsys):
    """The CLI prints the same dict (plus its own startup_s): every key, the same values."""
    argv = ["scene", "--fd-star", "1e4", "--cells", "24", "--rtol", "1e-2", "--times", "1e-3,1e-2", "--json"]
    assert cli.main(argv) == 0
    printed = json.loads(capsys.readouterr().out)
    printed.pop("startup_s")
    d = result.to_dict()
    assert set(printed) == set(d)
    for k in set(d) - {"wall_s"}:
        v = d[k]
        assert printed[k] == (v if not (isinstance(v, float) and math.isinf(v)) else "inf"), k


def test_units_and_long_names_from_meta(result):
    assert result.units("max_s_theta") == "1"
    assert result.long_name("max_s_theta") == meta.attrs_of("max_s_theta")["long_name"]
    assert "azimuthal effective stress" in result.long_name("max_s_theta")
    assert result.units("wall_s") == "s"
    assert result.attrs("cells") == meta.attrs_of("cells_used")  # the dataset's name for it
    with pytest.raises(KeyError, match="not a field"):
        result.units("nope")


def test_to_xarray_is_a_0d_dataset_with_cf_attributes(result):
    ds = result.to_xarray()
    assert float(ds.max_s_theta) == result.max_s_theta and ds.max_s_theta.ndim == 0
    assert ds.max_s_theta.attrs["units"] == "1" and ds.max_s_theta.attrs["long_name"]
    assert ds.t99.attrs == meta.attrs_of("t99")
    assert int(ds.status) == result.status_code and int(ds.cells_used) == result.cells
    assert str(ds.method_used.values) == result.method
    assert ds.a_at.dims == ("time",) and list(ds.time.values) == [1e-3, 1e-2]
    assert np.array_equal(ds.a_at.values, np.array(result.a_at))
    assert float(ds.beta) == 1.5 and float(ds.fd_star) == 1e4  # the scene parameters as coordinates
    for name, v in ds.data_vars.items():
        if v.dtype != object:
            assert "units" in v.attrs and "long_name" in v.attrs, name
    # None (no error estimate on one grid) -> NaN
    assert result.max_s_theta_err is None and math.isnan(float(ds.max_s_theta_err))


def test_repr_is_readable(result):
    text = repr(result)
    assert text.startswith("SceneResult: ok (rosenbrock on 24 cells")
    assert "max_s_theta" in text and f"{result.max_s_theta:.6g}" in text and "more fields" in text


def test_done_when_values():
    """The issue's check: the paper's drying scene at F_d* = 1e4 on the grid ladder."""
    r = sweep.run_scene(sweep.Scene(fd_star=1e4))
    assert r.max_s_theta == pytest.approx(2.930, abs=1e-3)
    assert r.max_s_theta_err is not None and r.max_s_theta_err < 1e-2
    assert set(r.to_dict()) == set(r)


def test_fields_come_from_scene_fields_only():
    with pytest.raises(TypeError, match="scene_fields"):
        sweep.run_scene(sweep.Scene(**FAST), fields_at=[0.0])
    with pytest.raises(TypeError, match="unexpected keyword argument 'bogus'"):
        sweep.run_scene(sweep.Scene(**FAST), bogus=1)
    ds = sweep.scene_fields(sweep.Scene(mu0=-5e3, mu=0.0, cells=24, rtol=1e-2), [0.0, 1e-3])
    assert ds.phi_f.dims == ("time", "R") and list(ds.time.values) == [0.0, 1e-3]


def test_critical_and_at_rate_results_are_typed():
    """cracks-at-any-rate needs no solve; at_rate one (cheap) solve."""
    sc = sweep.Scene(mu0=0.0, mu=-5e3, cells=24, rtol=1e-2)
    c = sweep.critical_rate(sc, 0.1)
    assert isinstance(c, sweep.CriticalResult) and c.verdict == "cracks-at-any-rate" == c["verdict"]
    # the CLI's JSON keys, in order: each critical rate in three units, each with its error
    rates = [f"critical_{unit}{err}" for unit in ("fd_star", "rate_m_s", "rate_mm_h") for err in ("", "_err")]
    stresses = ["fracture_stress", "fracture_stress_pa", "stress_scale_pa"]
    limits = ["max_s_theta_qs", "max_s_theta_free", "max_s_theta_free_err"]
    keys = ["verdict", *rates, "solves", "wall_s", *stresses, *limits, "tau_s", "rtol"]
    keys += ["bracket", "points", "monotone", "message"]
    assert list(c.to_dict()) == keys
    assert c.max_s_theta_qs == pytest.approx(meta.QUASI_STATIC_MAX, rel=1e-9)
    assert c.units("fracture_stress_pa") == "Pa" and c.units("critical_fd_star") == "1"
    assert "CriticalResult: cracks-at-any-rate" in repr(c)
    a = sweep.at_rate(sc, 1e4)
    assert isinstance(a, sweep.AtRateResult) and a.fd_star == 1e4 and a.status == "ok"
    assert a.max_s_theta == sweep.run_scene(sc.replace(fd_star=1e4)).max_s_theta
    assert a.units("max_s_theta_pa") == "Pa" and a.units("rate_mm_h") == "mm h-1"


def test_study_from_a_dict_is_validated_as_the_file_is(tmp_path):
    """The same document gives the same study (hash) from a dict as from its file; a bad key gives
    the file's message; run_study runs it."""
    path = REPO / "studies" / "smoke.toml"
    doc = tomllib.loads(path.read_text())
    a, b = sweep.load_study(path), sweep.Study.from_dict(doc)
    assert a.hash == b.hash and a.shape == b.shape and tomllib.loads(b.text) == doc
    assert sweep.Study.from_dict(**doc).hash == a.hash
    bad = dict(doc, axes={**doc["axes"], "betta": [1.5]})
    with pytest.raises(sweep.StudyError) as from_dict:
        sweep.Study.from_dict(bad)
    (tmp_path / "bad.toml").write_text(b.text.replace("[axes]", '[axes]\n"betta" = [1.5]'))
    with pytest.raises(sweep.StudyError) as from_file:
        sweep.load_study(tmp_path / "bad.toml")
    assert str(from_dict.value) == str(from_file.value) and "betta" in str(from_dict.value)
    with pytest.raises(sweep.StudyError, match=r"tolerance\.rtol = <object"):
        sweep.Study.from_dict(dict(doc, tolerance={"rtol": object()}))
    study = sweep.Study.from_dict(
        study={"title": "two beta", "kind": "grid"},
        scene={"mu0": 0.0, "mu": -5e3, "fd_star": 1e4},
        tolerance={"rtol": 1e-2, "cells": 24},
        axes={"beta": (1.5, 1.85)},
    )
    ds = sweep.run_study(study, workers=0, progress=False)
    assert ds.sizes["beta"] == 2 and int((ds.status == 0).sum()) == 2
    assert float(ds.max_s_theta.sel(beta=1.5)) == sweep.run_scene(study.scenes[0]).max_s_theta
    assert tomllib.loads(ds.attrs["study_toml"])["axes"]["beta"] == [1.5, 1.85]
