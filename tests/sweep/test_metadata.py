"""Metadata of a result file (issue #9, item 11), specified on a real file written by `sweep run`.

- every numeric variable has CF `units` ("1" when dimensionless), strings have none;
- a `long_name` says what the quantity is, never its units; a dimensionless value states its
  scale (", scaled by <scale>"), its dimensional twin (`*_pa`, `*_s`, `*_m`, `*_m_s`) drops it
  and carries the twin's units: the two never contradict each other;
- `paper_equation` only on physical quantities, not on bookkeeping or numerics;
- `message` is set for every scene (ok ones too) and no attribute claims otherwise;
- free drying: the `fd_star` coordinate is finite (a stand-in value, 10x beyond the finite
  ones), the boolean coordinate `free_drying` flags it, `ds.sel(fd_star=...)` works for finite
  values and `ds.isel(fd_star=ds.free_drying)` selects free drying;
- plain xarray `.plot()` works on every numeric variable (strings cannot be plotted by xarray);
- a CF checker (cfchecker, when installed: it needs the udunits C library) finds no error.
"""

import math
import shutil
import subprocess

import matplotlib
import numpy as np
import pytest
from support import open_result, write_study

from sweep import meta
from sweep.cli import commands as cli
from sweep.pipeline.result import free_drying_standin

matplotlib.use("Agg")

NUMERICS = ("rtol", "cells", "method", "grid", "resolved", "max_s_theta_err", "t_crossover_err", "t99_err")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    """A 3 x 2 fracture-map study with free drying and scales, through the real `run` command."""
    work = tmp_path_factory.mktemp("meta")
    study = write_study(work / "meta.toml", axes="fd_star = [1e4, 1e5, inf]\nbeta = [1.5, 1.85]")
    out = work / "meta.nc"
    assert cli.main(["run", str(study), "--out", str(out), "--workers", "0", "--quiet"]) == 0
    return out, open_result(out)


def all_variables(ds):
    return list(ds.data_vars.items()) + list(ds.coords.items())


def test_units_on_every_numeric_variable_and_none_on_strings(result):
    _, ds = result
    for name, v in all_variables(ds):
        if v.dtype == object:
            assert "units" not in v.attrs, name
        else:
            assert v.attrs.get("units"), name


def test_long_names_hold_no_units(result):
    _, ds = result
    for name, v in all_variables(ds):
        ln = v.attrs["long_name"]
        assert "[" not in ln and "units" not in ln, (name, ln)
        if v.attrs.get("units") not in (None, "1"):
            assert not ln.endswith(v.attrs["units"]), (name, ln)


def test_dimensional_twins_agree_with_their_units(result):
    _, ds = result
    twins = 0
    for name, v in ds.data_vars.items():
        base, kind = meta.twin_base(name)
        if base is None:
            continue
        twins += 1
        scaled = ds[base].attrs["long_name"]
        assert ds[base].attrs["units"] == "1"
        assert scaled == f"{v.attrs['long_name']}, scaled by {meta.TWIN_SCALE[kind]}", name
        assert v.attrs["units"] == meta.TWIN[kind][1] and "scaled" not in v.attrs["long_name"], name
    assert twins >= 15  # lengths, times, stresses and fluxes of the default observables


def test_paper_equation_only_on_physical_quantities(result):
    _, ds = result
    for name in list(meta.BOOKKEEPING) + list(NUMERICS):
        if name in ds.variables:
            assert "paper_equation" not in ds[name].attrs, name
    assert ds.max_s_theta.attrs["paper_equation"] == "eq:sigprime; ss:fracture"
    assert "paper_equation" not in ds.max_s_theta_err_pa.attrs


def test_message_is_set_for_ok_scenes_and_documented_so(result):
    _, ds = result
    ok = ds.status.values == 0
    assert ok.all() and all(m for m in ds.message.values[ok])
    assert "empty" not in " ".join(str(a) for a in ds.message.attrs.values())


def test_free_drying_is_a_flagged_finite_coordinate(result):
    _, ds = result
    assert np.isfinite(ds.fd_star.values).all()
    assert ds.free_drying.dtype == bool and list(ds.free_drying.values) == [False, False, True]
    standin = ds.attrs["free_drying_fd_star"]
    assert ds.fd_star.values[-1] == standin == free_drying_standin([1e4, 1e5, math.inf]) == 1e8
    assert float(ds.max_s_theta.sel(fd_star=1e4, beta=1.5)) < 10.0  # finite values select as before
    free = ds.isel(fd_star=ds.free_drying)
    assert free.sizes["fd_star"] == 1 and bool(free.free_drying.all())
    # free drying: the surface maximum at t = 0+, (a0**2 - 1)/J_s(a0), on any grid; never limited
    np.testing.assert_allclose(free.max_s_theta.values, 28.7407, atol=1e-4)
    assert np.isnan(free.t_crossover.values).all()


def test_free_drying_stand_in_rule():
    assert free_drying_standin([1e1, 1e7, math.inf]) == 1e8  # the shipped studies: all 1e8
    assert free_drying_standin([1e4, 5e8, math.inf]) == 1e10  # >= 10x the largest finite value
    assert free_drying_standin([math.inf]) == 1e8


def test_fixed_free_drying_is_a_flagged_scalar(tmp_path):
    study = write_study(tmp_path / "beta.toml", axes="beta = [1.5, 1.85]", kind="grid")
    out = tmp_path / "beta.nc"
    assert cli.main(["run", str(study), "--out", str(out), "--workers", "0", "--quiet"]) == 0
    ds = open_result(out)
    assert ds.fd_star.ndim == 0 and math.isinf(float(ds.fd_star)) and bool(ds.free_drying)
    ds.max_s_theta.plot()  # a scalar inf coordinate only goes into the title


def test_plain_xarray_plot_of_every_numeric_variable(result):
    import matplotlib.pyplot as plt

    _, ds = result
    plotted = []
    for name, v in all_variables(ds):
        if v.dtype == object or v.ndim == 0:
            continue  # strings cannot be plotted by xarray; scalars have nothing to plot
        v.plot()
        plt.close("all")
        plotted.append(name)
    assert "max_s_theta_pa" in plotted and "fd_star" in plotted and len(plotted) >= 40


CF_TABLE = '<?xml version="1.0"?>\n<table><version_number>0</version_number>{}</table>\n'


@pytest.mark.skipif(shutil.which("cfchecks") is None, reason="cfchecker is not installed (needs libudunits2)")
def test_cf_checker_finds_no_error(result, tmp_path):
    path, _ = result
    # the checker downloads its tables; offline, empty ones do (the file uses no standard_name)
    (tmp_path / "names.xml").write_text(CF_TABLE.format("<last_modified>none</last_modified>"))
    (tmp_path / "areas.xml").write_text(CF_TABLE.format("<date>none</date>"))
    r = subprocess.run(
        [
            "cfchecks",
            "-v",
            "1.8",
            "-s",
            str(tmp_path / "names.xml"),
            "-a",
            str(tmp_path / "areas.xml"),
            "-r",
            str(tmp_path / "areas.xml"),
            str(path),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "ERRORS detected: 0" in r.stdout and "WARNINGS given: 0" in r.stdout, r.stdout[-3000:]
