"""`gelsweep critical|scene` (the lab-unit options and the critical command, run as
real processes where the test says so): the JSON contract, one-line errors with exit 2 before any
work, exit 3 when the query ran but failed."""

import json
import subprocess
import sys

import pytest
from support import REPO

from sweep import meta
from sweep import scene as scene_mod
from sweep.analysis import critical
from sweep.analysis.critical import critical_rate
from sweep.cli import commands as cli
from sweep.scene import Scene
from sweep.units import LAB_UNITS, Scales

CONTRACT = (
    "verdict",
    "critical_fd_star",
    "critical_fd_star_err",
    "critical_rate_mm_h",
    "critical_rate_mm_h_err",
    "solves",
    "wall_s",
    "fracture_stress_pa",
    "stress_scale_pa",
    "max_s_theta_qs",
    "max_s_theta_free",
    "tau_s",
    "message",
)


def lab(*args):
    return subprocess.run(
        [sys.executable, "-m", "sweep", *map(str, args)], capture_output=True, text=True, cwd=REPO, timeout=300
    )


def strict_json(text):
    def bad(c):
        raise AssertionError(f"non-standard JSON constant {c}")

    return json.loads(text, parse_constant=bad)


def test_critical_json_contract_in_a_real_process():
    """One JSON object with the contract keys; the same answer as the Python function."""
    p = lab(
        "critical",
        "--fracture-stress",
        "100kPa",
        "--json",
        "--a-d",
        "0.76mm",
        "--omega-ratio",
        "1.09e-4",
        "--rtol",
        "1e-2",
    )
    assert p.returncode == 0, p.stderr
    r = strict_json(p.stdout)
    for k in CONTRACT:
        assert k in r, k
    assert r["verdict"] == "critical" and r["solves"] > 0
    py = critical_rate(Scene(omega_ratio=1.09e-4, rtol=1e-2), "100 kPa", Scales(a_d="0.76 mm"))
    assert r["critical_fd_star"] == py["critical_fd_star"]  # full precision through JSON
    assert r["critical_rate_mm_h"] == py["critical_rate_mm_h"]
    assert r["critical_rate_mm_h_err"] == py["critical_rate_mm_h_err"] > 0
    assert r["scene"]["omega_ratio"] == 1.09e-4 and r["scales"]["a_d"] == pytest.approx(7.6e-4, rel=1e-15)


def test_scene_with_lab_units_reports_fd_star_tau_and_every_twin_in_a_real_process():
    """The issue's contract: --a-d 0.76mm --drying-rate 0.284mm/h --omega-ratio 1.09e-4 --json gives
    fd_star (computed, ~50.5), tau_s, and the SI and lab twins of every observable with a twin kind."""
    p = lab(
        "scene",
        "--a-d",
        "0.76 mm",
        "--drying-rate",
        "0.284mm/h",
        "--omega-ratio",
        "1.09e-4",
        "--json",
        "--rtol",
        "1e-2",
    )
    assert p.returncode == 0, p.stderr
    r = strict_json(p.stdout)
    assert r["fd_star"] == pytest.approx(50.5, rel=2e-3)
    assert r["fd_initial"] == pytest.approx(r["fd_star"], rel=1e-12)  # the scene ran at that limit
    assert r["tau_s"] == pytest.approx(4.9e5, rel=0.01)
    twinned = [k for k, v in meta.OBSERVABLES.items() if v.twin and k in r]
    assert {"max_s_theta", "t_crossover", "a_eq", "fd_max"} <= set(twinned)
    for k in twinned:
        for suffix, _ in LAB_UNITS[meta.OBSERVABLES[k].twin]:
            assert k + suffix in r, k + suffix
    assert r["a0_mm"] == pytest.approx(6.42 * 0.76, rel=1e-3)  # the paper's "fully swollen 6.4 a_d"
    # the flux runs at the limit, and above it only within the re-engagement rule of kernels/solve.py
    # (a free step switches back to CAPPED once c = F_free - F_d* exceeds tol F_d*, tol <= rtol):
    # measured 3.1e-9 relative above the limit on this scene
    assert 0.284 * (1 - 1e-12) <= r["fd_max_mm_h"] <= 0.284 * (1 + 1e-2)
    assert 10 < r["t_crossover_h"] < 20


