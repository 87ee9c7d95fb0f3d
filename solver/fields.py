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

import numpy as np

from kernels.fv import AUTO, rhs_mode, work_rows
from kernels.grid import geometry
from kernels.observe import surface_state

# Rows of the accepted-step trace of a fields run (every accepted step; 11 MB): the longest scenes
# of the paper's figures take ~1e4 steps on their finest grid; sweep.fields warns when it fills.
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


def state_fields(v, R_f, scene, initial: bool = False) -> dict:
    """Fields of one state v (faces' cumulative volumes) on the grid with faces R_f: a dict of
    arrays of length N + 1 (the N cell centres, then the surface), plus ``r_face`` (N + 1 faces,
    with the centre 0) and ``F_d``, ``capped`` (the surface mode by the pointwise rule of rhs_mode
    AUTO: capped where the free outflow would exceed F_d*).  ``initial``: the state before the
    ambient changes (t <= 0), whose surface sees mu0 (free drying's surface state jumps at t = 0+:
    with mu* it would be the dried surface on the wet gel)."""
    n = v.shape[0]
    dvref, Rc = geometry(R_f)
    w, al, ch, be = scene.omega_ratio, scene.alpha, scene.chi, scene.beta
    work = np.zeros((8, n))
    surf = np.zeros(8)
    surf[2] = 2.0
    dvdt = np.zeros(n)
    tmp = np.zeros(2)
    mu_star, fd_star = (scene.mu0, np.inf) if initial else (scene.mu, scene.fd_star)
    if rhs_mode(v, dvref, Rc, w, al, ch, be, mu_star, fd_star, AUTO, work, surf, dvdt) != 0:
        raise ValueError("a snapshot state is outside the model's domain (some J <= 1)")
    J, rc, lnr, m, g, _, st, _ = (row.copy() for row in work_rows(work))
    a = surf[3]
    capped = surf[1]
    Js, mu_s = surface_state(a, capped, surf[2], mu_star, fd_star, work, w, al, ch, be, tmp)
    lam_r_s = Js / (a * a)
    sr_s = (lam_r_s * lam_r_s - 1.0) / Js
    st_s = (a * a - 1.0) / Js
    g_s = sr_s - st_s
    # sigma_r by the scheme's trapezoid in ln r, from the free surface inward
    sig = np.empty(n + 1)
    sig[n] = 0.0
    sig[n - 1] = (g[n - 1] + g_s) * (np.log(a) - lnr[n - 1])
    for i in range(n - 2, -1, -1):
        sig[i] = sig[i + 1] + (g[i] + g[i + 1]) * (lnr[i + 1] - lnr[i])
    Jx = np.append(J, Js)
    sr = np.append(g + st, sr_s)
    stx = np.append(st, st_s)
    mx = np.append(m, mu_s)  # s_r - Pi; at the surface s_r - Pi = mu_s (eq:mustar)
    Pi = sr - mx
    p = sr - sig  # sigma_r = s_r - p (eq:sigdef)
    mu = p - Pi  # eq:pdef
    r = np.append(rc, a)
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
        "r_face": np.concatenate(([0.0], (3.0 * v) ** (1.0 / 3.0))),
        "F_d": -dvdt[n - 1] / (a * a),
        "capped": capped,
    }


def level_fields(level: dict, scene) -> dict:
    """Fields of one grid's run (a solve_on_grid dict with snapshots): arrays (times, N + 1) per
    FIELD_NAMES, ``r_face`` (times, N + 1), ``R`` (N + 1: centres, then 1), ``R_face``; rows of
    NaN where the run has no state (after a peak stop, or a failed run)."""
    v_all, R_f = level["snap_v"], level["R_f"]
    nt, n = v_all.shape
    _, Rc = geometry(R_f)
    out = {k: np.full((nt, n + 1), np.nan) for k in FIELD_NAMES + ("r_face",)}
    out["F_d"] = np.full(nt, np.nan)
    out["capped"] = np.zeros(nt)
    for k in range(nt):
        if not np.all(np.isfinite(v_all[k])):
            continue
        f = state_fields(v_all[k], R_f, scene, initial=level["snap_t"][k] <= 0.0)
        for name in FIELD_NAMES + ("r_face",):
            out[name][k] = f[name]
        out["F_d"][k] = f["F_d"]
        out["capped"][k] = f["capped"]
    out["R"] = np.append(Rc, 1.0)
    out["R_face"] = np.asarray(R_f, dtype=float)
    return out


def ladder_fields(fine: dict, coarse: dict | None, scene) -> dict:
    """Fields of the finest grid with an error estimate from the next coarser one.

    ``<name>_err`` = |f_fine - f_coarse| r/(r**2 - 1) (r = N_fine/N_coarse; the coarse fields
    linearly interpolated in R onto the fine grid's points): the bound solver.driver.a_at_ladder
    uses for a(t), valid for any convergence order >= 1 (a drying front converges more slowly
    than order 2 pointwise), 2/3 of the difference for r = 2.  It bounds the fine grid's own error
    when the pair converges; it does not include the time integration (dense output within the
    step tolerance, far smaller here) nor the interpolation in R of the coarse grid, which near a
    front can dominate (a stated overestimate there).  None for a coarse grid: no ``_err``.
    """
    f = level_fields(fine, scene)
    if coarse is None:
        return f
    c = level_fields(coarse, scene)
    r = fine["cells"] / coarse["cells"]
    factor = r / (r * r - 1.0)
    for name in FIELD_NAMES:
        if name in ("r",):
            continue
        e = np.full_like(f[name], np.nan)
        for k in range(e.shape[0]):
            e[k] = factor * np.abs(f[name][k] - np.interp(f["R"], c["R"], c[name][k]))
        f[name + "_err"] = e
    return f
