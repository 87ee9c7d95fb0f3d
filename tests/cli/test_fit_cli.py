"""`python -m sweep fit ...`, run as
real processes where the test says so: the issue's two interface lines with --json (SI values, unit
fields, the parameters recovered from engine data), --plot, one-line errors with exit 2 before any
work and nothing written, exit 3 when the fit ran but did not converge."""

import json
import subprocess
import sys

import numpy as np
import pytest
from support import REPO

from sweep.analysis.fit import fit
from sweep.cli import commands as cli
from sweep.scene import Scene, run_scene
from sweep.units import Scales, mu_from_rh

A_D, W, K0, RATE = 0.80e-3, 1.10e-4, 8.0e-20, 0.28e-3 / 3600
KEYS = ("params", "correlation", "rms", "solves", "wall_s", "status", "warnings")


def engine_csv(path, kind, seed, n=40):
    """A CSV (time [min], radius [mm]) from the engine at W, K0, A_D (and RATE for drying), with 0.5 %
    Gaussian noise; the lab mapping written out here (tau = Scales.tau, F_d* = rate / (a_d/tau))."""
    sc = Scales(a_d=A_D, k0=K0)
    tau = sc.tau(W)
    if kind == "swelling":
        scene = Scene(mu0=mu_from_rh(0.6, W), mu=0.0, omega_ratio=W)
    else:
        scene = Scene(mu0=0.0, mu=mu_from_rh(0.4, W), fd_star=RATE / sc.rate_scale(W), omega_ratio=W)
    r = run_scene(scene.replace(cells=48, rtol=1e-4))
    t = np.linspace(0.0, (1.2 * r["t99"] if kind == "swelling" else 1.3 * r["t_final"]) * tau, n)
    a = A_D * np.array(run_scene(scene.replace(cells=384, rtol=1e-7, times=tuple(t / tau)))["a_at"])
    a *= 1.0 + 0.005 * np.random.default_rng(seed).standard_normal(n)
    rows = "".join(f"{float(ti) / 60!r}, {float(ai) * 1e3!r}\n" for ti, ai in zip(t, a))
    path.write_text("time [min], radius [mm]\n" + rows)
    return path


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    d = tmp_path_factory.mktemp("fit")
    return {
        "swelling": engine_csv(d / "swelling.csv", "swelling", 1),
        "drying": engine_csv(d / "drying.csv", "drying", 2),
    }


def sweep_fit(*args):
    return subprocess.run(
        [sys.executable, "-m", "sweep", "fit", *map(str, args)], capture_output=True, text=True, cwd=REPO, timeout=300
    )


def strict_json(text):
    def bad(c):
        raise AssertionError(f"non-standard JSON constant {c}")

    return json.loads(text, parse_constant=bad)


def recovered(params, truth):
    for name, true in truth.items():
        p = params[name]
        assert 0 < p["stderr"] < 0.05 * true
        assert abs(p["value"] - true) < 3 * p["stderr"], (name, p, true)


def test_swelling_interface_line_in_a_real_process(data):
    """The issue's swelling line: exit 0, one JSON object with the contract keys, k0 in m^2 and
    omega_ratio in "1", both within 3 standard errors of the values the data were made with, and the
    same numbers as the Python function on the same file."""
    p = sweep_fit(
        data["swelling"], "--rh0", "60%", "--rh", "100%", "--fix", "a_d=0.80mm", "--free", "omega_ratio,k0", "--json"
    )
    assert p.returncode == 0, p.stderr
    r = strict_json(p.stdout)
    for k in KEYS:
        assert k in r, k
    assert r["status"] == "ok" and r["warnings"] == [] and r["solves"] > 0 and r["wall_s"] > 0
    assert {n: v["unit"] for n, v in r["params"].items()} == {"omega_ratio": "1", "k0": "m^2"}
    recovered(r["params"], {"omega_ratio": W, "k0": K0})
    c = r["correlation"]
    assert set(c) == {"omega_ratio", "k0"} and c["k0"]["k0"] == 1.0 and c["k0"]["omega_ratio"] == c["omega_ratio"]["k0"]
    assert r["rms_unit"] == "m" and 0 < r["rms"] < 1e-4  # SI: metres (noise ~ 0.02 mm)
    assert r["experiments"][0]["rms_data_unit"] == pytest.approx(r["rms"] * 1e3, rel=1e-12)  # mm, as in the file
    assert r["fixed"] == {"a_d": {"value": 0.0008, "unit": "m"}}
    py = fit([data["swelling"]], "omega_ratio,k0", {"a_d": "0.80mm"}, conditions={"rh0": "60%", "rh": "100%"})
    assert r["params"]["k0"]["value"] == py.values["k0"] and r["params"]["k0"]["stderr"] == py.stderr["k0"]


