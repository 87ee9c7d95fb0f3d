"""The work model of a solve: its wall time on one core estimated from the grid, the tolerance and
the method (the CLI warns before a long solve with it)."""

from __future__ import annotations

import math

from .policy import DEFAULT_POLICY, Policy

# Work model of one solve on N cells at time tolerance tol, measured (one core, default
# material, free drying: the most steps; a finite F_d* takes 2-15x fewer):
#   seconds ~ US * 1e-6 * N * n,   n = N100 (N/100)**PN (tol/1e-3)**-PR
# with n the steps (ROS34PW2, ROS2, Heun; at most max_steps) or the right-hand-side evaluations
# (RKC2, whose stages grow with N, and the paper's scheme).  Within 1.4x of the measured wall at
# 400 cells/1e-10 (19 s), 1600/1e-6 (8.4 s) and 6400/1e-3 (4.3 s) for ROS34PW2.
WORK_MODEL = {  # method: (US per cell and n, N100, PN, PR)
    "rosenbrock": (0.22, 700.0, 0.35, 0.32),  # 690/1379/2159/2874 steps at 100/400/1600/6400 cells
    "ros2": (0.30, 2300.0, 0.45, 0.5),  # 1683/2284 steps at 48/96 cells, x11 at 1e-5
    "rkc": (0.0625, 153000.0, 1.2, 0.08),  # 63655/146298 evaluations at 48/96 cells
    "explicit": (0.26, 5.5e6, 2.0, 0.0),  # stability limit: 1.26e6 steps at 48 cells, ~N**2
    "paper": (0.2, 9600.0, 0.9, 0.22),  # 9580/17753 evaluations at 100/200 cells, x2.8 at 1e-5
}


def estimated_seconds(scene, policy: Policy = DEFAULT_POLICY, quasi_static: bool = False):
    """(seconds, grid, how): a rough estimate of the solve's wall time on one core, and what it
    assumes in words (grid None where the closed form serves: ``quasi_static``, the scene takes
    solver.resolution.uses_quasi_static's path).  With cells=None the ladder's finest grid is
    the larger of the two-level ladder's (sqrt of cost_hint) and 2 base_cells (rtol/1e-3)**-0.5 (second order: the grid
    that meets rtol when 2 base_cells meets 1e-3, as for free drying), at most max_cells (the
    default solver.policy); the coarser levels add ~60 % (the cost grows like N**1.35:
    1/(1 - 2**-1.35) = 1.65 for a long ladder, 1.4 for two levels)."""
    from .resolution import cost_hint, resolve

    p = policy
    if quasi_static:
        return 0.0, None, "the closed-form quasi-static model"
    method, _, tol = resolve(scene, p)
    if scene.grid == "paper":
        key, n_cells, tol, ladder = "paper", scene.cells or p.paper_cells, scene.rtol, 1.0
    elif scene.cells is not None:
        key, n_cells, ladder = method, scene.cells, 1.0
    else:
        n_cells = max(math.sqrt(cost_hint(scene, p)), 2 * p.base_cells * (scene.rtol / 1e-3) ** -0.5)
        key, n_cells, ladder = method, min(n_cells, p.max_cells), 1.6
    us, n100, pn, pr = WORK_MODEL[key]
    n = n100 * (n_cells / 100.0) ** pn * (tol / 1e-3) ** -pr
    if key in ("rosenbrock", "ros2", "explicit"):
        n = min(n, p.max_steps)
    grid = (
        f"{int(n_cells)} cells"
        if scene.cells is not None or key == "paper"
        else f"a grid ladder to ~{int(n_cells)} cells"
    )
    how = "the paper's scheme" if key == "paper" else f"method {method}"
    return ladder * us * 1e-6 * n_cells * n, grid, how
