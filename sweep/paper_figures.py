"""Paper figures drawn from per-step traces (issue #12): ``python -m sweep.paper_figures KIND OUT``.

KIND:
  family       evaporation-limited drying (paper Fig. 6): free drying and nine F_d* 1e5..1e3,
               panels a(t), F_d(t), phi_s(t), max_r s_theta(t), crossover times dashed, inset F_d(0)
  powerlaw     early-time free swelling, a/a_0 - 1 against t on log-log axes with the fitted exponent
  quasistatic  the closed-form quasi-static model against the full model at F_d* = 1
  drysize      dry-size appendix: equilibrium contributions against mu*, a_air against Omega_f/Omega_p
               for several RH with its Omega_f/Omega_p -> 0 limit, and their relative error
  mirror       normalised progress (a - a_0)/(a_eq - a_0) of swelling and drying, small pair
               mu* -5e3 <-> -4.3e3 against the large pair -5e3 <-> 0
  swelling_experiment     the paper's swelling-experiment model curve in lab units: a (mm) against
                          t (h) for a_d = 0.76 mm, inset a/a_d - 1 on log-log axes with its exponent
  drying_experiment       the paper's three evaporation-limited drying beads (F_d* = 50.8, 38.6,
                          48.2): a (mm) and F_d (mm/h) against t (h), crossover times marked
  free_drying_experiment  the same bead dried freely (app:freedrying): a/a_d against t (min), F_d
                          (mm/h) against t (s)
  swelling_maps  OUT a directory: stress_map_swelling.png (app:stressmap: sigma_mean and
               sigma_shear over log t and r, symlog colours, zero of sigma_mean dashed) and
               porosity_isolines.png (app:coreshell: r_phi(t), a(t), inset early times), both
               from one fields run of free swelling (run_scene(scene, fields_at=MAP_TIMES))

Each scene is solved once (run_scene with trace_rows: every accepted step of the finest grid;
swelling_maps: with fields_at).
Prints the numbers docs/figures.md records.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from sweep.fields import isolines, log_times
from sweep.plot import CURVE_COLOURS, pyplot, save_figure
from sweep.scene import Scene, run_scene
from sweep.units import Scales, dimensional_twins, mu_from_rh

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


# ---- dry-size appendix (app:drysize) and the small swelling/drying pair (app:smallswelling) ----
# Figures `drysize` and `mirror` (issue #12); tests: tests/sweep/test_figures_equilibrium.py.
# The equilibrium is kernels.laws.a_eq (eq. 29, no time integration); its omega -> 0 limit is
# fh_limit_a below, the only new solver.
DRY_RH = (0.3, 0.5, 0.6, 0.7, 0.9, 0.95, 0.99)
DRY_OMEGAS = tuple(float(x) for x in np.logspace(-6, -2, 41))
DRY_MU_TOP = tuple(-float(x) for x in np.logspace(4, -1, 101))  # mu* from -1e4 to -1e-1
# The paper's threshold: "for mu* less than about -1e2 the mechanical contributions ... become
# negligible".
MU_NEGLIGIBLE = -1e2
# max over a of the elastic stress (a^2 - 1)/a^3: 2/(3 sqrt 3) at a = sqrt 3 (the quasi-static
# appendix's number)
S_ELASTIC_MAX = 2.0 / (3.0 * math.sqrt(3.0))


def equilibrium_material() -> Scene:
    """The paper's material (the Scene defaults: omega_ratio 1.28e-4, alpha 250, chi 0.4, beta 1.5)."""
    return Scene(mu0=-5e3, mu=-4.3e3)