def test_drying_interface_line_with_plot_in_a_real_process(data, tmp_path):
    """The issue's drying line (evaporation-limited, from water into RH 40 %) with --plot: exit 0,
    drying_rate in m/s within 3 standard errors of 0.28 mm/h, omega_ratio too, and a PNG written."""
    out = tmp_path / "fit.png"
    p = sweep_fit(
        data["drying"],
        "--rh0",
        "100%",
        "--rh",
        "40%",
        "--fix",
        "a_d=0.80mm",
        "--free",
        "omega_ratio,drying_rate",
        "--json",
        "--plot",
        out,
    )
    assert p.returncode == 0, p.stderr
    r = strict_json(p.stdout)
    assert r["status"] == "ok" and r["warnings"] == []
    assert r["params"]["drying_rate"]["unit"] == "m/s"
    recovered(r["params"], {"omega_ratio": W, "drying_rate": RATE})
    assert r["experiments"][0]["kind"] == "drying"
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10000
    assert f"wrote {out}" in p.stderr


@pytest.mark.parametrize(
    "args, expected",
    [
        (
            ["--free", "omega_ratio,kappa", "--fix", "a_d=0.80s"],
            ["'kappa' is not a parameter", "allowed: omega_ratio, k0"],
        ),
        (
            ["BAD", "--free", "omega_ratio,k0", "--fix", "a_d=0.80mm"],
            ["bad.csv line 5, column 1 (time [min])", "increase strictly"],
        ),
    ],
)
def test_bad_input_in_a_real_process_one_line_exit_2_nothing_written(data, tmp_path, args, expected):
    """One line on stderr naming what is wrong and what is allowed (for data: file, line, column),
    exit 2, no traceback, no output, the --plot file not created.  (The other messages: in-process below.)"""
    bad = tmp_path / "bad.csv"
    bad.write_text("time [min], radius [mm]\n0, 1\n1, 2\n3, 3\n2, 4\n4, 5\n")
    out = tmp_path / "fit.png"
    argv = [bad if a == "BAD" else a for a in args]
    files = [] if "BAD" in args else [data["swelling"]]
    p = sweep_fit(*files, *argv, "--plot", out)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m sweep fit: error: ") and "Traceback" not in p.stderr
    for piece in expected:
        assert piece in lines[0], (piece, lines[0])
    assert p.stdout == "" and not out.exists()


def run_main(capsys, argv):
    rc = cli.main(["fit", *map(str, argv)])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["--free", "omega_ratio,k0", "--fix", "a_d=0.80mm", "--fix", "k0=8e-20m^2"], ["k0 is both free", "fixed"]),
        (["--free", "omega_ratio,k0", "--a-d", "0.80mm", "--fix", "a_d=0.8mm"], ["--a-d and --fix a_d", "once"]),
        (["--free", "omega_ratio,k0", "--fix", "zeta=1"], ["'zeta' is not a parameter"]),
        (["--free", "omega_ratio,k0", "--fix", "a_d=0.80s"], ["--fix a_d", "'0.80s' is a time, not a length"]),
        (
            ["--free", "omega_ratio,k0", "--fix", "a_d=0.80mm", "--fix", "drying_rate=1mm/h", "--fix", "fd_star=40"],
            ["drying_rate and fd_star", "one of them"],
        ),
        (["--free", "omega_ratio,k0", "--fix", "a_d"], ["give NAME=VALUE"]),
        (["--free", "omega_ratio,k0", "--a-d", "0.80mm", "--k0", "8e-20 m"], ["--k0", "a length, not an area"]),
        (
            ["--free", "omega_ratio,k0", "--a-d", "0.80mm", "--rh0", "100%", "--rh", "40%"],
            ["the radius grows", "drying"],
        ),
        (["--free", "omega_ratio,k0", "--a-d", "0.80mm", "--rh0", "60%", "--mu0", "-4000"], ["exclude each other"]),
        (["--free", "omega_ratio,k0", "--a-d", "0.80mm", "--kind", "wetting"], ["--kind", "swelling, drying"]),
        (["--free", "omega_ratio,k0", "--a-d", "0.80mm", "--plot", "NODIR/fit.png"], ["--plot", "does not exist"]),
        (["--free", "omega_ratio,k0", "--a-d", "0.80mm", "--plot", "fit.txt"], ["--plot", ".png"]),
        (["--free", "omega_ratio,k0", "--a-d", "0.80mm", "--cells", "2.5"], ["--cells", "whole number"]),
        (
            ["--free", "omega_ratio,k0", "--a-d", "0.80mm", "--temperature", "20 m"],
            ["--temperature", "not a temperature"],
        ),
        (["--free", "omega_ratio,k0", "--a-d", "0.80mm", "--start", "chi=0.3"], ["--start chi", "not free"]),
        (["--free", "omega_ratio,k0", "--a-d", "0.80mm", "--bogus"], ["unknown option --bogus"]),
    ],
)
def test_bad_options_one_line_exit_2(data, tmp_path, capsys, monkeypatch, argv, expected):
    monkeypatch.chdir(tmp_path)
    rc, out, err = run_main(capsys, [data["swelling"], *argv])
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("python -m sweep fit: error: ")
    for piece in expected:
        assert piece in lines[0], (piece, lines[0])


