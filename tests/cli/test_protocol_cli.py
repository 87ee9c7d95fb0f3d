"""`gelsweep scene --stages FILE.toml` and `gelsweep protocol` as real processes: the JSON keys,
lab units in a stage file, one-line errors with exit 2 before any work, and the replay of a
schedule written by `protocol --out`."""

import json
import subprocess
import sys

import pytest
from support import REPO


def run(*args, timeout=600):
    return subprocess.run(
        [sys.executable, "-m", "sweep", *map(str, args)], capture_output=True, text=True, cwd=REPO, timeout=timeout
    )


LAB_FILE = """
rh0 = "100 %"
a_d = "0.76 mm"
times = [0.0]

[[stages]]
rh = "40 %"
drying_rate = "20 mm/h"
duration = "0.05 h"

[[stages]]
rh = "40 %"
drying_rate = "5 mm/h"
"""


def test_scene_stages_json_with_lab_units(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(LAB_FILE)
    p = run("scene", "--stages", f, "--json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    for k in ("max_s_theta", "max_s_theta_kpa", "t99", "t99_h", "t_max_s_theta_h", "r_max_s_theta", "a_at", "stages"):
        assert k in r, k
    s1, s2 = r["stages"]
    assert s1["duration_h"] == pytest.approx(0.05, rel=1e-12) and s2["t_start_h"] == pytest.approx(0.05, rel=1e-12)
    assert s1["rate_mm_h"] == pytest.approx(20.0, rel=1e-12) and s2["rate_mm_h"] == pytest.approx(5.0, rel=1e-12)
    assert s1["rh"] == pytest.approx(0.4, rel=1e-12)
    assert r["t99_h"] > 0.05
    assert r["max_s_theta_kpa"] == pytest.approx(max(s1["max_s_theta_kpa"], s2["max_s_theta_kpa"]), rel=1e-12)


@pytest.mark.parametrize(
    "text, extra, words",
    [
        (
            "[[stages]]\nmu = -5e3\nduration = 1e-4\n\n[[stages]]\nmu = -5e3\nspeed = 1\n",
            (),
            "stage 2: unknown key 'speed'",
        ),
        ("[[stages]]\nrh = '40 %'\ndrying_rate = '2 mm/h'\n", (), "needs the dry radius"),
        ("[[stages]\nmu = 1", (), "is not valid TOML"),
        ("[[stages]]\nmu = -5e3\n", ("--mu", "-4e3"), "--mu and --stages exclude each other"),
        ("[[stages]]\nmu = -5e3\nduration = 'inf'\n\n[[stages]]\nmu = 0.0\n", (), "only for the last stage"),
    ],
)
def test_bad_stage_files_are_one_line_exit_2(tmp_path, text, extra, words):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    p = run("scene", "--stages", f, *extra)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and "Traceback" not in p.stderr
    assert p.stdout == ""


def test_missing_stage_file(tmp_path):
    p = run("scene", "--stages", tmp_path / "nope.toml")
    assert p.returncode == 2 and "does not exist" in p.stderr and len(p.stderr.strip().splitlines()) == 1


PROTOCOL_KEYS = (
    "verdict",
    "schedule",
    "drying_time_h",
    "max_s_theta_kpa",
    "constant_rate_mm_h",
    "constant_drying_time_h",
    "speedup",
    "staged",
    "solves",
    "wall_s",
)


def test_protocol_out_replays_within_the_limit(tmp_path):
    """The issue's check: `protocol --out S.toml`, replayed by `scene --stages S.toml`, stays within
    the fracture stress (at most +0.2 %) and reaches at least 95 % of it, with the drying time
    within 1 % of the reported one; and the schedule dries faster than the constant critical rate."""
    out = tmp_path / "s.toml"
    p = run("protocol", "--fracture-stress", "100kPa", "--a-d", "0.76mm", "--json", "--out", out, "--no-recipes")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    for k in PROTOCOL_KEYS:
        assert k in r, k
    assert r["verdict"] == "critical"
    sch = r["schedule"]
    assert len(sch["t_h"]) == len(sch["rate_mm_h"]) == len(sch["t"]) == len(sch["fd"]) >= 2
    assert sch["t"][0] == 0.0 and all(b > a for a, b in zip(sch["t"], sch["t"][1:]))
    assert r["speedup"] > 1.0 and r["drying_time_h"] < r["constant_drying_time_h"]
    q = run("scene", "--stages", out, "--json")
    assert q.returncode == 0, q.stderr
    s = json.loads(q.stdout)
    assert 0.95 * 100.0 <= s["max_s_theta_kpa"] <= 1.002 * 100.0
    assert s["t99_h"] == pytest.approx(r["drying_time_h"], rel=1e-2)
    assert len(s["stages"]) == len(sch["t"])


def test_protocol_bad_input_is_one_line(tmp_path):
    for args, words in (
        (("--fracture-stress", "100kPa", "--fd-star", "1e4"), "do not give --fd-star"),
        (("--fracture-stress", "100 m"), "--fracture-stress"),
        (("--fracture-stress", "100kPa", "--out", tmp_path / "no" / "s.toml"), "does not exist"),
        (("--fracture-stress", "100kPa", "--mu0", "-5e3", "--mu", "0"), "needs a drying scene"),
    ):
        p = run("protocol", *args)
        assert p.returncode == 2, (args, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1 and words in p.stderr, p.stderr
