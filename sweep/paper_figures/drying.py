"""Evaporation-limited drying (paper Fig. 6: the family) and the quasi-static appendix figure."""

from __future__ import annotations

import math

import numpy as np

from sweep.plot import figures, save_figure
from sweep.scene import Scene

from .common import FD, PHI_S, S_MAX, A, T, trace_of

FAMILY_FD = tuple(float(x) for x in np.logspace(5, 3, 9))


def family(out) -> dict:
    plt = figures()
    runs = [(math.inf, *trace_of(Scene(mu0=0.0, mu=-5e3)))]
    runs += [(fd, *trace_of(Scene(mu0=0.0, mu=-5e3, fd_star=fd))) for fd in FAMILY_FD]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5), sharex=True)
    cmap = plt.get_cmap("viridis")
    cols = ("a", "F_d", r"$\phi_f(a, t)$", r"$\max_r\ \sigma'_\theta$")
    numbers = {}
    for k, (fd, r, tr) in enumerate(runs):
        colour = "k" if math.isinf(fd) else cmap(0.85 * (k - 1) / (len(FAMILY_FD) - 1))
        label = "free" if math.isinf(fd) else f"{fd:.3g}"
        for ax, c in zip(axes.flat, (A, FD, PHI_S, S_MAX)):
            ax.plot(tr[:, T], tr[:, c], color=colour, lw=1.2, label=label)
            tc = r.get("t_crossover")
            if tc is not None and math.isfinite(tc):
                ax.axvline(tc, color=colour, ls="--", lw=0.7)
        numbers[label] = (r.get("t_crossover"), r["max_s_theta"], r.get("t_max_s_theta"), r.get("fd_initial"))
    for ax, name in zip(axes.flat, cols):
        ax.set_xscale("log")
        ax.set_ylabel(name)
    axes[0, 1].set_yscale("log")
    axes[1, 1].set_yscale("log")
    for ax in axes[1]:
        ax.set_xlabel("t")
    axes[1, 0].legend(title="F_d*", fontsize=7, ncol=2, loc="center left")  # the empty middle
    # between the free-drying curve (F_d > 1e8 at t < 1e-8) and the plateaus (F_d <= 1e5)
    inset = axes[0, 1].inset_axes([0.13, 0.53, 0.26, 0.19])
    fds = np.array([fd for fd, _, _ in runs[1:]])
    f0 = np.array([r["fd_initial"] for _, r, _ in runs[1:]])
    inset.loglog(fds, f0, "o-", ms=3)
    inset.set_xlabel("F_d*", fontsize=7)
    inset.set_ylabel("F_d(0)", fontsize=7)
    inset.tick_params(labelsize=6)
    fig.suptitle("evaporation-limited drying, mu*_0 = 0 -> -5e3 (dashed: crossover t_c)")
    fig.tight_layout()
    save_figure(fig, out)
    for label, (tc, smax, tmax, f0) in numbers.items():
        print(f"F_d* {label:>8}: t_c {tc}  max s_theta {smax:.4g} at t {tmax}  F_d(0) {f0}")
    return numbers


def quasistatic(out) -> dict:
    from kernels.quasistatic import s_qs
    from solver.driver import run_quasi_static

    plt = figures()
    scene = Scene(mu0=0.0, mu=-5e3, fd_star=1.0)
    r, tr = trace_of(scene)  # a trace always runs the full model (solver.resolution.uses_quasi_static)
    qs = run_quasi_static(scene)
    a0, aeq = qs["a0"], qs["a_eq"]
    t = np.linspace(0.0, tr[-1, T], 400)
    a_qs = np.maximum(a0 - scene.fd_star * t, aeq)
    # the closed form on the full model's own steps: the largest gaps
    a_qs_tr = np.maximum(a0 - scene.fd_star * tr[:, T], aeq)
    da = float(np.max(np.abs(tr[:, A] - a_qs_tr)))
    ds = float(np.max(np.abs(tr[:, S_MAX] - s_qs(a_qs_tr))))
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    ax1.plot(tr[:, T], tr[:, A], "k", lw=1.5, label="full model")
    ax1.plot(t, a_qs, "--", color="#ff4b4b", lw=1.5, label="quasi-static")
    ax2.plot(tr[:, T], tr[:, S_MAX], "k", lw=1.5, label="full model")
    ax2.plot(t, s_qs(a_qs), "--", color="#ff4b4b", lw=1.5, label="quasi-static")
    for ax, name in ((ax1, "a"), (ax2, r"$\max_r\ \sigma'_\theta$")):
        ax.set_xlabel("t (linear: a_qs falls at the constant rate F_d*)")
        ax.set_ylabel(name)
        ax.legend()
    fig.suptitle("drying mu*_0 = 0 -> -5e3 at F_d* = 1: quasi-static against full model")
    fig.tight_layout()
    save_figure(fig, out)
    nums = {
        "full": (r["max_s_theta"], r.get("t_max_s_theta"), r.get("t_crossover")),
        "qs": (qs["max_s_theta"], qs.get("t_max_s_theta"), qs.get("t_crossover")),
        "max_gap": (da, ds),
    }
    print(f"max s_theta, t of max, t_c: full {nums['full']}  quasi-static {nums['qs']}")
    print(f"max |a - a_qs| {da:.3g}, max |max_r s_theta - s_qs| {ds:.3g}")
    return nums


