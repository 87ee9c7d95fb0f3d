"""The dry-size appendix (app:drysize) and the small swelling/drying pair (app:smallswelling).

Figures `drysize` and `mirror` (issue #12); tests: tests/sweep/test_figures_equilibrium.py.
The equilibrium is kernels.laws.a_eq (eq. 29, no time integration); its omega -> 0 limit is
solver.physics.fh_limit_a.
"""

from __future__ import annotations

import math

import numpy as np

from solver.physics import fh_limit_a
from sweep.analysis.fields import log_times
from sweep.plot import pyplot, save_figure
from sweep.scene import Scene, run_scene
from sweep.units import mu_from_rh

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
