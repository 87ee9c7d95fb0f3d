"""Execute a notebook top to bottom with nbclient; any error in a cell fails (exit status 1).

    python docs/run_notebook.py docs/tutorial.ipynb build/tutorial.ipynb

The notebook runs in a fresh temporary directory (so it works from anywhere and leaves nothing
in the checkout), on the kernel of this Python (ipykernel, from the ``docs`` extra); the executed
copy, with its outputs, is written to the second path.  ``make tutorial`` runs it and CI runs that.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

CELL_TIMEOUT = 600  # s; a cell of the tutorial takes seconds once the kernels are compiled


def main(argv) -> int:
    if len(argv) != 2:
        print("usage: python docs/run_notebook.py NOTEBOOK.ipynb EXECUTED.ipynb", file=sys.stderr)
        return 2
    src, out = Path(argv[0]), Path(argv[1])
    nb = nbformat.read(src, as_version=4)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="gelsweep-notebook-") as cwd:
        client = NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3", resources={"metadata": {"path": cwd}})
        try:
            client.execute()
        except CellExecutionError as e:
            out.parent.mkdir(parents=True, exist_ok=True)
            nbformat.write(nb, out)
            print(f"{src}: a cell failed (executed copy with the error: {out})\n{e}", file=sys.stderr)
            return 1
    out.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, out)
    cells = sum(c.cell_type == "code" for c in nb.cells)
    print(f"{src}: {cells} code cells executed without error in {time.perf_counter() - t0:.1f} s -> {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
