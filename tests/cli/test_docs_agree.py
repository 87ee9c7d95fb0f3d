"""One source of truth: the Scene parameter table (sweep.scene.PARAMS) is what validation
enforces, what ``scene --help`` and the CLI's messages quote and what the README shows; the
study headers state the scene counts their files produce."""

import math
import re
import subprocess

import pytest
from support import README, REPO, readme_params, sweep_cmd

from sweep.cli import commands as cli
from sweep.pipeline.study import load_study
from sweep.scene import JOINT_RULES, PARAMS, Scene, SceneError, chi_critical, params_markdown

NUMERIC = [p for p in PARAMS.values() if p.kind in ("real", "whole") and p.name != "chi"]
# A valid partner for the edges: mu0 = 0 can only be tested with a mu below it, and the lower
# mu edges need a material whose equilibrium there is not numerically dry (small omega_ratio).
PARTNER = {
    "mu0": {"mu": -1.0, "omega_ratio": 1.0000001e-7},
    "mu": {"mu0": -2.0, "omega_ratio": 1.0000001e-7},
    "omega_ratio": {"mu": -1.0},
}


def test_readme_parameter_block_is_generated_from_the_table():
    """The README's parameter table is params_markdown() (regenerate: python -m support)."""
    current = readme_params(README.read_text())
    assert current == params_markdown(), "README.md parameter table is stale: run python -m support"


def test_readme_table_has_every_parameter_with_units_default_and_range():
    block = readme_params(README.read_text())
    for p in PARAMS.values():
        row = next(line for line in block.splitlines() if line.startswith(f"| `{p.name}` |"))
        cells = [c.strip() for c in row.split(" | ")]
        assert cells[1] == f"`{p.option}`"
        assert cells[3] == p.units.replace("*", "\\*") and cells[3]
        assert cells[4] == p.default_words()
        assert p.range_text().replace("*", "\\*") in cells[5]


def test_scene_help_states_meaning_units_default_and_allowed_for_every_parameter():
    """`python -m sweep scene --help` (a real process) quotes the table for every parameter."""
    p = subprocess.run(sweep_cmd("scene", "--help"), capture_output=True, text=True, cwd=REPO, timeout=120)
    assert p.returncode == 0, p.stderr
    flat = "".join(p.stdout.split())  # argparse re-wraps lines (also at hyphens)
    for prm in PARAMS.values():
        for part in (
            prm.option,
            prm.meaning,
            f"[units:{prm.units}]",
            f"default{prm.default_words()}",
            f"allowed:{prm.allowed()}",
        ):
            assert "".join(part.split()) in flat, (prm.name, part)
    for rule in JOINT_RULES:
        assert "".join(rule.split()) in flat


def test_cli_allowed_is_the_table():
    for name, p in PARAMS.items():
        assert cli.allowed(name) == p.range_text()


@pytest.mark.parametrize("p", NUMERIC, ids=lambda p: p.name)
def test_validation_enforces_the_table_ends(p):
    """Closed ends are accepted, open ends and the numbers just outside are refused, with a
    message naming the parameter, the violated end and the table's allowed set."""
    base = PARTNER.get(p.name, {})
    for end, is_open, step in ((p.lo, p.lo_open, -1), (p.hi, p.hi_open, +1)):
        if math.isinf(end):
            Scene(**base, **{p.name: end})  # fd_star = inf: free drying, allowed
            continue
        if is_open:
            with pytest.raises(SceneError, match=re.escape(f"allowed: {p.range_text()}")):
                Scene(**base, **{p.name: end})
        else:
            Scene(**base, **{p.name: end})
        outside = end + step * (1 if p.kind == "whole" else max(abs(end) * 1e-3, 1e-12))
        with pytest.raises(SceneError) as e:
            Scene(**base, **{p.name: outside})
        msg = str(e.value)
        assert msg.startswith(f"{p.name} = ") and f"allowed: {p.range_text()}" in msg
        assert ("below" if step < 0 else "above") in msg
        assert (p.why_lo if step < 0 else p.why_hi) in msg


def test_chi_ends_depend_on_alpha_and_are_blamed_correctly():
    Scene(chi=-10.0)
    for alpha in (1.0, 250.0, 1e6):
        crit = chi_critical(alpha)
        with pytest.raises(SceneError, match="at or above .* Flory-Huggins critical") as e:
            Scene(alpha=alpha, chi=crit)
        assert f"for alpha = {alpha:g}".replace("1e+06", "1000000") in str(e.value)
    with pytest.raises(SceneError) as e:
        Scene(chi=-11.0)
    assert "chi = -11 is below -10" in str(e.value) and "critical value:" not in str(e.value)


def test_equilibrium_rule_for_the_paper_material_is_as_stated():
    """JOINT_RULES quotes mu >= -2.05e5 for the default material: measured here."""
    assert any("mu >= -2.05e5" in r for r in JOINT_RULES)
    Scene(mu=-2.04e5)
    with pytest.raises(SceneError, match="numerically dry"):
        Scene(mu=-2.06e5)


def _stated_counts(path):
    """Every 'N scenes' / 'N-scene' in the comment header of a study file (N may have commas)."""
    header = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        header.append(line)
    text = " ".join(header)
    return [int(m.replace(",", "")) for m in re.findall(r"(\d[\d,]*)[ -]scenes?\b", text)]


@pytest.mark.parametrize("path", sorted((REPO / "studies").glob("*.toml")), ids=lambda p: p.name)
def test_study_header_states_its_scene_count(path):
    counts = _stated_counts(path)
    assert counts, f"{path.name}: the header states no scene count"
    n = len(load_study(path).scenes)
    assert all(c == n for c in counts), f"{path.name}: header says {counts}, the file makes {n} scenes"