def fh_limit_a(rh: float, alpha: float, chi: float) -> float:
    """Equilibrium radius in air for Omega_f/Omega_p -> 0 at relative humidity rh in (0, 1).

    Eq. 29, s_r(a) = Pi(a^3) + mu*, times w = Omega_f/Omega_p with mu* = ln(RH)/w and
    Pi = -(1/w) B(1/J): w (a^2 - 1)/a^3 = -B(1/J) + ln RH.  As w -> 0 the elastic term vanishes
    and the Flory-Huggins condition B(1/J) = 1/J + ln(1 - 1/J) - 1/(alpha J) + chi/J^2 = ln RH
    remains.  B rises from -inf (J -> 1+) to 0- (J -> inf) for chi below the critical value, so
    for 0 < RH < 1 the root is unique; brentq on z = ln(J - 1) in [-60, 60] (J - 1 from 9e-27 to
    1e26), with ln(1 - 1/J) = -ln(1 + e^-z) (no cancellation at either end; z - ln(1 + e^z)
    loses 1e-15 absolute near swollen, measured).
    """
    from scipy.optimize import brentq

    from kernels.laws import mixing_bracket

    if not (0.0 < rh < 1.0):
        raise ValueError(f"RH must lie in (0, 1) for a finite size in air, got {rh!r}")
    ln_rh = math.log(rh)

    def g(z):
        x = 1.0 / (1.0 + math.exp(z))
        return mixing_bracket(x, -math.log1p(math.exp(-z)), x / alpha, chi) - ln_rh

    z = brentq(g, -60.0, 60.0, xtol=1e-14, rtol=1e-15, maxiter=500)
    return (1.0 + math.exp(z)) ** (1.0 / 3.0)


def drysize_leading(rh: float, w: float, alpha: float, chi: float) -> float:
    """Leading-order relative error a_air(w)/a_air(0) - 1 of the omega -> 0 limit, -s/(3 J K).

    Linearising eq. 29 about the limit J_0: s(a_0) = Pi(J_0 + dJ) + mu* = -K(J_0) dJ with
    K = -dPi/dJ (kernels.laws.osmotic_stiffness, proportional to 1/w), so dJ = -s/K and
    da/a = dJ/(3 J): the elastic stress over the osmotic stiffness, first order in w, negative
    (elasticity pulls the network in).  With Pi(J_0) = -mu* it is -(s/|mu*|)/(3 n),
    n = -d ln Pi/d ln J; n >= 1 on this material (measured on J - 1 in 1e-10..1e8: min 1.0000003
    at J = 1e8, where x/alpha dominates Pi; larger towards dry), so |da/a| <= S_ELASTIC_MAX/(3 |mu*|) at leading order.
    """
    from kernels.laws import osmotic_stiffness

    a0 = fh_limit_a(rh, alpha, chi)
    J0 = a0**3
    return -((a0 * a0 - 1.0) / J0) / (3.0 * J0 * float(osmotic_stiffness(J0, w, alpha, chi)))


def drysize_map(rhs=DRY_RH, omegas=DRY_OMEGAS, material: Scene | None = None) -> dict:
    """a_air(RH, w) = a_eq(ln(RH)/w, w) (eq. 29), its w -> 0 limit, their relative difference and
    its leading-order term, each an array (len(rhs), len(omegas)); mu* too."""
    from kernels.laws import a_eq
    from sweep.units import mu_from_rh

    m = material or equilibrium_material()
    rhs, omegas = np.asarray(rhs, float), np.asarray(omegas, float)
    mu = np.array([[mu_from_rh(rh, w) for w in omegas] for rh in rhs])
    a = np.array([[a_eq(mu[i, j], w, m.alpha, m.chi) for j, w in enumerate(omegas)] for i in range(len(rhs))])
    a_lim = np.array([fh_limit_a(rh, m.alpha, m.chi) for rh in rhs])
    lead = np.array([[drysize_leading(rh, w, m.alpha, m.chi) for w in omegas] for rh in rhs])
    return {"rh": rhs, "omega": omegas, "mu": mu, "a": a, "a_lim": a_lim, "err": a / a_lim[:, None] - 1.0, "lead": lead}


