"""The fracture map, redone (issue #11): critical-rate curves by root finding in the study's dataset.

Specified here, on a small fracture-map study (3 beta x 4 F_d* + free drying, rtol 1e-2, the
grid ladder so that every value has an error estimate) run through the real CLI in its own
process, with three fracture stresses: 3 kPa (below the quasi-static maximum, 6.7 kPa for this
material), 30 kPa (in range) and 1 MPa (above the free-drying maximum, 501 kPa):

- "The new map's critical curves agree with `critical` run point by point": every
  (beta, fracture stress) of the dataset is bit for bit what sweep.analysis.critical.critical_rate returns
  for that scene and stress in a fresh memo (same inputs, same numbers), and within the error bars
  of a more accurate critical_rate;
- the critical F_d* lies between the grid's F_d* whose max stresses straddle the fracture stress;
- out-of-range stresses have their verdicts (cracks-at-any-rate, never-cracks) and NaN rates;
- the mm/h and m/s twins and the drying time at the critical rate follow from the scales;
- the grid's solved scenes seed the memo (one solve fewer per row), failed ones do not;
- the plot is written and its kind recognised, also for a result file without critical variables
  (written before this issue); the shipped study spans beta 1.5-1.85 with its three references.
"""

import math
import subprocess
import tomllib

import numpy as np
import pytest
from support import REPO, open_result, sweep_cmd, write_study

from sweep import meta
from sweep.analysis import fracture
from sweep.analysis.critical import clear_memo, critical_rate
from sweep.pipeline.result import write_atomic
from sweep.pipeline.study import load_study
from sweep.scene import run_scene
from sweep.units import Scales

STRESSES = (3e3, 3e4, 1e6)
BETAS = (1.5, 1.7, 1.85)
AXES = f"fd_star = [1e2, 1e3, 1e4, 1e5, inf]\nbeta = {list(BETAS)}"