def test_missing_file_and_an_existing_plot_not_overwritten(data, tmp_path, capsys):
    out = tmp_path / "fit.png"
    out.write_bytes(b"old")
    rc, _, err = run_main(
        capsys, [data["swelling"], tmp_path / "nope.csv", "--free", "omega_ratio,k0", "--a-d", "0.80mm", "--plot", out]
    )
    assert rc == 2 and "nope.csv: no such file" in err and out.read_bytes() == b"old"


def test_missing_free_is_one_line_exit_2(data, capsys):
    assert cli.main(["fit", str(data["swelling"]), "--a-d", "0.80mm"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("python -m sweep fit: error: ") and "--free" in err[0]


def test_not_converged_is_exit_3_with_the_last_point(data, capsys):
    """A solve budget too small to converge: the work ran but did not succeed, exit 3, status
    not_converged in the JSON and a warning saying so."""
    rc, out, _ = run_main(
        capsys, [data["swelling"], "--free", "omega_ratio,k0", "--a-d", "0.80mm", "--max-solves", "8", "--json"]
    )
    r = strict_json(out)
    assert rc == 3 and r["status"] == "not_converged" and any("not converged" in w for w in r["warnings"])
    assert r["params"]["k0"]["value"] > 0


def test_text_output_in_lab_units(data, capsys):
    """Without --json: a table with the values in lab units (drying rate in mm/h) and the RMS in the
    data's unit."""
    rc, out, _ = run_main(
        capsys, [data["drying"], "--rh", "40%", "--free", "omega_ratio,drying_rate", "--a-d", "0.80mm"]
    )
    assert rc == 0
    row = next(line for line in out.splitlines() if line.startswith("drying_rate"))
    assert row.split()[-1] == "mm/h" and float(row.split()[1]) == pytest.approx(0.28, rel=0.01)
    assert "mm (radius" in out and "correlation" in out


def test_a_failed_scene_is_exit_3_with_its_message(data, capsys, monkeypatch):
    """A scene that fails (here: made to report max_steps) where no other step is possible: the fit
    ran but failed, exit 3, status failed with the scene's message, no plot."""
    from sweep.analysis import fit as fit_mod

    def failing(scene):
        return {
            "status_code": 2,
            "status": "max_steps",
            "message": "step budget exhausted",
            "a_at": [None] * len(scene.times),
        }

    monkeypatch.setattr(fit_mod, "_run_scene", failing)
    rc, out, err = run_main(capsys, [data["swelling"], "--free", "omega_ratio,k0", "--a-d", "0.80mm", "--json"])
    r = strict_json(out)
    assert rc == 3 and r["status"] == "failed" and "max_steps" in r["message"]
    assert r["params"]["k0"]["value"] is None and r["params"]["k0"]["unit"] == "m^2" and r["correlation"] == {}
    assert "the fit failed" in err