def run_main(capsys, argv):
    rc = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize(
    "argv, names",
    [
        (["critical", "--fracture-stress", "100mm"], ["--fracture-stress", "'100mm' is a length, not a stress"]),
        (["critical", "--fracture-stress", "100"], ["--fracture-stress", "no unit"]),
        (["critical", "--fracture-stress", "-5kPa"], ["--fracture-stress", "finite and > 0"]),
        (["critical", "--fracture-stress", "1MPa", "--a-d", "5s"], ["--a-d", "'5s' is a time, not a length"]),
        (["critical", "--fracture-stress", "1MPa", "--a-d", "0.76"], ["--a-d", "no unit"]),
        (["critical", "--fracture-stress", "1MPa", "--fd-star", "1e3"], ["--fd-star", "searches"]),
        (["critical", "--fracture-stress", "1MPa", "--mu0", "-5e3", "--mu", "0"], ["drying scene"]),
        (["critical", "--fracture-stress", "1MPa", "--rh", "40"], ["--rh", "above 100 %"]),
        (["critical", "--fracture-stress", "1MPa", "--rh", "40%", "--mu", "-3e3"], ["--rh and --mu exclude"]),
        (["critical", "--fracture-stress", "1MPa", "--temperature", "20 mm"], ["--temperature", "not a temperature"]),
        (["scene", "--drying-rate", "0.3mm/h"], ["--drying-rate needs the dry radius"]),
        (["scene", "--drying-rate", "0.3mm", "--a-d", "1mm"], ["--drying-rate", "not a drying rate"]),
        (["scene", "--drying-rate", "0.3mm/h", "--a-d", "1mm", "--fd-star", "10"], ["--drying-rate and --fd-star"]),
        (["scene", "--a-swollen", "-4mm"], ["--a-swollen", "finite and > 0"]),
        (["scene", "--rh", "1e-300"], ["--rh 1e-300", "mu", "[-1e6, 0]"]),
        (["scene", "--beta", "7", "--a-d", "1mm"], ["beta", "[0, 4]"]),
    ],
)
def test_bad_input_exit_2_one_line_before_any_work(capsys, monkeypatch, argv, names):
    def must_not_run(*a, **k):
        raise AssertionError("a scene was solved despite bad input")

    monkeypatch.setattr(scene_mod, "run_scene", must_not_run)
    monkeypatch.setattr(critical, "run_scene", must_not_run)
    rc, out, err = run_main(capsys, argv)
    assert rc == 2
    assert out == ""
    assert err.count("\n") == 1 and err.startswith(f"gelsweep {argv[0]}: error: ")
    for n in names:
        assert n in err, (n, err)


def test_wrong_dimension_in_a_real_process_has_no_traceback():
    p = lab("critical", "--fracture-stress", "100 mm/h", "--json")
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.strip().splitlines() == [
        "gelsweep critical: error: --fracture-stress: '100 mm/h' is a drying rate (length per time), "
        "not a stress; give a stress with its unit, e.g. '100 kPa'"
    ]


def test_edge_verdicts_and_table_output(capsys):
    rc, out, err = run_main(capsys, ["critical", "--fracture-stress", "1kPa", "--rtol", "1e-2"])
    assert rc == 0, err
    assert out.splitlines()[0].split() == ["verdict", "cracks-at-any-rate"]
    assert "any drying rate" in out
    rc, out, err = run_main(capsys, ["critical", "--fracture-stress", "2 MPa", "--rtol", "1e-2", "--json"])
    assert rc == 0, err
    assert strict_json(out)["verdict"] == "never-cracks"


def test_a_query_that_ran_but_failed_exits_3(capsys, monkeypatch):
    """Exit-status policy: 3 = the work ran but did not give an answer (here: no bracket below
    FD_MAX), with the result printed."""
    monkeypatch.setattr(critical, "FD_MAX", 1e2)
    rc, out, err = run_main(capsys, ["critical", "--fracture-stress", "100kPa", "--rtol", "1e-2", "--json"])
    assert rc == 3
    r = strict_json(out)
    assert r["verdict"] == "failed" and "no bracket" in r["message"]


def test_lab_options_are_equivalent_to_dimensionless_ones(capsys):
    """--rh 40% equals --mu ln(0.4)/w, --drying-rate equals --fd-star of the converted value, and
    --a-swollen gives a_d = a_swollen / a_eq(0): the same scene, bit for bit."""
    import math

    w = 1.09e-4
    common = ["--omega-ratio", str(w), "--cells", "24", "--rtol", "1e-2", "--json"]
    rc, out, _ = run_main(capsys, ["scene", "--rh", "40%", "--a-d", "0.76mm", "--drying-rate", "2mm/h", *common])
    assert rc == 0
    lab_r = strict_json(out)
    fd = Scales(a_d=7.6e-4).fd_star("2 mm/h", w)
    rc, out, _ = run_main(capsys, ["scene", "--mu", repr(math.log(0.4) / w), "--fd-star", repr(fd), *common])
    assert rc == 0
    plain = strict_json(out)
    for k in ("max_s_theta", "t_crossover", "a_eq", "a0"):
        assert lab_r[k] == plain[k], k
    assert "tau_s" not in plain  # dimensionless use is unchanged
    rc, out, _ = run_main(capsys, ["scene", "--a-swollen", f"{6.4 * 0.76}mm", "--fd-star", "1e3", *common])
    r = strict_json(out)
    assert r["a_d_mm"] == pytest.approx(6.4 * 0.76 / r["a0"], rel=1e-14)
    assert r["a0_mm"] == pytest.approx(6.4 * 0.76, rel=1e-14)
