"""What every paper figure shares: the columns of a per-step trace and one solve per scene."""

from __future__ import annotations

import numpy as np

from kernels.state import Trace
from sweep.scene import Scene, run_scene

# columns of a trace, as the kernels write them (kernels.state.Trace; sweep.cli.commands.TRACE_HEADER)
T, A, FD, PHI_S, S_MAX, MU_S, CAPPED = (
    int(c) for c in (Trace.T, Trace.A, Trace.FD, Trace.PHI_S, Trace.MAX_ST, Trace.MU_S, Trace.CAPPED)
)
# rows allocated for a trace (it stops filling when they run out): measured on the finest grid,
# free drying 1269 accepted steps, free swelling 124, F_d* = 1e3 80, F_d* = 1 54; spare rows
# cost only memory (7 floats each)
TRACE_ROWS = 200_000


def trace_of(scene: Scene) -> tuple[dict, np.ndarray]:
    r = run_scene(scene, trace_rows=TRACE_ROWS)
    tr = np.asarray(r.pop("trace"))
    return r, tr[tr[:, T] > 0.0]  # t = 0 has no place on a log axis
