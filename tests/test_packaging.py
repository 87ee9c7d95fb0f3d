"""What the wheel is made of, checked fast (the built wheel itself: tests/test_wheel.py, make test-wheel).

- pyproject.toml's package list is every package of the tree (a directory with ``__init__.py`` under
  kernels/, solver/, sweep/) plus ``sweep.studies``, the top-level studies/ shipped as package data;
- the shipped studies the code finds are the checkout's studies/*.toml;
- one version: ``sweep.__version__`` is pyproject.toml's, from the metadata or, without it, the file;
- numba's cache directory: GELSWEEP_CACHE_DIR, else a checkout's .numba-cache, else (an installed
  copy: no pyproject.toml beside the packages) the per-user $XDG_CACHE_HOME/gelsweep or
  ~/.cache/gelsweep, keyed by the kernels' hash; NUMBA_CACHE_DIR as numba reads it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import sweep
from sweep import version as version_mod
from sweep.pipeline.study import StudyError, load_study, shipped_studies, study_file

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())


def test_the_package_list_is_every_package_of_the_tree():
    tree = {
        ".".join(p.parent.relative_to(REPO).parts)
        for top in ("kernels", "solver", "sweep")
        for p in (REPO / top).rglob("__init__.py")
    }
    st = PYPROJECT["tool"]["setuptools"]
    assert sorted(st["packages"]) == sorted(tree | {"sweep.studies"})
    assert st["package-dir"] == {"sweep.studies": "studies"}
    assert st["package-data"]["sweep.studies"] == ["*.toml"]
    assert not (REPO / "sweep" / "studies").exists()  # the mapped directory is the top-level one only


def test_shipped_studies_are_the_checkouts_and_load():
    found = shipped_studies()
    assert list(found) == sorted(p.stem for p in (REPO / "studies").glob("*.toml"))
    assert {"smoke", "fracture_map"} <= set(found)
    for name, path in found.items():
        assert path.resolve() == (REPO / "studies" / f"{name}.toml").resolve()
    assert len(load_study("smoke").scenes) == 12


def test_a_study_file_that_exists_wins_over_a_shipped_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "smoke").write_text("not toml [")
    try:
        load_study("smoke")
    except StudyError as e:
        assert "not valid TOML" in str(e)
    else:
        raise AssertionError("the file ./smoke was not read")
    assert study_file("fracture_map") == shipped_studies()["fracture_map"]


def test_the_version_is_pyprojects():
    want = PYPROJECT["project"]["version"]
    assert sweep.__version__ == want
    assert version_mod._checkout_version() == want  # the fallback without metadata reads the same field


def _cache_dir(kernels_parent: Path, env: dict) -> str:
    """numba.config.CACHE_DIR after importing the kernels package found under kernels_parent."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "GELSWEEP_CACHE_DIR")} | env
    env["PYTHONPATH"] = str(kernels_parent)
    code = "import kernels, numba; print(kernels.__file__); print(numba.config.CACHE_DIR)"
    p = subprocess.run([sys.executable, "-c", code], cwd=kernels_parent, env=env, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    where, cache = p.stdout.split("\n")[:2]
    assert Path(where).parent.parent == kernels_parent  # this copy, not the editable install's
    return cache


def test_numba_cache_dir_per_layout(tmp_path):
    key = Path(_cache_dir(REPO, {})).name
    assert len(key) == 16
    assert _cache_dir(REPO, {}) == str(REPO / ".numba-cache" / key)  # a checkout: beside its pyproject.toml
    assert _cache_dir(REPO, {"GELSWEEP_CACHE_DIR": str(tmp_path / "g")}) == str(tmp_path / "g" / key)
    assert _cache_dir(REPO, {"NUMBA_CACHE_DIR": str(tmp_path / "n")}) == str(tmp_path / "n")

    installed = tmp_path / "site-packages"  # the kernels alone, as a wheel installs them
    shutil.copytree(REPO / "kernels", installed / "kernels", ignore=shutil.ignore_patterns("__pycache__"))
    xdg, home = tmp_path / "xdg", tmp_path / "home"
    home.mkdir()
    assert _cache_dir(installed, {"XDG_CACHE_HOME": str(xdg)}) == str(xdg / "gelsweep" / key)
    # no (or a relative) XDG_CACHE_HOME: ~/.cache, as the XDG spec says
    assert _cache_dir(installed, {"XDG_CACHE_HOME": "", "HOME": str(home)}) == str(home / ".cache" / "gelsweep" / key)
    assert _cache_dir(installed, {"XDG_CACHE_HOME": "rel", "HOME": str(home)}) == str(
        home / ".cache" / "gelsweep" / key
    )
    assert _cache_dir(installed, {"GELSWEEP_CACHE_DIR": str(tmp_path / "g")}) == str(tmp_path / "g" / key)
    assert not any(p.suffix in (".nbi", ".nbc") for p in installed.rglob("*"))
