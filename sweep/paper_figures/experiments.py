"""The experiment figures' model curves in lab units.

Paper Figs. swelling_experiment (a and its inset), drying_experiment (a, b) and
drying_experiment_free (app:freedrying).
The paper's values (Sec. III.B): alpha 250, chi 0.4 (the Scene defaults), Omega_f/Omega_p = 1.09e-4
(fitted to the beads' final sizes, +-7 % between beads), RH = 0.6 in the dry state, the scales of
sweep.units.Scales (k0 8.0e-20 m^2, T 295 K, eta 1e-3 Pa s, Omega_f 2.99e-29 m^3).  One dry radius
for every bead: a_d = 0.76 mm, the bead of the paper's Fig. 1 (the paper's beads differ by a few
%, its tau by ~20 %; we have no per-bead sizes).  Drying in air at RH = 0.6 too: the paper gives
no RH for the drying room, and 0.6 is the RH it assumes for the beads' dry state in the same air.
"""

from __future__ import annotations

import math

import numpy as np

from sweep.plot import CURVE_COLOURS, figures, save_figure
from sweep.scene import Scene
from sweep.units import Scales, dimensional_twins, mu_from_rh

from .common import FD, A, T, trace_of
from .swelling import A_DRY, POWER_HALVES, POWER_WINDOW, power_fit

EXP_OMEGA = 1.09e-4
EXP_RH = 0.6
EXP_A_D = "0.76 mm"
# the paper's three drying beads: dimensionless F_d* and the measured rates it gives in mm/h
EXP_FD = (50.8, 38.6, 48.2)
EXP_RATE_MM_H = (0.284, 0.234, 0.232)
EXP_TAU_S = 4.5e5  # the paper's tau for these beads (+-20 %)
EXP_SWOLLEN = 6.4  # the paper's Fig. 1: swollen radius 6.4 a_d
EXP_DRY_H = 15.0  # "our experiments take ~15 h"
M_TO_MM, S_TO_H = 1e3, 1.0 / 3600.0
MS_TO_MM_H = 3.6e6
OMEGA_TEXT = "1.09e-4"
# the inset from 1e-3 h (3.6 s, 7e-9 tau) on: before that a/a_d - 1 sits at a0 - 1 = 0.084 (RH 0.6
# is not bone dry), a flat line over ten decades that would hide the power law
INSET_FROM_H = 1e-3


def experiment_scales() -> Scales:
    return Scales(a_d=EXP_A_D)


def experiment_mu_air() -> float:
    """mu* of air at RH = 0.6: ln(0.6)/omega (sweep.units.mu_from_rh), -4686.5."""
    return mu_from_rh(EXP_RH, EXP_OMEGA)


def experiment_scene(kind: str, fd_star: float = math.inf) -> Scene:
    """'swelling': dry bead (RH 0.6) immersed in water; 'drying': swollen bead (mu* = 0) into air."""
    mu_air = experiment_mu_air()
    if kind == "swelling":
        return Scene(mu0=mu_air, mu=0.0, omega_ratio=EXP_OMEGA)
    return Scene(mu0=0.0, mu=mu_air, omega_ratio=EXP_OMEGA, fd_star=fd_star)


def lab_run(scene: Scene, scales: Scales | None = None) -> dict:
    """One scene's trace in lab units: run_scene's result with its dimensional twins
    (sweep.units.dimensional_twins: t99_h, a_eq_mm, fd_max_mm_h, tau_s, ...) and the trace columns
    t_s, t_h, a_mm, fd_mm_h (converted by the same Scales), from t = 0 (a0) on."""
    scales = scales or experiment_scales()
    w = scene.omega_ratio
    r, tr = trace_of(scene)
    out = dimensional_twins(r, scales, scene)
    t = np.concatenate(([0.0], tr[:, T]))  # a(0) = a0: the linear-time plots start there
    a = np.concatenate(([r["a0"]], tr[:, A]))
    out.update(
        trace=tr,
        t_s=scales.time_s(t, w),
        a_mm=scales.length_m(a) * M_TO_MM,
        fd_t_s=scales.time_s(tr[:, T], w),  # F_d has no value at t = 0
        fd_mm_h=scales.rate_m_s(tr[:, FD], w) * MS_TO_MM_H,
    )
    out["t_h"] = out["t_s"] * S_TO_H
    return out


def _save_titled(fig, out, title, set_title=None):
    """The figure titled (9 pt, by ``set_title``: fig.suptitle unless given, e.g. a single axes'
    set_title), its layout tightened, saved to ``out``."""
    (fig.suptitle if set_title is None else set_title)(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, out)


