"""The tutorial's example data set (sweep/data/drying_bead.csv) is what docs/make_example_data.py
makes with the engine, says in its header that it is synthetic and from which parameters, ships as
package data, and reads as fit data."""

import importlib.util
import tomllib
from fnmatch import fnmatch
from importlib.resources import files

import numpy as np
from support import REPO

from sweep.analysis.fit import read_curve


def _maker():
    spec = importlib.util.spec_from_file_location("make_example_data", REPO / "docs" / "make_example_data.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_shipped_file_is_what_the_script_makes():
    mod = _maker()
    assert mod.OUT.read_text() == mod.example_csv(), "run python docs/make_example_data.py"


def test_header_says_synthetic_parameters_and_noise():
    mod = _maker()
    header = [ln for ln in mod.OUT.read_text().splitlines() if ln.startswith("#")]
    text = " ".join(header)
    assert "SYNTHETIC" in text and "not a measurement" in text
    for part in (
        f"a_d = {mod.A_D_MM:.2f} mm",
        f"RH {mod.RH * 100:g} %",
        f"{mod.RATE_MM_H:g} mm/h",
        f"omega_ratio = {mod.OMEGA_RATIO:g}",
        f"standard deviation {mod.NOISE_MM:g} mm",
        f"seed={mod.SEED}",
    ):
        assert part in text, part


def test_installed_path_reads_as_fit_data_with_the_stated_noise():
    path = files("sweep") / "data" / "drying_bead.csv"
    curve = read_curve(path)
    mod = _maker()
    assert curve.n == mod.TIMES_H.size and curve.trend == "drying"
    np.testing.assert_allclose(curve.t, mod.TIMES_H * 3600.0)
    # the dried plateau (after ~17 h at 0.25 mm/h): its scatter is the noise that was added
    plateau = curve.a[curve.t > 19 * 3600.0] * 1e3
    assert 0.3 * mod.NOISE_MM < plateau.std(ddof=1) < 3 * mod.NOISE_MM


def test_package_data_ships_it():
    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())
    globs = cfg["tool"]["setuptools"]["package-data"]["sweep"]
    assert any(fnmatch("data/drying_bead.csv", g) for g in globs)
