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


def skin_faces(cells: int, r_skin: float, frac: float = 0.9) -> np.ndarray:
    """Faces of the skin grid: round(frac * cells) equal widths h in [r_skin, 1] (the zone the
    drying front crosses before the stress peak), the rest in [0, r_skin] with widths growing
    geometrically from h at r_skin toward the centre (uniform, narrower than h, if r_skin is so
    small that the core cells cannot be wider).  Doubling ``cells`` halves h: a smooth family for
    Richardson extrapolation (measured choice: docs/numerics.md "Skin grid")."""
    if not (0.0 < r_skin < 1.0):
        raise ValueError(f"r_skin = {r_skin!r} is outside the allowed range (0, 1)")
    if not (0.0 < frac < 1.0):
        raise ValueError(f"frac = {frac!r} is outside the allowed range (0, 1)")
    n_skin = min(cells - 1, max(1, int(round(frac * cells))))
    n_core = cells - n_skin
    h = (1.0 - r_skin) / n_skin
    if n_core * h >= r_skin:
        core = np.full(n_core, r_skin / n_core)
    else:
        # widths h q^k, k = n_core..1 (centre widest), summing to r_skin: bisection on q > 1
        lo, hi = 1.0, 2.0
        total = lambda q: h * q * (q**n_core - 1.0) / (q - 1.0)  # noqa: E731
        while total(hi) < r_skin:
            hi *= 2.0
        for _ in range(200):
            q = 0.5 * (lo + hi)
            if total(q) > r_skin:
                hi = q
            else:
                lo = q
        core = h * q ** np.arange(n_core, 0, -1, dtype=float)
        core *= r_skin / core.sum()
    R = np.concatenate(([0.0], np.cumsum(core), r_skin + h * np.arange(1, n_skin + 1, dtype=float)))
    R[-1] = 1.0
    return R


def geometry(R_f: np.ndarray):
    """Reference cell volumes dvref = (R_i^3 - R_{i-1}^3)/3 and volume-midpoint centres Rc."""
    R3 = R_f**3
    dvref = (R3[1:] - R3[:-1]) / 3.0
    Rc = (0.5 * (R3[1:] + R3[:-1])) ** (1.0 / 3.0)
    return dvref, Rc


def uniform_state(R_f: np.ndarray, J0: float) -> np.ndarray:
    """Face volumes v = J0 R^3 / 3 of a uniformly swollen sphere (the equilibrium initial state)."""
    return J0 * R_f[1:] ** 3 / 3.0