def swelling_experiment_numbers() -> dict:
    """The swelling bead in lab units, with the early-time exponent of (a/a_d - 1) ~ t**n fitted
    as swelling_exponents fits it (power_fit on POWER_WINDOW and POWER_HALVES, in units of tau: the
    exponent is unit-free), on the one trace of lab_run."""
    out = lab_run(experiment_scene("swelling"))
    tr = out["trace"]
    out["n"] = power_fit(tr, A_DRY, *POWER_WINDOW)
    out["n_halves"] = [power_fit(tr, A_DRY, lo, hi) for lo, hi in POWER_HALVES]
    return out


def swelling_experiment(out) -> dict:
    plt = figures()
    s = swelling_experiment_numbers()
    tau = s["tau_s"]
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.plot(s["t_h"], s["a_mm"], "k--", lw=1.5, label="model")
    ax.axhline(s["a_eq_mm"], color="0.6", lw=0.8, ls=":")
    ax.axvline(s["t99_h"], color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("t (h)")
    ax.set_ylabel("a (mm)")
    ax.set_xlim(0, 2.0 * s["t99_h"])
    ax.text(s["t99_h"], 0.9 * s["a_eq_mm"], f" t99 = {s['t99_h']:.2f} h", fontsize=8)
    ax.text(0.02 * s["t99_h"], s["a_eq_mm"] * 1.01, f"a_eq = {s['a_eq']:.3f} a_d = {s['a_eq_mm']:.2f} mm", fontsize=8)
    inset = ax.inset_axes([0.5, 0.12, 0.45, 0.45])
    tr = s["trace"]
    th = tr[:, T] * tau * S_TO_H
    shown = th >= INSET_FROM_H
    inset.loglog(th[shown], tr[shown, A] - 1.0, "k--", lw=1.0)
    lo, hi = POWER_WINDOW
    m = (tr[:, T] >= lo) & (tr[:, T] <= hi)
    c = math.exp(np.mean(np.log(tr[m, A] - 1.0) - s["n"] * np.log(th[m])))
    inset.loglog(th[m], 2 * c * th[m] ** s["n"], color="#ff4b4b", lw=1.5, label=f"t^{s['n']:.3f} (x2)")
    inset.set_xlabel("t (h)", fontsize=7)
    inset.set_ylabel("a/a_d - 1", fontsize=7)
    inset.tick_params(which="both", labelsize=6)
    inset.legend(fontsize=7, loc="upper left")
    title = (
        f"swelling in water: a_d = 0.76 mm, RH 0.6 -> water, omega = {OMEGA_TEXT}, alpha 250, chi 0.4;\n"
        f"k0 8.0e-20 m^2, T 295 K: tau = {tau:.3g} s (paper ~4.5e5 s)"
    )
    _save_titled(fig, out, title, ax.set_title)
    n1, n2 = s["n_halves"]
    print(
        f"tau {tau:.4g} s ({tau / EXP_TAU_S - 1:+.1%} from the paper's 4.5e5 s); mu*_0 {experiment_mu_air():.5g}; "
        f"a0 {s['a0']:.4f} a_d = {s['a0_mm']:.3f} mm; a_eq {s['a_eq']:.4f} a_d = {s['a_eq_mm']:.3f} mm "
        f"(paper {EXP_SWOLLEN} a_d); t50 {s['t50_h']:.3g} h, t90 {s['t90_h']:.3g} h, t99 {s['t99_h']:.3g} h; "
        f"n {s['n']:.4f} on {POWER_WINDOW} tau = {lo * tau:.3g}..{hi * tau:.3g} s (halves {n1:.4f}, {n2:.4f})"
    )
    return s


def drying_experiment_runs() -> list:
    """The paper's three drying beads (EXP_FD) with our one a_d and omega: one lab_run each."""
    return [lab_run(experiment_scene("drying", fd)) for fd in EXP_FD]


def drying_experiment(out) -> list:
    plt = figures()
    runs = drying_experiment_runs()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    for k, (r, fd, paper) in enumerate(zip(runs, EXP_FD, EXP_RATE_MM_H)):
        colour = CURVE_COLOURS[(3, 1, 4)[k]]  # blue, orange, purple: the paper's order of colours
        label = f"F_d* = {fd:g}: {r['fd_star_mm_h']:.3f} mm/h (paper {paper} mm/h)"
        ax1.plot(r["t_h"], r["a_mm"], "--", color=colour, lw=1.5, label=label)
        ax2.plot(r["fd_t_s"] * S_TO_H, r["fd_mm_h"], "--", color=colour, lw=1.5, label=label)
        ax2.axhline(paper, color=colour, lw=0.6, ls=":")
        for ax in (ax1, ax2):
            ax.axvline(r["t_crossover_h"], color=colour, lw=0.7, ls="-.")
    ax1.set_ylabel("a (mm)")
    ax2.set_ylabel("drying flux F_d (mm/h)")
    ax2.set_ylim(0, 1.2 * max(EXP_RATE_MM_H))
    for ax in (ax1, ax2):
        ax.set_xlabel("t (h)")
        ax.set_xlim(0, 1.15 * max(r["t_crossover_h"] for r in runs))
    ax1.legend(fontsize=7, loc="upper right")
    ax2.text(
        0.02, 0.03, "dotted: the paper's measured rates; dash-dot: crossover t_c", fontsize=7, transform=ax2.transAxes
    )
    title = (
        f"evaporation-limited drying of the swollen bead (a_d = 0.76 mm, omega = {OMEGA_TEXT}) in air at "
        f"RH {EXP_RH}, F_d* = {', '.join(f'{x:g}' for x in EXP_FD)}; tau = {runs[0]['tau_s']:.3g} s"
    )
    _save_titled(fig, out, title)
    print(f"rate scale a_d/tau {runs[0]['rate_scale_m_s'] * MS_TO_MM_H:.5g} mm/h; a0 {runs[0]['a0_mm']:.3f} mm")
    for r, fd, paper in zip(runs, EXP_FD, EXP_RATE_MM_H):
        print(
            f"F_d* {fd:g}: {r['fd_star_mm_h']:.4f} mm/h (paper {paper}, {r['fd_star_mm_h'] / paper - 1:+.1%}; "
            f"the paper's a_d/tau for this bead {paper / fd:.4g} mm/h); "
            f"t_c {r['t_crossover_h']:.3f} h, t90 {r['t90_h']:.3f} h, "
            f"t99 {r['t99_h']:.3f} h (experiments ~{EXP_DRY_H:g} h), "
            f"a_final {r['a_final_mm']:.3f} mm"
        )
    return runs


def free_drying_experiment_numbers() -> dict:
    """The same swollen bead dried freely (F_d* -> inf), with the mean flux over 99 % of the drying,
    0.99 (a0 - a_eq) / t99 in mm/h (the peak, fd_max, is the first step's: grid-dependent, F_d ~
    t**-0.5, see the family figure)."""
    r = lab_run(experiment_scene("drying"))
    r["fd_mean_mm_h"] = 0.99 * (r["a0_mm"] - r["a_eq_mm"]) / r["t99_h"]
    return r


def free_drying_experiment(out) -> dict:
    plt = figures()
    r = free_drying_experiment_numbers()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    a_d_mm = r["a_d_mm"]
    ax1.plot(r["t_s"] / 60.0, r["a_mm"] / a_d_mm, "k", lw=1.5, label="model, free drying")
    ax1.axvline(r["t99_s"] / 60.0, color="0.5", lw=0.8, ls=":")
    ax1.text(r["t99_s"] / 60.0, 0.5 * (r["a0"] + r["a_eq"]), f" t99 = {r['t99_s']:.0f} s", fontsize=8)
    ax1.axhline(r["a_eq"], color="0.5", lw=0.8, ls=":")
    ax1.set_xlim(0, r["t_s"][-1] / 60.0)
    ax1.set_xlabel("t (min)")
    ax1.set_ylabel("a/a_d")
    ax2.loglog(r["fd_t_s"], r["fd_mm_h"], "k", lw=1.2, label="model, free drying")
    ax2.axhline(EXP_RATE_MM_H[0], color=CURVE_COLOURS[3], ls=":", lw=1.0, label="experiment, 0.284 mm/h")
    ax2.axhline(r["fd_mean_mm_h"], color="0.5", ls="--", lw=0.8, label=f"mean to t99, {r['fd_mean_mm_h']:.0f} mm/h")
    ax2.text(2e-8, 3e4, "t < 1e-3 s: the surface cells'\nstaircase (grid-dependent)", fontsize=7)
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("drying flux F_d (mm/h)")
    ax2.legend(fontsize=7, loc="lower left")
    title = (
        f"free drying (F_d* -> inf) of the swollen bead of the drying figure: a_d = 0.76 mm, omega = {OMEGA_TEXT}, "
        f"RH {EXP_RH}; tau = {r['tau_s']:.3g} s"
    )
    _save_titled(fig, out, title)
    print(
        f"free drying: t50 {r['t50_s']:.3g} s, t90 {r['t90_s']:.3g} s, "
        f"t99 {r['t99_s']:.3g} s ({r['t99_s'] / 60:.3g} min); "
        f"mean flux to t99 {r['fd_mean_mm_h']:.4g} mm/h ({r['fd_mean_mm_h'] / EXP_RATE_MM_H[0]:.3g} x 0.284 mm/h); "
        f"first-step (peak) flux {r['fd_max_mm_h']:.3g} mm/h (grid-dependent)"
    )
    return r
