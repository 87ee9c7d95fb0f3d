"""The swelling maps (issue #12), drawn from ONE fields run of free swelling.

The space-time stress map of swelling (paper app:stressmap) and the porosity isolines during
swelling (app:coreshell, Fig. porosity_isolines); kind "swelling_maps" writes both PNGs into one
directory.
"""

from __future__ import annotations

import sys

import numpy as np

from sweep.analysis.fields import core_level, isolines, log_times
from sweep.plot import pyplot, save_figure
from sweep.scene import Scene, run_scene

SWELL = Scene(mu0=-5e3, mu=0.0)
# t = 0 and 240 log-spaced times 1e-7..1: swelling runs from a_0 = 1.067 to a_eq = 6 (t99 = 0.03),
# the core-shell structure lives from t = 0+ to ~1e-4.  Measured: the fields run costs 0.5 s at
# 200-300 times in a warm process (0.36 s without fields; 1.2-1.6 s as a process's first run, the
# compiled kernels loading), so the times are chosen for the picture, not the cost.
MAP_TIMES = log_times(1e-7, 1.0, 240)
# Colours: sign(s) log|s| turns |s| < 1 negative (|s| = 0.01 and 100 would share a colour), so the
# maps use a symmetric-log norm (matplotlib SymLogNorm): log in |s| above STRESS_LINTHRESH, linear
# below, sign kept, colour bar in stress values.  1e-3: the stresses span ~4.4 (the surface at
# t = 1e-7) down to ~1e-3 at t ~ 0.03 as the gel settles; below it is the settled gel.
STRESS_LINTHRESH = 1e-3
# Levels scanned for the advance-then-retreat threshold (the Dataset holds 0.2..0.95 by 0.1).
SCAN_LEVELS = tuple(round(0.20 + 0.02 * k, 2) for k in range(38))  # 0.20..0.94
# One-grid runs (no _err: one grid) that locate the threshold without the ladder's tolerance.
THRESHOLD_CELLS = (384, 768, 1536)
# Their times stop at 1e-3, after the scanned levels (<= 0.6) are gone (~1e-4).  (Once also because
# the dense output on 384 cells or more gave a cell of negative volume at t = 3e-3: interpolated
# face by face then, cell by cell since, tests/sweep/test_fields.py.)
THRESHOLD_TIMES = log_times(1e-7, 1e-3, 200)
THRESHOLD_LEVELS = tuple(round(0.48 + 0.005 * k, 3) for k in range(25))  # 0.480..0.600
ADVANCE, RETREAT, WITHIN, NEITHER = "advances then retreats", "only retreats", "within tolerance", "neither"


def swelling_fields(scene: Scene = SWELL, times=MAP_TIMES):
    """The one fields run both swelling maps are drawn from."""
    return run_scene(scene, fields_at=times)


def _cell_volumes(ds) -> np.ndarray:
    """(time, cells): current volume of each cell / (4 pi) (the surface point has none)."""
    return np.diff(ds.r_face.values**3, axis=1) / 3.0


def stress_structure(ds) -> dict:
    """Per time (arrays along ds.time): the core-shell interface a_core, the zero of the mean
    total stress r0 (its outermost crossing, sweep.analysis.fields.isolines), the outer radius a, the sign
    changes of sigma_mean along r counted over the points where |sigma_mean| > sigma_mean_err
    (n_sign), sigma_mean at the centre, at the surface and its extremes over the core r < a_core,
    and the anisotropy of the core and the shell, int tau dV / int |sigma_mean| dV over the cells
    with r < a_core and r > a_core (sigma_shear = tau).  NaN where there is no core."""
    r, m, tau = ds.r.values, ds.sigma_mean.values, ds.sigma_shear.values
    err = ds.sigma_mean_err.values if "sigma_mean_err" in ds else np.zeros_like(m)
    a_core = ds.a_core.values
    dv = _cell_volumes(ds)
    nt = r.shape[0]
    out = {k: np.full(nt, np.nan) for k in ("core_min", "core_max", "aniso_core", "aniso_shell")}
    out.update(
        t=ds.time.values,
        a=r[:, -1],
        a_core=a_core,
        r0=isolines(ds.R.values, r, m, (0.0,))[:, 0],
        centre=m[:, 0],
        surface=m[:, -1],
        n_sign=np.zeros(nt, dtype=int),
    )
    for k in range(nt):
        sig = np.sign(m[k][np.abs(m[k]) > err[k]])
        out["n_sign"][k] = int(np.count_nonzero(np.diff(sig)))
        if not np.isfinite(a_core[k]):
            continue
        rc, mc, tc = r[k, :-1], m[k, :-1], tau[k, :-1]
        core, shell = rc < a_core[k], rc > a_core[k]
        if core.any():
            out["core_min"][k], out["core_max"][k] = mc[core].min(), mc[core].max()
            out["aniso_core"][k] = np.sum(tc[core] * dv[k, core]) / np.sum(np.abs(mc[core]) * dv[k, core])
        out["aniso_shell"][k] = np.sum(tc[shell] * dv[k, shell]) / np.sum(np.abs(mc[shell]) * dv[k, shell])
    return out


