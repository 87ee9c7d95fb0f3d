"""Reference (Lagrangian) grid: faces R_f in [0, 1] of the dry sphere, computed once in NumPy.

The state of the finite-volume scheme is the cumulative volume v_f = r_f**3 / 3 at each
material face (see kernels/fv.py); the reference cell volumes ``dvref`` and the reference
cell-centre radii ``Rc`` (volume midpoints) are all the kernels need of the geometry.
"""
import numpy as np


def reference_faces(cells: int, kind: str = "clustered", stretch: float = 8.0) -> np.ndarray:
    """Faces 0 = R_0 < ... < R_N = 1.

    ``uniform``: equal reference widths.  ``clustered``: widths shrink geometrically toward the
    surface, where the drying skin and the largest stresses live; ``stretch`` is the ratio of the
    central to the surface cell width (measured choice: see docs/numerics.md).
    """
    if kind == "uniform":
        return np.linspace(0.0, 1.0, cells + 1)
    if kind == "clustered":
        q = stretch ** (1.0 / max(cells - 1, 1))  # width ratio between neighbours
        widths = q ** -np.arange(cells, dtype=float)
        R = np.concatenate(([0.0], np.cumsum(widths)))
        return R / R[-1]
    raise ValueError(f"grid kind {kind!r} is not 'uniform' or 'clustered'")


def geometry(R_f: np.ndarray):
    """Reference cell volumes dvref = (R_i^3 - R_{i-1}^3)/3 and volume-midpoint centres Rc."""
    R3 = R_f ** 3
    dvref = (R3[1:] - R3[:-1]) / 3.0
    Rc = (0.5 * (R3[1:] + R3[:-1])) ** (1.0 / 3.0)
    return dvref, Rc


def uniform_state(R_f: np.ndarray, J0: float) -> np.ndarray:
    """Face volumes v = J0 R^3 / 3 of a uniformly swollen sphere (the equilibrium initial state)."""
    return J0 * R_f[1:] ** 3 / 3.0
