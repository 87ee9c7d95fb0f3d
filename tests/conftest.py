"""Test-suite setup: tests/ on sys.path, so the shared helpers import as ``support``."""

import sys
from pathlib import Path

HERE = str(Path(__file__).resolve().parent)
if HERE not in sys.path:
    sys.path.insert(0, HERE)