def equilibrium_contributions(mus=DRY_MU_TOP, material: Scene | None = None) -> dict:
    """The terms of the equilibrium state at the material's omega_ratio: sigma' = (a^2 - 1)/a^3,
    p = sigma' (sigma_r = sigma' - p = 0 at equilibrium), Pi(a^3) = sigma' - mu*, and mu*."""
    from kernels.laws import a_eq, osmotic_pressure

    m = material or equilibrium_material()
    mus = np.asarray(mus, float)
    a = np.array([a_eq(mu, m.omega_ratio, m.alpha, m.chi) for mu in mus])
    s = (a * a - 1.0) / a**3
    Pi = np.array([osmotic_pressure(x**3, m.omega_ratio, m.alpha, m.chi) for x in a])
    return {"mu": mus, "a": a, "s": s, "p": s.copy(), "Pi": Pi}


def drysize(out) -> dict:
    plt = pyplot()
    m = equilibrium_material()
    top = equilibrium_contributions(material=m)
    d = drysize_map(material=m)
    fig, (ax1, ax2, ax3) = plt.subplots(3, 1, figsize=(6.4, 10))
    x = -top["mu"]
    ax1.loglog(x, np.abs(top["s"]), color="#1f77b4", lw=2.5, label=r"$|\sigma'|$")
    ax1.loglog(x, np.abs(top["p"]), "--", color="#ff7f0e", lw=1.5, label=r"$|p|$ (= $\sigma'$ at equilibrium)")
    ax1.loglog(x, x, color="k", lw=1.5, label=r"$|\mu^\star|$")
    ax1.loglog(x, np.abs(top["Pi"]), ":", color="#2ca02c", lw=2.5, label=r"$|\Pi|$")
    ax1.axvline(-MU_NEGLIGIBLE, color="0.6", lw=0.8)
    ax1.set_xlabel(r"$-\mu^\star$")
    ax1.set_ylabel("magnitude (units kT/Omega_p)")
    ax1.set_title(
        f"equilibrium state, Omega_f/Omega_p = {m.omega_ratio:g}, alpha = {m.alpha:g}, chi = {m.chi:g}", fontsize=9
    )
    ax1.legend(fontsize=8)
    cmap = plt.get_cmap("viridis")
    for i, rh in enumerate(d["rh"]):
        c = cmap(i / (len(d["rh"]) - 1))
        ax2.semilogx(d["omega"], d["a"][i], color=c, lw=1.5, label=f"RH {rh:g}")
        ax2.axhline(d["a_lim"][i], color="0.5", ls="--", lw=1.0)
        ax3.loglog(d["omega"], np.abs(d["err"][i]), color=c, lw=1.5)
        w100 = math.log(rh) / MU_NEGLIGIBLE  # the omega at which mu* = -1e2 for this RH
        if d["omega"][0] <= w100 <= d["omega"][-1]:
            e100 = math.exp(np.interp(math.log(w100), np.log(d["omega"]), np.log(np.abs(d["err"][i]))))
            ax3.plot([w100], [e100], "o", color=c, ms=5, mfc="none")
    ax2.set_xlabel("Omega_f/Omega_p")
    ax2.set_ylabel("a_air (units a_d)")
    ax2.set_title("equilibrium size in air; dashed grey: the limit Omega_f/Omega_p -> 0", fontsize=9)
    ax2.legend(fontsize=7, ncol=2, loc="lower left", bbox_to_anchor=(0.0, 0.52))  # between 1.35 and 1.65
    ax3.set_xlabel("Omega_f/Omega_p")
    ax3.set_ylabel("|a_air / a_air(0) - 1|")
    ax3.set_title("relative error of the limit (circles: mu* = ln(RH)/omega = -1e2)", fontsize=9)
    fig.tight_layout()
    save_figure(fig, out)
    below = d["mu"] < MU_NEGLIGIBLE
    worst_below = float(np.max(np.abs(d["err"][below])))
    worst_above = float(np.max(np.abs(d["err"][~below])))
    ratio = d["err"] / d["lead"]
    from kernels.laws import a_eq

    a_50, a_43 = a_eq(-5e3, m.omega_ratio, m.alpha, m.chi), a_eq(-4.3e3, m.omega_ratio, m.alpha, m.chi)
    print(f"a_eq(mu* = -5e3) {a_50:.5f}, a_eq(mu* = -4.3e3) {a_43:.5f} (paper: 1.067 and 1.078)")
    k = int(np.argmin(np.abs(top["mu"] - MU_NEGLIGIBLE)))
    print(
        f"top, at mu* = {top['mu'][k]:.4g}: sigma' = p = {top['s'][k]:.4g}, |Pi| = {top['Pi'][k]:.5g}, "
        f"sigma'/|mu*| = {top['s'][k] / -top['mu'][k]:.3g}"
    )
    j = int(np.argmin(np.abs(top["s"] / -top["mu"] - 1.0)))
    print(f"top: sigma' = |mu*| near mu* = {top['mu'][j]:.3g} (a_eq {top['a'][j]:.3g})")
    for i, rh in enumerate(d["rh"]):
        print(
            f"RH {rh:g}: a_air(0) {d['a_lim'][i]:.6f}; a_air/a_air(0) - 1 = {d['err'][i, 0]:.3e} at "
            f"omega 1e-6 (mu* {d['mu'][i, 0]:.3g}) .. {d['err'][i, -1]:.3e} at 1e-2 (mu* {d['mu'][i, -1]:.3g})"
        )
    print(
        f"max |error| where mu* < -1e2: {worst_below:.3e} (bound S_max/(3*100) = {S_ELASTIC_MAX / 300:.3e}); "
        f"where mu* > -1e2: {worst_above:.3e}"
    )
    print(f"error / leading-order term: {ratio.min():.4f} .. {ratio.max():.4f}")
    return {"a_50": a_50, "a_43": a_43, "worst_below": worst_below, "worst_above": worst_above}


