"""The driver side of space-time fields: a grid's state snapshots (solver.driver.solve_on_grid
with ``fields_at``) turned into the cell and surface fields, and the ladder's two finest grids
into fields with an error estimate.

Every cell quantity comes from the kernels' own constitutive code: kernels.fv.rhs_mode (cell
states in work rows J, r_c, ln r_c, s_r - Pi, s_r - s_t, k, s_t, and the free surface state)
and kernels.observe.surface_state (the evaporation-limited surface state and mu_d).  The total
stress is the same trapezoid in ln r that the fluxes use (kernels.fv.interior_fluxes,
surface_flux): sigma_r(a) = 0, sigma_r(r_i) = sigma_r(r_{i+1}) + (g_i + g_{i+1})(ln r_{i+1} - ln r_i),
g = s_r - s_t, so mu_i = (s_r - Pi)_i - sigma_r(r_i) is exactly the mu whose differences drive
the scheme's fluxes.  Nothing of the physics is re-derived here.
"""

from __future__ import annotations

import math

import numpy as np

from kernels import params
from kernels.grid import geometry
from kernels.observe import snapshot_rows
from kernels.params import Geometry
from kernels.state import scratch

# Rows of the accepted-step trace of a fields run (every accepted step; 11 MB): the longest scenes
# of the paper's figures take ~1e4 steps on their finest grid; sweep.analysis.fields warns when it fills.
FIELD_TRACE_ROWS = 200_000

# The cell/surface fields on (time, R), in the order of field_arrays' output.
FIELD_NAMES = (
    "J",
    "phi_f",
    "r",
    "u_s",
    "s_r",
    "s_theta",
    "p",
    "mu_f",
    "Pi",
    "sigma_r",
    "sigma_theta",
    "sigma_mean",
    "sigma_shear",
)


def _cell_rows(v_all, which, initial, dvref, Rc, scene) -> tuple:
    """The raw rows of the states v_all[which] from the kernels (kernels.observe.snapshot_rows:
    rhs_mode and surface_state) on the grid of geometry(R_f) = (dvref, Rc): (J, r_c, ln r_c, m, g,
    s_t) of the cells, each (len(which), N), and (a, capped, J_s, mu_s, F_d) of the surface, each
    (len(which),).  ``initial[k]``: state k is before the ambient change (its surface sees mu0)."""
    v_all = np.ascontiguousarray(v_all, dtype=float)
    n = v_all.shape[1]
    which = np.asarray(which, dtype=np.int64)
    cells = np.empty((6, which.shape[0], n))
    surface = np.empty((5, which.shape[0]))
    geo = Geometry(dvref, Rc)
    mat = params.material(w=scene.omega_ratio, alpha=scene.alpha, chi=scene.chi, beta=scene.beta)
    before = params.problem(geo, mat, params.ambient(mu_star=scene.mu0, fd_star=math.inf))
    after = params.problem(geo, mat, params.ambient(mu_star=scene.mu, fd_star=scene.fd_star))
    initial = np.asarray(initial, dtype=np.bool_)
    bad = snapshot_rows(v_all, which, initial, before, after, cells, surface, scratch(n))
    if bad >= 0:
        raise ValueError("a snapshot state is outside the model's domain (some J <= 1)")
    return tuple(cells), tuple(surface)


def _fields_from_rows(cells, surface, Rc, v) -> dict:
    """The fields of nt states at once from their raw rows (cells: six (nt, N) arrays; surface:
    five (nt,) arrays; v (nt, N) the states): the dict documented at state_fields, each field
    (nt, N + 1)."""
    J, rc, lnr, m, g, st = cells
    a, capped, Js, mu_s, F_d = surface
    nt, n = J.shape
    lam_r_s = Js / (a * a)
    sr_s = (lam_r_s * lam_r_s - 1.0) / Js
    st_s = (a * a - 1.0) / Js
    g_s = sr_s - st_s
    # sigma_r by the scheme's trapezoid in ln r, from the free surface inward (a running sum from
    # the surface, in the scheme's order: the first term is the surface cell's)
    steps = np.empty((nt, n))
    steps[:, 0] = (g[:, n - 1] + g_s) * (np.log(a) - lnr[:, n - 1])
    steps[:, 1:] = ((g[:, :-1] + g[:, 1:]) * (lnr[:, 1:] - lnr[:, :-1]))[:, ::-1]
    sig = np.empty((nt, n + 1))
    sig[:, n] = 0.0
    sig[:, :n] = np.cumsum(steps, axis=1)[:, ::-1]
    Jx = np.column_stack((J, Js))
    sr = np.column_stack((g + st, sr_s))
    stx = np.column_stack((st, st_s))
    mx = np.column_stack((m, mu_s))  # s_r - Pi; at the surface s_r - Pi = mu_s (eq:mustar)
    Pi = sr - mx
    p = sr - sig  # sigma_r = s_r - p (eq:sigdef)
    mu = p - Pi  # eq:pdef
    r = np.column_stack((rc, a))
    Rx = np.append(Rc, 1.0)
    sigma_t = stx - p
    return {
        "J": Jx,
        "phi_f": 1.0 - 1.0 / Jx,
        "r": r,
        "u_s": r - Rx,
        "s_r": sr,
        "s_theta": stx,
        "p": p,
        "mu_f": mu,
        "Pi": Pi,
        "sigma_r": sig,
        "sigma_theta": sigma_t,
        "sigma_mean": 0.5 * (sig + sigma_t),
        "sigma_shear": 0.5 * np.abs(sig - sigma_t),
        "r_face": np.column_stack((np.zeros(nt), np.cbrt(3.0 * v))),
        "F_d": np.asarray(F_d, dtype=float),
        "capped": np.asarray(capped, dtype=float),
    }


