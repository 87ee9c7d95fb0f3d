import os
import sys

from sweep.cli.commands import main

try:
    rc = main()
    sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
except BrokenPipeError:
    # the reader of our standard output closed it (`python -m sweep scene --json | head -3`): it
    # read what it wanted; no traceback, and the exit status of a process ended by SIGPIPE
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    rc = 128 + 13
raise SystemExit(rc)