def isoline_tracks(ds, levels) -> tuple[np.ndarray, np.ndarray]:
    """r_phi(time, level) (sweep.analysis.fields.isolines: the outermost crossing) and its tolerance: the
    isoline's shift when phi_f is moved by -+ phi_f_err (the larger of the two; phi_f_err is the
    ladder's error bound), i.e. phi_f_err / |d phi_f/d r| at the crossing.  Where phi_f -+ err no
    longer crosses the level (a level within its error of the surface or centre value), the
    tolerance is the distance to that end.  Zero without _err (one grid)."""
    R, r, phi = ds.R.values, ds.r.values, ds.phi_f.values
    rp = isolines(R, r, phi, levels)
    if "phi_f_err" not in ds:
        return rp, np.zeros_like(rp)
    e = ds.phi_f_err.values
    out_, in_ = isolines(R, r, phi - e, levels), isolines(R, r, phi + e, levels)  # phi rises outward
    a = r[:, -1:]
    out_ = np.where(np.isfinite(out_), out_, a)
    in_ = np.where(np.isfinite(in_), in_, 0.0)
    return rp, np.maximum(np.abs(out_ - rp), np.abs(rp - in_))


def isoline_motion(t, x, tol, a0: float) -> dict:
    """How one isoline moves: x = r_phi(t) (NaN where the level is not crossed), tol its tolerance.

    Born at a0 when it exists at the first time > 0 (at t = 0+ the surface porosity jumps, so
    every level below it starts at the surface r = a_0), else at its first value (a level above
    the initial surface porosity appears at the surface later).  advance = max r_phi - birth.
    Monotone "within tolerance": a step may go the wrong way by at most the two ends' tol.
    ADVANCE: advance > tol at the maximum, r_phi non-decreasing up to it and non-increasing after
    it, and it falls below its maximum by more than tol (one maximum, then it only falls).
    RETREAT: non-increasing throughout and max r_phi < birth - tol.  WITHIN: |advance| <= tol
    (the motion is not resolved).  NEITHER: anything else (a test of the paper's claim fails)."""
    m = np.isfinite(x) & (t > 0.0)
    if not m.any():
        return {"kind": NEITHER, "advance": np.nan, "t_max": np.nan, "r_max": np.nan, "tol": np.nan}
    first = int(np.argmax(t > 0.0))
    birth = a0 if m[first] else float(x[m][0])
    xs, es, ts = x[m], tol[m], t[m]
    k = int(np.argmax(xs))
    d, slack = np.diff(xs), es[:-1] + es[1:]
    rises = bool(np.all(d[:k] >= -slack[:k]))
    falls = bool(np.all(d[k:] <= slack[k:]))
    adv = float(xs[k] - birth)
    if abs(adv) <= es[k]:
        kind = WITHIN
    elif adv > 0 and rises and falls and xs[-1] < xs[k] - es[k]:
        kind = ADVANCE
    elif adv < 0 and bool(np.all(d <= slack)):
        kind = RETREAT
    else:
        kind = NEITHER
    return {"kind": kind, "advance": adv, "t_max": float(ts[k]), "r_max": float(xs[k]), "tol": float(es[k])}