# The small pair mu* -5e3 <-> -4.3e3 (paper: a 1.067 <-> 1.078) and the large pair -5e3 <-> 0.
SMALL_PAIR = (-5e3, -4.3e3)
LARGE_PAIR = (-5e3, 0.0)
# Common times for the four progress curves: the large drying starts at 1e-12 (free_drying's
# first time), the large swelling ends near t99 = 0.03 (measured): 12 decades, 8 per decade.
MIRROR_TIMES = (1e-12, 1e0, 97)
# The small pair's six-panel profiles (Makefile: --log-times 1e-9,1e-4,6) span the transition:
# mirror prints the progress at these two ends (measured 0.7 % and 99.6 % for swelling).
SMALL_PROFILE_SPAN = (1e-9, 1e-4)


def progress(mu0: float, mu: float, rtol: float = 1e-3) -> dict:
    """(a(t) - a_0)/(a_eq - a_0) on MIRROR_TIMES by the integrator's dense output (run_scene with
    fields_at: a_at at exactly those times, and its ladder error a_at_err); t50 by linear
    interpolation in log t at the first crossing of 1/2; t99 the scene's."""
    from kernels.laws import a_eq
    from sweep.fields import log_times

    sc = Scene(mu0=mu0, mu=mu, rtol=rtol)
    ds = run_scene(sc, fields_at=log_times(*MIRROR_TIMES))
    a0 = a_eq(mu0, sc.omega_ratio, sc.alpha, sc.chi)
    ae = a_eq(mu, sc.omega_ratio, sc.alpha, sc.chi)
    t = ds.time.values[1:]  # t = 0 has no place on a log axis
    prog = (ds.a_at.values[1:] - a0) / (ae - a0)
    i = int(np.argmax(prog >= 0.5))
    lt = np.log(t[i - 1]) + (0.5 - prog[i - 1]) * (np.log(t[i]) - np.log(t[i - 1])) / (prog[i] - prog[i - 1])
    return {
        "t": t,
        "progress": prog,
        "progress_err": ds.a_at_err.values[1:] / abs(ae - a0),
        "t50": math.exp(lt),
        "t99": ds.attrs["t99"],
        "a0": a0,
        "a_eq": ae,
        "status_code": ds.attrs["status_code"],
    }