# The max-stress curve (paper Fig. drying_model_fracture): the studies studies/max_stress_curve.toml
# (converged, grid ladder) and studies/max_stress_curve_paper.toml (the paper's Eulerian grid at 100
# and 300 cells) are run and drawn by the Makefile (`sweep run`, `sweep plot --compare`); this
# prints the numbers docs/figures.md records from the two results.
MAX_STRESS_AT = (1.0, 1e2, 1e3, 1e4, 5e4, 1e5, 1.2e5, 1.5e5, 1e6, 1e7)


def _nearest(ds, fd: float):
    fds = ds["fd_star"].values
    finite = np.isfinite(fds) & ~ds["free_drying"].values.astype(bool) if "free_drying" in ds else np.isfinite(fds)
    k = int(np.argmin(np.where(finite, np.abs(np.log(np.where(finite, fds, 1.0)) - math.log(fd)), np.inf)))
    return k, float(fds[k])


def max_stress_summary(converged_path) -> dict:
    """Numbers of the max-stress figure from the converged result and, beside it, its ``_paper``
    twin (same name + ``_paper``): max s_theta at MAX_STRESS_AT with the ladder's error, the free
    drying value, the smallest F_d* whose maximum is at t = 0, and on the paper's grid the values
    at 100 and 300 cells and the largest jump between neighbouring F_d*."""
    from pathlib import Path

    import xarray as xr

    path = Path(converged_path)
    paper = path.with_name(path.stem + "_paper" + path.suffix)
    out = {}
    with xr.open_dataset(path) as ds:
        free = ds["free_drying"].values.astype(bool) if "free_drying" in ds else ~np.isfinite(ds["fd_star"].values)
        s, e = ds["max_s_theta"].values, ds["max_s_theta_err"].values
        t0 = ds["t_max_s_theta"].values
        for fd in MAX_STRESS_AT:
            k, at = _nearest(ds, fd)
            out[f"converged {at:.3g}"] = (float(s[k]), float(e[k]), float(t0[k]))
        out["converged free"] = (float(s[free][0]), float(e[free][0]), float(t0[free][0]))
        at_zero = [float(f) for f, t, fr in zip(ds["fd_star"].values, t0, free) if not fr and t == 0.0]
        out["smallest F_d* with the maximum at t = 0"] = min(at_zero) if at_zero else None
        out["resolved"] = int((ds["resolved"].values == 1).sum()), int(ds.sizes["fd_star"])
        out["largest relative error estimate"] = float(np.nanmax(e / s))
    if paper.exists():
        with xr.open_dataset(paper) as pp:
            fds = pp["fd_star"].values
            pfree = pp["free_drying"].values.astype(bool) if "free_drying" in pp else ~np.isfinite(fds)
            for j, n in enumerate(pp["cells"].values):
                sp = pp["max_s_theta"].isel(cells=j).values
                fin = np.nonzero(~pfree)[0]
                jumps = np.abs(np.diff(sp[fin]))
                i = int(np.argmax(jumps))
                out[f"paper grid {int(n)} cells"] = {
                    "free": float(sp[pfree][0]),
                    **{f"{fd:.3g}": float(sp[_nearest(pp, fd)[0]]) for fd in (1e3, 1e4, 1e5, 1e6)},
                    "largest jump": (
                        float(fds[fin][i]),
                        float(fds[fin][i + 1]),
                        float(sp[fin][i]),
                        float(sp[fin][i + 1]),
                    ),
                }
    for k, v in out.items():
        print(f"{k}: {v}")
    return out