def isoline_threshold(ds, levels=SCAN_LEVELS) -> tuple[dict, tuple]:
    """Each level's motion (isoline_motion) and the threshold (highest RETREAT level, lowest
    ADVANCE level) when the levels split cleanly: every level up to that RETREAT one retreats,
    every level from that ADVANCE one advances, only WITHIN levels between; None otherwise."""
    rp, tol = isoline_tracks(ds, levels)
    t, a0 = ds.time.values, ds.attrs["a0"]
    motion = {lev: isoline_motion(t, rp[:, j], tol[:, j], a0) for j, lev in enumerate(levels)}
    kinds = [motion[lev]["kind"] for lev in levels]
    if NEITHER in kinds or ADVANCE not in kinds or RETREAT not in kinds:
        return motion, None
    lo = max(j for j, k in enumerate(kinds) if k == RETREAT)
    hi = min(j for j, k in enumerate(kinds) if k == ADVANCE)
    clean = lo < hi and all(k == RETREAT for k in kinds[:lo]) and all(k == ADVANCE for k in kinds[hi:])
    clean = clean and all(k == WITHIN for k in kinds[lo + 1 : hi])
    return motion, ((levels[lo], levels[hi]) if clean else None)


def converged_threshold(cells: int, times=THRESHOLD_TIMES, levels=THRESHOLD_LEVELS) -> tuple:
    """On one grid of ``cells`` (no tolerance): the levels between which max_t r_phi - a_0 changes
    sign (the isoline's net advance from its birth at the surface), or None if it does not once."""
    ds = swelling_fields(SWELL.replace(cells=cells), times)
    if not np.all(np.diff(ds.r_face.values, axis=1) > 0.0):
        raise RuntimeError(f"{cells} cells: a snapshot with a cell of negative volume")
    rp = isolines(ds.R.values, ds.r.values, ds.phi_f.values, levels)
    adv = np.nanmax(np.where(ds.time.values[:, None] > 0.0, rp, np.nan), axis=0) - ds.attrs["a0"]
    flips = np.nonzero(np.diff(np.sign(adv)))[0]
    if flips.size != 1:
        return None
    return levels[flips[0]], levels[flips[0] + 1]


def _title_params(ds) -> str:
    return (
        f"free swelling mu*_0 = {ds.attrs['mu0']:g} -> mu* = {ds.attrs['mu']:g}; omega = "
        f"{ds.attrs['omega_ratio']:.3g}, alpha = {ds.attrs['alpha']:g}, chi = {ds.attrs['chi']:g}, "
        f"beta = {ds.attrs['beta']:g}"
    )


def draw_stress_map(ds, out) -> None:
    """Top: sigma_mean, bottom: sigma_shear, over (log t, r <= a(t)), symmetric-log colours
    (STRESS_LINTHRESH), blue compressive, red tensile; a(t) solid, a_core dotted, zero of the mean
    total stress dashed (top)."""
    from matplotlib.colors import SymLogNorm

    plt = pyplot()
    d = ds.isel(time=ds.time.values > 0.0)  # t = 0 has no place on a log axis
    t = d.time.values
    # the centre r = 0 added to every profile (the first point is the first cell centre, r ~ 0.1 at
    # the end): there sigma_r = sigma_theta (symmetry), so the mean is the first centre's and tau = 0
    r = np.concatenate((np.zeros((t.size, 1)), d.r.values), axis=1)
    mean = np.concatenate((d.sigma_mean.values[:, :1], d.sigma_mean.values), axis=1)
    shear = np.concatenate((np.zeros((t.size, 1)), d.sigma_shear.values), axis=1)
    t2 = np.broadcast_to(t[:, None], r.shape)
    vmax = float(max(np.nanmax(np.abs(mean)), np.nanmax(shear)))
    norm = SymLogNorm(linthresh=STRESS_LINTHRESH, vmin=-vmax, vmax=vmax, base=10)
    fig, axes = plt.subplots(2, 1, figsize=(8, 8), sharex=True)
    for ax, v, label in (
        (axes[0], mean, r"mean total stress $(\sigma_r + \sigma_\theta)/2$"),
        (axes[1], shear, r"shear stress $|\sigma_r - \sigma_\theta|/2$"),
    ):
        pc = ax.pcolormesh(t2, r, v, shading="gouraud", norm=norm, cmap="RdBu_r")
        ax.plot(t, r[:, -1], "k", lw=1.5, label="a(t)")
        ax.plot(t, d.a_core.values, "-.", color="#ffd400", lw=1.6, label="a_core (core-shell interface)")
        ax.set_xscale("log")
        ax.set_ylim(0.0, 1.03 * float(np.nanmax(r)))
        ax.set_ylabel("current radius r")
        ax.set_title(label, fontsize=10)
        fig.colorbar(pc, ax=ax, label=f"stress (symlog: linear for |s| < {STRESS_LINTHRESH:g})")
    # the zero contour while the gel is stressed: once every |sigma_mean| < STRESS_LINTHRESH (the
    # settled gel, t > ~0.05) the sign of a residual of 1e-6 would draw a meaningless contour
    live = np.nanmax(np.abs(mean), axis=1) > STRESS_LINTHRESH
    axes[0].contour(t2[live], r[live], mean[live], levels=[0.0], colors="k", linestyles="--", linewidths=1.2)
    axes[0].plot([], [], "k--", lw=1.2, label=f"sigma_mean = 0 (while max |sigma_mean| > {STRESS_LINTHRESH:g})")
    axes[0].legend(fontsize=8, loc="upper left")
    axes[1].set_xlabel("t")
    fig.suptitle("stress map of swelling (blue compressive, red tensile)\n" + _title_params(ds), fontsize=10)
    fig.tight_layout()
    save_figure(fig, out)


