"""Paper figures drawn from per-step traces (issue #12): ``python -m sweep.paper_figures KIND OUT``.

KIND:
  family       evaporation-limited drying (paper Fig. 6): free drying and nine F_d* 1e5..1e3,
               panels a(t), F_d(t), phi_s(t), max_r s_theta(t), crossover times dashed, inset F_d(0)
  powerlaw     early-time free swelling, a/a_0 - 1 against t on log-log axes with the fitted exponent
  quasistatic  the closed-form quasi-static model against the full model at F_d* = 1

Each scene is solved once (run_scene with trace_rows: every accepted step of the finest grid).
Prints the numbers docs/figures.md records.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from sweep.plot import pyplot, save_figure
from sweep.scene import Scene, run_scene

# columns of a trace (kernels.state.TRACE_COLS; sweep.cli.TRACE_HEADER)
T, A, FD, PHI_S, S_MAX, MU_S, CAPPED = range(7)
# rows allocated for a trace (it stops filling when they run out): measured on the finest grid,
# free drying 1269 accepted steps, free swelling 124, F_d* = 1e3 80, F_d* = 1 54; spare rows
# cost only memory (7 floats each)
TRACE_ROWS = 200_000
FAMILY_FD = tuple(float(x) for x in np.logspace(5, 3, 9))
# The early-time swelling power law is fitted as (a/a_d - 1) ~ t**n, the paper's form (its
# experiments start from the dry bead; a_d = 1 in the model's units).  a/a_d - 1 starts at
# a_0 - 1 = 0.067 (mu*_0 = -5e3 is not bone dry), which flattens it until a - 1 >> a_0 - 1: at
# t = 1e-5, a - 1 = 0.4.  Window from there to 1e-3 (a - 1 = 2.4, a third of the way to a_eq = 6;
# swelling ends near t99 = 0.03); local exponents per decade there, measured: 0.395, 0.380.
POWER_WINDOW = (1e-5, 1e-3)
POWER_HALVES = ((1e-5, 1e-4), (1e-4, 1e-3))
A_DRY = 1.0


def trace_of(scene: Scene) -> tuple[dict, np.ndarray]:
    r = run_scene(scene, trace_rows=TRACE_ROWS)
    tr = np.asarray(r.pop("trace"))
    return r, tr[tr[:, T] > 0.0]  # t = 0 has no place on a log axis


def family(out) -> dict:
    plt = pyplot()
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


def power_fit(tr: np.ndarray, a_ref: float, lo: float, hi: float) -> float:
    """Least-squares slope of log(a/a_ref - 1) against log t over the steps with lo <= t <= hi."""
    m = (tr[:, T] >= lo) & (tr[:, T] <= hi)
    if m.sum() < 3:
        raise ValueError(f"only {int(m.sum())} steps in the window [{lo:g}, {hi:g}]")
    return float(np.polyfit(np.log(tr[m, T]), np.log(tr[m, A] / a_ref - 1.0), 1)[0])


def swelling_exponents(scene: Scene | None = None) -> tuple[dict, np.ndarray, float, list]:
    """Free swelling's trace, its exponent n on POWER_WINDOW and on each of POWER_HALVES."""
    r, tr = trace_of(scene or Scene(mu0=-5e3, mu=0.0))
    n = power_fit(tr, A_DRY, *POWER_WINDOW)
    return r, tr, n, [power_fit(tr, A_DRY, lo, hi) for lo, hi in POWER_HALVES]


def powerlaw(out) -> float:
    plt = pyplot()
    r, tr, n, halves = swelling_exponents()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.loglog(tr[:, T], tr[:, A] / A_DRY - 1.0, "k", lw=1.2, label="model, a/a_d - 1")
    ax.loglog(tr[:, T], tr[:, A] / r["a0"] - 1.0, color="0.6", lw=1.0, label="model, a/a_0 - 1 (for comparison)")
    m = (tr[:, T] >= POWER_WINDOW[0]) & (tr[:, T] <= POWER_WINDOW[1])
    t, y = tr[m, T], tr[m, A] / A_DRY - 1.0
    c = math.exp(np.mean(np.log(y) - n * np.log(t)))
    ax.loglog(
        t,
        3 * c * t**n,
        "--",
        color="#ff4b4b",
        lw=2,
        label=f"t^{n:.3f} on [{POWER_WINDOW[0]:g}, {POWER_WINDOW[1]:g}] (x3)",
    )
    ax.set_xlabel("t")
    ax.set_ylabel("a/a_d - 1")
    ax.set_title(f"free swelling, mu*_0 = -5e3 -> 0: n = {n:.3f} (paper: ~0.38)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, out)
    print(f"a0 {r['a0']:.5g}; n {n:.4f} on {POWER_WINDOW}; halves {[round(h, 4) for h in halves]} on {POWER_HALVES}")
    return n


def quasistatic(out) -> dict:
    from kernels.quasistatic import s_qs
    from solver.driver import run_quasi_static

    plt = pyplot()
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


KINDS = {"family": family, "powerlaw": powerlaw, "quasistatic": quasistatic}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2 or argv[0] not in KINDS:
        print(
            f"python -m sweep.paper_figures: error: expected KIND OUT; KIND one of {', '.join(KINDS)}",
            file=sys.stderr,
        )
        return 2
    KINDS[argv[0]](argv[1])
    return 0


if __name__ == "__main__":
    sys.exit(main())
