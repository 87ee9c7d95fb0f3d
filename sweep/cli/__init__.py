"""The command line: ``gelsweep`` (also ``python -m sweep``).

``commands`` the parser and the sub-commands (scene, run, plot, fields, cluster-script, warm),
``args`` the shared option handling, ``lab`` the lab-unit commands (critical), ``fit`` the fit
command.
"""

from sweep.cli.commands import main

__all__ = ["main"]