def draw_isolines(ds, out, motion: dict, threshold) -> None:
    """r_phi(t) of the Dataset's levels (solid: advances then retreats; dashed: only retreats,
    from isoline_motion), a(t) black, a_core dotted; inset: the early times, zoomed in r."""
    plt = pyplot()
    d = ds.isel(time=ds.time.values > 0.0)
    t, a = d.time.values, d.r.values[:, -1]
    rp, tol = isoline_tracks(d, tuple(float(x) for x in d.level.values))
    fig, ax = plt.subplots(figsize=(8, 5.5))
    inset = ax.inset_axes([0.08, 0.42, 0.4, 0.5])
    cmap = plt.get_cmap("viridis")
    levels = d.level.values
    for j, lev in enumerate(levels):
        mo = isoline_motion(t, rp[:, j], tol[:, j], ds.attrs["a0"])
        ls = "-" if mo["kind"] == ADVANCE else ("--" if mo["kind"] == RETREAT else ":")
        colour = cmap(0.9 * j / (len(levels) - 1))
        for axis in (ax, inset):
            axis.plot(t, rp[:, j], ls, color=colour, lw=1.3, label=f"{lev:g}")
    for axis in (ax, inset):
        axis.plot(t, a, "k", lw=1.8, label="a(t)")
        axis.plot(t, d.a_core.values, ":", color="#ff4b4b", lw=1.5, label="a_core")
        axis.set_xscale("log")
    inset.set_xlim(t[0], 3e-5)
    inset.set_ylim(0.94, 1.36)
    inset.axhline(ds.attrs["a0"], color="0.5", lw=0.6)
    inset.tick_params(labelsize=7)
    inset.set_title("early times (grey: a_0)", fontsize=7)
    ax.set_xlabel("t")
    ax.set_ylabel("current radius r of the isoline")
    ax.set_ylim(0.0, 1.03 * float(np.nanmax(a)))
    ax.set_xlim(t[0], 0.1)  # settled by then (t99 = 0.03); the isolines are gone after 2e-3
    ax.legend(
        title="phi_f (solid: advances, then retreats;\ndashed: only retreats)",
        fontsize=7,
        title_fontsize=7,
        loc="lower right",
    )
    lo, hi = threshold if threshold else (np.nan, np.nan)
    fig.suptitle(
        f"porosity isolines during swelling: advance then retreat above a level in ({lo:g}, {hi:g})\n"
        + _title_params(ds),
        fontsize=10,
    )
    fig.tight_layout()
    save_figure(fig, out)


def _span(x) -> str:
    return f"{np.nanmin(x):.3g}..{np.nanmax(x):.3g}"


