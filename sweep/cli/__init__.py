"""The command line: ``gelsweep`` (also ``python -m sweep``).

``commands`` the parser and the sub-commands (scene, run, plot, critical, fit, fields,
cluster-script, studies, warm), ``run`` the run and cluster-script commands over
sweep.pipeline.runner, ``args`` the shared option handling, ``lab`` the lab-unit commands
(critical), ``fit`` the fit command.
"""

import os
import sys

from sweep.cli import commands


def main(argv=None) -> int:
    """The ``gelsweep`` command (the installed script and ``python -m sweep``): ``commands.main``,
    and a reader that closed our standard output (``gelsweep scene --json | head -3``) ends it
    quietly, with the status of a process ended by SIGPIPE (tests/cli/test_gelsweep_cli.py)."""
    try:
        rc = commands.main(argv)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
    except BrokenPipeError:
        # the reader read what it wanted: no traceback; stdout to /dev/null so the
        # interpreter's own final flush does not fail again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        rc = 128 + 13
    return rc


__all__ = ["main"]
