"""The early-time swelling power law (the model curve of the paper's swelling-experiment inset)."""

from __future__ import annotations

import math

import numpy as np

from sweep.plot import figures, save_figure
from sweep.scene import Scene

from .common import A, T, trace_of

# The early-time swelling power law is fitted as (a/a_d - 1) ~ t**n, the paper's form (its
# experiments start from the dry bead; a_d = 1 in the model's units).  a/a_d - 1 starts at
# a_0 - 1 = 0.067 (mu*_0 = -5e3 is not bone dry), which flattens it until a - 1 >> a_0 - 1: at
# t = 1e-5, a - 1 = 0.4.  Window from there to 1e-3 (a - 1 = 2.4, a third of the way to a_eq = 6;
# swelling ends near t99 = 0.03); local exponents per decade there, measured: 0.395, 0.380.
POWER_WINDOW = (1e-5, 1e-3)
POWER_HALVES = ((1e-5, 1e-4), (1e-4, 1e-3))
A_DRY = 1.0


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
    plt = figures()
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