def pair_progress(pair, rtol: float = 1e-3) -> dict:
    """Swelling mu*_0 = pair[0] -> pair[1] and drying with the states reversed; the max over the
    common times of |progress_swell - progress_dry| and the ratio t50_swell / t50_dry."""
    sw, dr = progress(pair[0], pair[1], rtol), progress(pair[1], pair[0], rtol)
    diff = sw["progress"] - dr["progress"]
    k = int(np.argmax(np.abs(diff)))
    return {
        "swell": sw,
        "dry": dr,
        "max_diff": float(abs(diff[k])),
        "t_max_diff": float(sw["t"][k]),
        "t50_ratio": sw["t50"] / dr["t50"],
    }


def diffusivity_change(pair) -> float:
    """|D(J_0) - D(J_eq)| / D(J_eq) across a pair (kernels.laws.effective_diffusivity): the size
    of the nonlinearity.  A constant D makes the progress of swelling and drying identical (a
    linear diffusion problem, the same for a step up and a step down); the asymmetry is of this
    order."""
    from kernels.laws import a_eq, effective_diffusivity

    m = equilibrium_material()
    w, al, ch = m.omega_ratio, m.alpha, m.chi
    D = [effective_diffusivity(a_eq(mu, w, al, ch) ** 3, w, al, ch, m.beta) for mu in pair]
    return abs(D[0] - D[1]) / min(D)


def mirror(out) -> dict:
    plt = pyplot()
    pairs = {"small": pair_progress(SMALL_PAIR), "large": pair_progress(LARGE_PAIR)}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.3), sharey=True)
    for ax, (name, pair), (mu0, mu) in zip(axes, pairs.items(), (SMALL_PAIR, LARGE_PAIR)):
        sw, dr = pair["swell"], pair["dry"]
        ax.semilogx(sw["t"], sw["progress"], color="#1f77b4", lw=2, label=f"swelling {mu0:g} -> {mu:g}")
        ax.semilogx(dr["t"], dr["progress"], "--", color="#d62728", lw=2, label=f"drying {mu:g} -> {mu0:g}")
        for r, c in ((sw, "#1f77b4"), (dr, "#d62728")):
            ax.axvline(r["t50"], color=c, lw=0.7, ls=":")
        ax.set_xlabel("t")
        ax.set_title(
            f"{name} pair: a {sw['a0']:.4g} <-> {sw['a_eq']:.4g}; t50 ratio {pair['t50_ratio']:.3g}", fontsize=9
        )
        ax.legend(fontsize=8, loc="upper left")
    axes[0].set_ylabel("(a - a_0) / (a_eq - a_0)")
    fig.suptitle("normalised progress of swelling and drying (dotted: t50): small changes are mirror images")
    fig.tight_layout()
    save_figure(fig, out)
    for name, pair in pairs.items():
        sw, dr = pair["swell"], pair["dry"]
        p = SMALL_PAIR if name == "small" else LARGE_PAIR
        print(
            f"{name} pair {p}: a {sw['a0']:.5f} <-> {sw['a_eq']:.5f}; t50 swell {sw['t50']:.4g} dry {dr['t50']:.4g} "
            f"(ratio {pair['t50_ratio']:.4g}); t99 swell {sw['t99']:.4g} dry {dr['t99']:.4g}; "
            f"max |progress difference| {pair['max_diff']:.4g} at t {pair['t_max_diff']:.3g}; "
            f"progress error (ladder) <= {max(sw['progress_err'].max(), dr['progress_err'].max()):.2g}; "
            f"|dD|/D {diffusivity_change(p):.4g}"
        )
    sw = pairs["small"]["swell"]
    ends = [float(sw["progress"][np.argmin(np.abs(np.log(sw["t"] / t)))]) for t in SMALL_PROFILE_SPAN]
    print(f"small swelling progress at t = {SMALL_PROFILE_SPAN}: {ends[0]:.4f}, {ends[1]:.4f}")
    return pairs


