"""The package version, from one source: the installed distribution's metadata (``pyproject.toml``'s
``[project] version`` as pip recorded it).  A source checkout run without installing (no metadata)
reads the same field from its ``pyproject.toml``.  ``gelsweep --version``, ``sweep.__version__`` and
the ``package_version`` attribute of every result print this."""

from __future__ import annotations

import tomllib
from importlib import metadata
from pathlib import Path

DISTRIBUTION = "gelsweep"


def _checkout_version() -> str:
    pyproject = Path(__file__).resolve().parents[1] / "pyproject.toml"
    try:
        project = tomllib.loads(pyproject.read_text()).get("project", {})
    except (OSError, tomllib.TOMLDecodeError):
        return "unknown"
    return str(project.get("version", "unknown")) if project.get("name") == DISTRIBUTION else "unknown"


try:
    __version__ = metadata.version(DISTRIBUTION)
except metadata.PackageNotFoundError:
    __version__ = _checkout_version()