def state_fields(v, R_f, scene, initial: bool = False) -> dict:
    """Fields of one state v (faces' cumulative volumes) on the grid with faces R_f: a dict of
    arrays of length N + 1 (the N cell centres, then the surface), plus ``r_face`` (N + 1 faces,
    with the centre 0) and ``F_d``, ``capped`` (the surface mode by the pointwise rule of rhs_mode
    AUTO: capped where the free outflow would exceed F_d*).  ``initial``: the state before the
    ambient changes (t <= 0), whose surface sees mu0 (free drying's surface state jumps at t = 0+:
    with mu* it would be the dried surface on the wet gel)."""
    v = np.asarray(v, dtype=float)[None, :]
    dvref, Rc = geometry(R_f)
    cells, surface = _cell_rows(v, (0,), (initial,), dvref, Rc, scene)
    f = _fields_from_rows(cells, surface, Rc, v)
    out = {k: x[0] for k, x in f.items()}
    out["capped"] = float(out["capped"])
    out["F_d"] = float(out["F_d"])
    return out


def level_fields(level: dict, scene) -> dict:
    """Fields of one grid's run (a solve_on_grid dict with snapshots): arrays (times, N + 1) per
    FIELD_NAMES, ``r_face`` (times, N + 1), ``R`` (N + 1: centres, then 1), ``R_face``; rows of
    NaN where the run has no state (after a peak stop, or a failed run).  The kernels give each
    state's raw rows; the fields follow for all times at once (state_fields for one)."""
    v_all, R_f = level["snap_v"], level["R_f"]
    nt, n = v_all.shape
    dvref, Rc = geometry(R_f)
    initial = level["snap_t"] <= 0.0
    ok = np.nonzero(np.all(np.isfinite(v_all), axis=1))[0]
    if ok.size == nt:  # the common case: a state at every time, nothing to scatter
        out = _fields_from_rows(*_cell_rows(v_all, ok, initial, dvref, Rc, scene), Rc, v_all)
    else:
        out = {k: np.full((nt, n + 1), np.nan) for k in FIELD_NAMES + ("r_face",)}
        out["F_d"] = np.full(nt, np.nan)
        out["capped"] = np.zeros(nt)
        if ok.size:
            f = _fields_from_rows(*_cell_rows(v_all, ok, initial, dvref, Rc, scene), Rc, v_all[ok])
            for name in FIELD_NAMES + ("r_face", "F_d", "capped"):
                out[name][ok] = f[name]
    out["R"] = np.append(Rc, 1.0)
    out["R_face"] = np.asarray(R_f, dtype=float)
    return out


def ladder_fields(fine: dict, coarse: dict | None, scene, time_err: float = 0.0) -> dict:
    """Fields of the finest grid with an error estimate from the next coarser one.

    ``<name>_err`` = |f_fine - f_coarse| r/(r**2 - 1) (r = N_fine/N_coarse; the coarse fields
    linearly interpolated in R onto the fine grid's points): the bound solver.driver.a_at_ladder
    uses for a(t), valid for any convergence order >= 1 (a drying front converges more slowly
    than order 2 pointwise), 2/3 of the difference for r = 2.  It bounds the fine grid's own error
    when the pair converges; it does not include the time integration (dense output within the
    step tolerance) nor the interpolation in R of the coarse grid, which near a front can dominate
    (a stated overestimate there).  ``time_err``: the time-integration part, relative (added as
    time_err |f_fine|; solver.resolution.run passes solver.policy's time_err_c["fields"] tol).
    None for a coarse grid: no ``_err``.
    """
    f = level_fields(fine, scene)
    if coarse is None:
        return f
    c = level_fields(coarse, scene)
    r = fine["cells"] / coarse["cells"]
    factor = r / (r * r - 1.0)
    # linear interpolation in R from the coarse points onto the fine ones, as np.interp does
    # (constant beyond the ends), the same weights for every time and field
    Rf, Rc = f["R"], c["R"]
    j = np.clip(np.searchsorted(Rc, Rf, side="right") - 1, 0, Rc.size - 2)
    wgt = np.clip((Rf - Rc[j]) / (Rc[j + 1] - Rc[j]), 0.0, 1.0)
    names = [name for name in FIELD_NAMES if name != "r"]
    fine_all = np.stack([f[name] for name in names])  # (field, time, R): one gather for all fields
    coarse_all = np.stack([c[name] for name in names])
    lo, hi = coarse_all[:, :, j], coarse_all[:, :, j + 1]
    err = factor * np.abs(fine_all - (lo + (hi - lo) * wgt)) + time_err * np.abs(fine_all)
    for k, name in enumerate(names):
        f[name + "_err"] = err[k]
    return f