def stress_summary(ds, st) -> str:
    """The stress-map numbers docs/figures.md records (over the times with a core)."""
    core = np.isfinite(st["a_core"]) & (st["t"] > 0.0)
    c = {k: v[core] for k, v in st.items()}
    inside = c["r0"] > c["a_core"]
    k = int(np.argmax(inside))  # from the first time with r0 > a_core (if it holds to the end of the core)
    t_in = c["t"][k] if inside.any() and inside[k:].all() else float("nan")
    phi_r0 = [np.interp(st["r0"][i], ds.r.values[i], ds.phi_f.values[i]) for i in np.nonzero(core)[0]]
    return (
        f"core-shell times {c['t'][0]:.3g}..{c['t'][-1]:.3g} ({core.sum()} times): sign changes of sigma_mean "
        f"along r {sorted(set(c['n_sign'].tolist()))}; centre {_span(c['centre'])}, surface {_span(c['surface'])}; "
        f"-sigma_mean(a)/max core sigma_mean {_span(-c['surface'] / c['core_max'])}\n"
        f"  r0 > a_core from t = {t_in:.3g} (at t = {c['t'][0]:.3g}: r0 {c['r0'][0]:.4f}, a_core "
        f"{c['a_core'][0]:.4f}, a {c['a'][0]:.4f}); phi_f(r0) {_span(phi_r0)}; "
        f"(a - r0)/a {_span(1 - c['r0'] / c['a'])}\n"
        f"  anisotropy int tau dV / int |sigma_mean| dV: core {_span(c['aniso_core'])}, shell "
        f"{_span(c['aniso_shell'])}, shell/core {_span(c['aniso_shell'] / c['aniso_core'])}"
    )


def core_summary(ds, motion) -> str:
    """a_core against the isolines: its level, its motion, where and when it peaks."""
    phi0, phi_eq = 1.0 - 1.0 / ds.attrs["a0"] ** 3, 1.0 - 1.0 / ds.attrs["a_eq"] ** 3
    t, ac = ds.time.values, ds.a_core.values
    mo = isoline_motion(t, ac, np.zeros_like(ac), ds.attrs["a0"])
    m = np.isfinite(ac)
    return (
        f"a_core: the phi_f = (phi0 + phi_eq)/2 = {core_level(phi0, phi_eq):.4f} isoline; {mo['kind']} (no tolerance); "
        f"max {mo['r_max']:.4f} at t {mo['t_max']:.3g} (a there {np.interp(mo['t_max'], t, ds.r.values[:, -1]):.4f}), "
        f"last seen at t {t[m][-1]:.3g}"
    )


def swelling_maps(out) -> dict:
    """OUT: an existing directory; writes stress_map_swelling.png and porosity_isolines.png."""
    import os
    import time

    if not os.path.isdir(out):
        print(
            f"python -m sweep.paper_figures swelling_maps: error: {out} is not a directory; "
            "give an existing directory for the two figures",
            file=sys.stderr,
        )
        sys.exit(2)
    w0 = time.perf_counter()
    ds = swelling_fields()
    wall = time.perf_counter() - w0
    st = stress_structure(ds)
    motion, threshold = isoline_threshold(ds)
    draw_stress_map(ds, os.path.join(out, "stress_map_swelling.png"))
    draw_isolines(ds, os.path.join(out, "porosity_isolines.png"), motion, threshold)
    print(
        f"fields run: {ds.time.size} times, {ds.attrs['cells_fields']} cells (coarse {ds.attrs['cells_coarse']}), "
        f"{wall:.2f} s; a0 {ds.attrs['a0']:.5g}, a_eq {ds.attrs['a_eq']:.5g}"
    )
    print(stress_summary(ds, st))
    for lev, mo in motion.items():
        print(
            f"phi_f = {lev:.2f}: {mo['kind']}; max r_phi - birth {mo['advance']:+.2e} (tol {mo['tol']:.1e}) "
            f"at t {mo['t_max']:.3g}"
        )
    print(f"threshold (highest only-retreating level, lowest advancing level), default ladder: {threshold}")
    for cells in THRESHOLD_CELLS:
        print(f"threshold on one grid of {cells} cells (sign change of max r_phi - a_0): {converged_threshold(cells)}")
    print(core_summary(ds, motion))
    return {"stress": st, "motion": motion, "threshold": threshold}