# ---- end of the dry-size and small-pair block ----
# ---- the experiment figures' model curves in lab units (issue #12): paper Figs. swelling_experiment
# (a and its inset), drying_experiment (a, b) and drying_experiment_free (app:freedrying) ----
# The paper's values (Sec. III.B): alpha 250, chi 0.4 (the Scene defaults), Omega_f/Omega_p = 1.09e-4
# (fitted to the beads' final sizes, +-7 % between beads), RH = 0.6 in the dry state, the scales of
# sweep.units.Scales (k0 8.0e-20 m^2, T 295 K, eta 1e-3 Pa s, Omega_f 2.99e-29 m^3).  One dry radius
# for every bead: a_d = 0.76 mm, the bead of the paper's Fig. 1 (the paper's beads differ by a few
# %, its tau by ~20 %; we have no per-bead sizes).  Drying in air at RH = 0.6 too: the paper gives
# no RH for the drying room, and 0.6 is the RH it assumes for the beads' dry state in the same air.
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
    plt = pyplot()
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
    ax.set_title(
        f"swelling in water: a_d = 0.76 mm, RH 0.6 -> water, omega = {OMEGA_TEXT}, alpha 250, chi 0.4;\n"
        f"k0 8.0e-20 m^2, T 295 K: tau = {tau:.3g} s (paper ~4.5e5 s)",
        fontsize=9,
    )
    fig.tight_layout()
    save_figure(fig, out)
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
    plt = pyplot()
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
    fig.suptitle(
        f"evaporation-limited drying of the swollen bead (a_d = 0.76 mm, omega = {OMEGA_TEXT}) in air at "
        f"RH {EXP_RH}, F_d* = {', '.join(f'{x:g}' for x in EXP_FD)}; tau = {runs[0]['tau_s']:.3g} s",
        fontsize=9,
    )
    fig.tight_layout()
    save_figure(fig, out)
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
    plt = pyplot()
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
    fig.suptitle(
        f"free drying (F_d* -> inf) of the swollen bead of the drying figure: a_d = 0.76 mm, omega = {OMEGA_TEXT}, "
        f"RH {EXP_RH}; tau = {r['tau_s']:.3g} s",
        fontsize=9,
    )
    fig.tight_layout()
    save_figure(fig, out)
    print(
        f"free drying: t50 {r['t50_s']:.3g} s, t90 {r['t90_s']:.3g} s, "
        f"t99 {r['t99_s']:.3g} s ({r['t99_s'] / 60:.3g} min); "
        f"mean flux to t99 {r['fd_mean_mm_h']:.4g} mm/h ({r['fd_mean_mm_h'] / EXP_RATE_MM_H[0]:.3g} x 0.284 mm/h); "
        f"first-step (peak) flux {r['fd_max_mm_h']:.3g} mm/h (grid-dependent)"
    )
    return r


# ---- swelling maps (issue #12): the space-time stress map of swelling (paper app:stressmap) and
# the porosity isolines during swelling (app:coreshell, Fig. porosity_isolines), drawn from ONE
# fields run of free swelling (kind "swelling_maps": both PNGs into one directory) ----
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
# Their times stop at 1e-3, after the scanned levels (<= 0.6) are gone (~1e-4): on one grid of
# 384 cells or more the dense output at t = 3e-3 and later has a cell of negative volume
# (J <= 1: solver.fields refuses it; noticed here, left to the fields path's owner).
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
    total stress r0 (its outermost crossing, sweep.fields.isolines), the outer radius a, the sign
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
    """r_phi(time, level) (sweep.fields.isolines: the outermost crossing) and its tolerance: the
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
        f"a_core: the phi_f = (phi0 + phi_eq)/2 = {0.5 * (phi0 + phi_eq):.4f} isoline; {mo['kind']} (no tolerance); "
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


KINDS = {
    "family": family,
    "powerlaw": powerlaw,
    "quasistatic": quasistatic,
    "drysize": drysize,
    "mirror": mirror,
    "swelling_experiment": swelling_experiment,
    "drying_experiment": drying_experiment,
    "free_drying_experiment": free_drying_experiment,
    "swelling_maps": swelling_maps,
}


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