def small_study(path, stresses=STRESSES):
    p = write_study(path, axes=AXES, cells=None)
    p.write_text(p.read_text().replace("stresses_pa = [1e4, 1e5]", f"stresses_pa = {list(stresses)}"))
    return p


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """(study, dataset, path): the small study run by `python -m sweep run` in its own process."""
    work = tmp_path_factory.mktemp("fmap")
    path = small_study(work / "fmap.toml")
    out = work / "fmap.nc"
    r = subprocess.run(
        sweep_cmd("run", path, "--out", out, "--workers", "0", "--quiet"),
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    return load_study(path), open_result(out), out


def scene_of(study, beta):
    return study.scenes[0].replace(beta=beta)


def scales_of(study):
    return Scales(**{k: v for k, v in study.scales.items()})


def test_critical_curves_are_critical_rate_point_by_point(run):
    """Same scene, same fracture stress, same rtol: the same numbers, bit for bit, from a fresh memo
    (this process never saw the run's scenes: the run had its own)."""
    study, ds, _ = run
    assert ds.critical_fd_star.dims == ("beta", "fracture_stress")
    assert list(ds.fracture_stress.values) == list(STRESSES)
    clear_memo()
    for b in BETAS:
        for s in STRESSES:
            r = critical_rate(scene_of(study, b), f"{s!r} Pa", scales_of(study))
            at = ds.sel(beta=b, fracture_stress=s)
            assert meta.CRITICAL["critical_verdict"].flags[int(at.critical_verdict)][1] == r["verdict"]
            assert str(at.critical_message.values) == r["message"]
            for k in fracture.FLOAT_KEYS:
                got = float(at[k])
                if r[k] is None:
                    assert math.isnan(got), (b, s, k)
                else:
                    assert got == r[k], (b, s, k, got, r[k])
            assert float(at.quasi_static_max_s_theta) == r["max_s_theta_qs"]


def test_critical_curves_agree_with_a_more_accurate_critical_rate_within_their_error_bars(run):
    """The map at rtol 1e-2 and critical_rate at rtol 2e-3: the difference is inside the two error
    bars, which are finite and under 2 % of F_d* (so the check has teeth)."""
    study, ds, _ = run
    for b in BETAS:
        fine = critical_rate(scene_of(study, b), "30 kPa", scales_of(study), rtol=2e-3)
        at = ds.sel(beta=b, fracture_stress=3e4)
        fc, err = float(at.critical_fd_star), float(at.critical_fd_star_err)
        assert 0 < err < 0.02 * fc
        assert abs(fc - fine["critical_fd_star"]) <= err + fine["critical_fd_star_err"]


def test_critical_fd_star_lies_between_the_grid_points_that_straddle_the_fracture_stress(run):
    """The grid's own forward scenes: below the fracture stress at the grid F_d* under the critical one,
    above it at the grid F_d* over it.  And the critical F_d* rises with beta (k = phi/(1-phi)**beta:
    a larger beta drains the gel faster, so it tolerates faster drying)."""
    _, ds, _ = run
    grid = ds.isel(fd_star=~ds.free_drying.values)
    fcs = []
    for b in BETAS:
        fc = float(ds.critical_fd_star.sel(beta=b, fracture_stress=3e4))
        fd = grid.fd_star.values
        s = grid.max_s_theta_pa.sel(beta=b).values
        assert 1e2 < fc < 1e5
        assert (s[fd < fc] < 3e4).all() and (s[fd > fc] > 3e4).all(), (b, fc, s)
        fcs.append(fc)
    assert fcs == sorted(fcs) and fcs[0] < fcs[-1]


def test_out_of_range_stresses_have_their_verdicts_and_no_rate(run):
    _, ds, _ = run
    words = dict(meta.CRITICAL["critical_verdict"].flags)
    qs = ds.quasi_static_max_s_theta_pa.values
    free = ds.max_s_theta_pa.isel(fd_star=ds.free_drying.values).values.ravel()
    assert (qs > 3e3).all() and (free < 1e6).all()  # the stresses are out of range indeed
    for s, verdict, phrase in (
        (3e3, "cracks-at-any-rate", "cracks at any drying rate"),
        (1e6, "never-cracks", "never cracks by drying"),
    ):
        at = ds.sel(fracture_stress=s)
        assert [words[int(v)] for v in at.critical_verdict.values] == [verdict] * len(BETAS)
        assert all(phrase in str(m) for m in at.critical_message.values)
        for k in fracture.FLOAT_KEYS + ("critical_t99", "critical_t99_h"):
            assert np.isnan(at[k].values).all(), (s, k)
    assert [words[int(v)] for v in ds.critical_verdict.sel(fracture_stress=3e4).values] == ["critical"] * 3
    assert ds.attrs["failed_critical_points"] == 0 and ds.attrs["critical_points"] == 9


def test_lab_unit_twins_and_the_drying_time_at_the_critical_rate(run):
    """critical_rate_mm_h = F_d* a_d/tau 3.6e6 (the file's own scales), m/s alike, errors alike;
    critical_t99 is run_scene's t99 at the critical F_d*, in hours t99 tau/3600."""
    study, ds, _ = run
    a_d, tau = ds.attrs["scale_a_d"], float(ds.tau)
    c = ds.sel(fracture_stress=3e4)
    np.testing.assert_allclose(c.critical_rate_mm_h, c.critical_fd_star * a_d / tau * 3.6e6, rtol=1e-14)
    np.testing.assert_allclose(c.critical_rate_m_s, c.critical_fd_star * a_d / tau, rtol=1e-14)
    np.testing.assert_allclose(c.critical_rate_mm_h_err, c.critical_fd_star_err * a_d / tau * 3.6e6, rtol=1e-14)
    np.testing.assert_allclose(c.critical_t99_h, c.critical_t99 * tau / 3600.0, rtol=1e-14)
    fc = float(c.critical_fd_star.sel(beta=1.5))
    assert float(c.critical_t99.sel(beta=1.5)) == run_scene(scene_of(study, 1.5).replace(fd_star=fc))["t99"]


def test_the_grid_seeds_the_memo_and_failed_scenes_are_not_seeded(run):
    """Seeding each row with its free-drying scene saves exactly one solve per row and changes no number;
    a failed record is not seeded (the search solves that scene itself and is not misled by it)."""
    study, ds, _ = run
    free = [i for i, s in enumerate(study.scenes) if math.isinf(s.fd_star)]
    records = {i: run_scene(study.scenes[i]) for i in free}
    clear_memo()
    plain = fracture.critical_curves(study)
    clear_memo()
    seeded = fracture.critical_curves(study, records)
    clear_memo()
    failed = fracture.critical_curves(
        study, {i: {"status_code": -1, "status": "exception", "message": "lost"} for i in free}
    )
    n_plain, n_seeded = int(plain.critical_solves.sum()), int(seeded.critical_solves.sum())
    assert n_seeded == n_plain - len(BETAS)
    assert int(failed.critical_solves.sum()) == n_plain
    for other in (seeded, failed):
        for k in fracture.FLOAT_KEYS:
            np.testing.assert_array_equal(other[k].values, plain[k].values)
        np.testing.assert_array_equal(other.critical_verdict.values, plain.critical_verdict.values)
    np.testing.assert_array_equal(plain.critical_fd_star.values, ds.critical_fd_star.values)


def test_row_tasks_run_on_dask_workers_with_the_same_numbers(run):
    """The tasks pickle (they carry their seeds; nothing else is needed where they run) and
    client_map on a dask cluster gives the numbers of the in-process map."""
    import pickle

    from distributed import Client, LocalCluster

    study, ds, _ = run
    task = (scene_of(study, 1.5), [3e4], Scales(a_d=0.76e-3).as_dict(), [])
    assert pickle.loads(pickle.dumps(task)) == task
    with (
        LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        clear_memo()
        curves = fracture.critical_curves(study, map_fn=fracture.client_map(client))
    for k in fracture.FLOAT_KEYS:
        np.testing.assert_array_equal(curves[k].values, ds[k].values)


def plot(src, out):
    return subprocess.run(sweep_cmd("plot", src, "--out", out), cwd=REPO, capture_output=True, text=True, timeout=120)


def test_the_map_is_plotted_through_the_cli(run, tmp_path):
    _, ds, path = run
    assert ds.attrs["plot_kind"] == "fracture_map"
    r = plot(path, tmp_path / "map.png")
    assert r.returncode == 0 and r.stderr.strip() == f"wrote {tmp_path / 'map.png'}", r.stderr
    assert (tmp_path / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_result_without_critical_variables_still_plots(run, tmp_path):
    """A fracture map written before issue #11 (no fracture_stress dimension, no critical_* variables)."""
    _, ds, _ = run
    old = ds.drop_dims("fracture_stress").drop_vars(["quasi_static_max_s_theta", "quasi_static_max_s_theta_pa"])
    assert not any(v.startswith("critical") for v in old.variables)
    write_atomic(old, tmp_path / "old.nc")
    r = plot(tmp_path / "old.nc", tmp_path / "old.png")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "old.png").stat().st_size > 10000


def test_metadata_of_the_new_variables(run):
    _, ds, _ = run
    for name in meta.CRITICAL:
        v = ds[name]
        if v.dtype == object:
            assert "units" not in v.attrs, name
        else:
            assert v.attrs["units"] == meta.CRITICAL[name].units, name
        assert v.attrs["long_name"], name
    assert ds.critical_rate_mm_h.attrs["units"] == "mm h-1"
    assert ds.critical_verdict.attrs["flag_meanings"] == "critical cracks-at-any-rate never-cracks failed"
    for ref in ("Tokita", "Grattoni", "Engelsberg", "Gong", "Bertrand"):
        assert ref in ds.attrs["references"], ref


def test_shipped_study_spans_the_literature_beta_range():
    """At least 15 beta values from 1.5 to 1.85 including the three literature values, 1e1..1e7 at 6 per
    decade plus free drying, and a fracture stress out of the reachable range; the header names the
    three references and states the scene count."""
    path = REPO / "studies" / "fracture_map.toml"
    st = load_study(path)
    beta = st.axes["beta"]
    assert len(beta) >= 15 and min(beta) == 1.5 and max(beta) == 1.85 and {1.5, 1.75, 1.85} <= set(beta)
    fd = st.axes["fd_star"]
    assert min(fd) == 1e1 and max(f for f in fd if math.isfinite(f)) == 1e7 and math.inf in fd
    assert len(fd) == 6 * 6 + 1 + 1
    assert max(st.fracture["stresses_pa"]) >= 1e6
    text = path.read_text()
    for ref in ("Tokita", "Grattoni", "Engelsberg"):
        assert ref in text
    assert f"{len(fd)} x {len(beta)} = {len(st.scenes)} scenes" in text
    assert tomllib.loads(text)["study"]["kind"] == "fracture_map"
