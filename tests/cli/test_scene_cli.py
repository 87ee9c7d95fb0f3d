"""`python -m sweep scene`: argument parsing, errors, JSON output."""
import json
import math
import subprocess

import pytest

from sweep import cli
from sweep import scene as scene_mod
from sweep.testing import REPO, sweep_cmd

FAST = ["--fd-star", "1e4", "--cells", "24", "--rtol", "1e-2"]


def run_main(capsys, argv):
    rc = cli.main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def strict_json(text):
    def bad(c):
        raise AssertionError(f"non-standard JSON constant {c}")
    return json.loads(text, parse_constant=bad)


def test_join_negative_values():
    assert cli.join_negative_values(["scene", "--mu", "-5e3", "--mu0=-1", "--beta", "1.5"]) == \
        ["scene", "--mu=-5e3", "--mu0=-1", "--beta", "1.5"]
    # a following option is not swallowed
    assert cli.join_negative_values(["scene", "--json", "--mu", "--json"]) == ["scene", "--json", "--mu", "--json"]


@pytest.mark.parametrize("form", [["--mu", "-4.3e3", "--mu0", "-0"], ["--mu=-4.3e3", "--mu0=-0"]])
def test_negative_numbers_both_forms(capsys, form):
    rc, out, err = run_main(capsys, ["scene", *form, *FAST, "--json"])
    assert rc == 0, err
    r = strict_json(out)
    # paper anchor: mu* = -4.3e3 gives a_eq = 1.078 (the default -5e3 gives 1.067)
    assert r["a_eq"] == pytest.approx(1.078, abs=1e-3)
    assert r["a_eq"] != pytest.approx(1.067, abs=1e-3)


def test_both_forms_give_identical_output(capsys):
    outs = []
    for form in (["--mu", "-4.3e3"], ["--mu=-4.3e3"]):
        rc, out, _ = run_main(capsys, ["scene", *form, *FAST, "--json"])
        assert rc == 0
        r = strict_json(out)
        r.pop("wall_s")
        r.pop("startup_s")
        outs.append(r)
    assert outs[0] == outs[1]


def test_json_encodes_none_and_inf(capsys):
    rc, out, _ = run_main(capsys, ["scene", "--fd-star", "inf", "--cells", "24", "--rtol", "1e-2", "--json"])
    assert rc == 0
    r = strict_json(out)
    direct = scene_mod.run_scene(scene_mod.Scene(fd_star=math.inf, cells=24, rtol=1e-2))
    assert set(r) == set(direct) | {"startup_s"}   # the CLI adds its start-up time
    assert r["t_crossover"] is None             # free drying is never evaporation-limited
    assert r["max_s_theta"] == direct["max_s_theta"]   # full precision, bit for bit
    assert cli.jsonable({"x": math.inf, "y": -math.inf, "z": math.nan, "n": None}) == \
        {"x": "inf", "y": "-inf", "z": "nan", "n": None}
    assert math.isinf(cli.from_jsonable("inf")) and cli.from_jsonable("-inf") < 0


def test_table_output(capsys):
    rc, out, _ = run_main(capsys, ["scene", *FAST])
    assert rc == 0
    assert "max_s_theta" in out and "t_crossover" in out
    with pytest.raises(json.JSONDecodeError):
        json.loads(out)


@pytest.mark.parametrize("argv, names", [
    (["--beta", "abc"], ["--beta", "[0, 4]"]),
    (["--beta", "nan"], ["--beta", "NaN", "[0, 4]"]),
    (["--beta", "7"], ["beta", "[0, 4]"]),
    (["--mu", "5"], ["mu", "[-1e6, 0]"]),
    (["--mu", "-5e3", "--mu0", "-5e3"], ["mu", "differ"]),
    (["--fd-star", "-1"], ["fd_star", "(0, inf]"]),
    (["--fd-star=0"], ["fd_star", "(0, inf]"]),
    (["--chi", "0.9"], ["chi", "critical"]),
    (["--omega-ratio", "0"], ["omega_ratio", "(1e-7, 0.1]"]),
    (["--cells", "3.5"], ["--cells", "whole"]),
    (["--cells", "4"], ["cells", "[8, 20000]"]),
    (["--rtol", "1"], ["rtol", "[1e-10, 0.1]"]),
    (["--times", "1,x"], ["--times", "not a number"]),
    (["--times=-1"], ["times", ">= 0"]),
    (["--trace-rows", "0", "--trace", "never.csv"], ["--trace-rows", "[1, 2000001]"]),
    (["--trace", "no/such/dir/t.csv"], ["--trace", "does not exist"]),
    (["--method", "euler"], ["method", "rosenbrock"]),
    (["--grid", "hex"], ["grid", "uniform"]),
])
def test_bad_input_exit_2_before_any_work(capsys, monkeypatch, argv, names):
    def must_not_run(scene):
        raise AssertionError("run_scene called despite bad input")
    monkeypatch.setattr(scene_mod, "run_scene", must_not_run)
    rc, out, err = run_main(capsys, ["scene", *argv])
    assert rc == 2
    assert out == ""
    for n in names:
        assert n in err, (n, err)
    assert "Traceback" not in err


def test_bad_input_subprocess_has_no_traceback():
    p = subprocess.run(sweep_cmd("scene", "--mu", "-abc"), capture_output=True, text=True, cwd=REPO, timeout=120)
    assert p.returncode == 2
    assert "--mu" in p.stderr and "[-1e6, 0]" in p.stderr
    assert "Traceback" not in p.stderr
    p = subprocess.run(sweep_cmd("scene", "--no-such-option"), capture_output=True, text=True, cwd=REPO, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr


def test_trace_csv_is_the_time_series_of_the_scene(capsys, tmp_path):
    import numpy as np

    path = tmp_path / "trace.csv"
    rc, out, err = run_main(capsys, ["scene", "--fd-star", "1e3", "--cells", "24", "--trace", str(path), "--json"])
    assert rc == 0, err
    r = strict_json(out)
    tr = np.loadtxt(path, delimiter=",", skiprows=1)
    assert path.read_text().splitlines()[0] == cli.TRACE_HEADER
    t, a, fd, phi_s, smax, mu_s, capped = tr.T
    assert len(tr) == r["steps"] + 1 and t[0] == 0.0 and np.all(np.diff(t) > 0)
    assert a[0] == pytest.approx(r["a0"]) and a[-1] == pytest.approx(r["a_final"])
    assert np.all(np.diff(a) < 0)                        # drying: the radius only shrinks
    assert np.all((phi_s > 0) & (phi_s < 1))
    lim = capped > 0.5
    assert lim[0] and not lim[-1]                        # limited first, free at the end
    assert np.allclose(fd[lim], 1e3, rtol=1e-9)          # the plateau of the flux at F_d*
    assert t[lim][-1] <= r["t_crossover"] <= t[~lim][0]
    assert smax.max() <= r["max_s_theta"] * (1 + 1e-12)  # the overall max includes between-step samples
