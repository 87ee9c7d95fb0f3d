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
