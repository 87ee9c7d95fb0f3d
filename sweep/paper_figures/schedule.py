"""Our own figures (not the paper's): the stress-limited drying schedule against the constant
critical rate, and its speedup over the fracture stress (sweep.analysis.schedule).

``schedule OUT``: the paper's drying scene, a 0.76 mm bead, fracture stress 100 kPa: the drying
rate F_d (mm/h) and max_r s_theta (kPa) against t (h), the schedule (its stages shaded by their
rate steps) and the constant critical rate, the fracture stress dashed; and a(t).
``speedup OUT``: the speedup (constant-rate drying time / schedule drying time) and both drying
times over fracture stresses SPEEDUP_STRESSES (kPa).
"""

from __future__ import annotations

import numpy as np

from sweep.plot import figures, save_figure

from .common import TRACE_ROWS

A_D = "0.76 mm"
FRACTURE = "100 kPa"
SPEEDUP_STRESSES = (30.0, 60.0, 100.0, 200.0, 300.0)


def _scene():
    from sweep.scene import Scene

    return Scene(mu0=0.0, mu=-5e3)


def schedule_figure(out) -> dict:
    """The schedule and the constant rate over time (module docstring); returns the numbers printed."""
    from kernels.state import Trace
    from sweep.analysis.schedule import stress_limited_schedule
    from sweep.protocol import run_protocol
    from sweep.scene import run_scene
    from sweep.units import Scales

    sc, scales = _scene(), Scales(a_d=A_D)
    w = sc.omega_ratio
    r = stress_limited_schedule(sc, FRACTURE, scales, recipes=(3,))
    tau_h = scales.tau(w) / 3600.0
    rate = scales.rate_scale(w) * 3.6e6
    kpa = scales.stress_scale(w) * 1e-3
    runs = {
        "constant critical rate": run_scene(sc.replace(fd_star=r["constant_fd_star"]), trace_rows=TRACE_ROWS)["trace"],
        "stress-limited schedule": run_protocol(r["protocol"], trace_rows=TRACE_ROWS)["trace"],
    }
    plt = figures()
    fig, axes = plt.subplots(3, 1, figsize=(7.0, 8.5), sharex=True)
    colours = {"constant critical rate": "0.35", "stress-limited schedule": "C3"}
    for name, tr in runs.items():
        t = tr[:, Trace.T] * tau_h
        axes[0].plot(t[1:], tr[1:, Trace.FD] * rate, color=colours[name], label=name)
        axes[1].plot(t, tr[:, Trace.MAX_ST] * kpa, color=colours[name], label=name)
        axes[2].plot(t, tr[:, Trace.A] * scales.a_d * 1e3, color=colours[name], label=name)
    axes[1].axhline(r["fracture_stress_pa"] * 1e-3, color="k", ls="--", lw=0.8, label="fracture stress")
    for t99, c in ((r["drying_time_h"], "C3"), (r["constant_drying_time_h"], "0.35")):  # t99 of each
        for ax in axes:
            ax.axvline(t99, color=c, ls=":", lw=0.8)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("drying rate F_d (mm/h)")
    axes[1].set_ylabel("max_r s_theta (kPa)")
    axes[2].set_ylabel("radius a (mm)")
    axes[2].set_xlabel("t (h)")
    axes[0].set_xscale("log")
    axes[0].set_xlim(1e-6, 1.3 * r["constant_drying_time_h"])
    axes[0].legend(fontsize=8)
    axes[1].legend(fontsize=8, loc="lower left")
    axes[0].set_title(
        f"drying a {A_D} bead (RH 100 % -> {100 * np.exp(w * sc.mu):.0f} %) below {FRACTURE}: "
        f"speedup {r['speedup']:.3f}",
        fontsize=9,
    )
    fig.tight_layout()
    save_figure(fig, out)
    return {
        "speedup": r["speedup"],
        "drying_time_h": r["drying_time_h"],
        "constant_drying_time_h": r["constant_drying_time_h"],
        "max_s_theta_kpa": r["max_s_theta_kpa"],
        "stages": len(r["protocol"].stages),
    }


def speedup_figure(out) -> dict:
    """Speedup and drying times over the fracture stress; returns {stress kPa: (speedup, t_sched, t_const)}."""
    from sweep.analysis.schedule import stress_limited_schedule
    from sweep.units import Scales

    sc, scales = _scene(), Scales(a_d=A_D)
    rows = {}
    for s in SPEEDUP_STRESSES:
        r = stress_limited_schedule(sc, f"{s} kPa", scales, recipes=())
        if r["verdict"] == "critical":
            rows[s] = (r["speedup"], r["drying_time_h"], r["constant_drying_time_h"])
    plt = figures()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.5, 6.0), sharex=True)
    x = np.array(sorted(rows))
    ax1.plot(x, [rows[s][0] for s in x], "o-", color="C3")
    ax1.axhline(1.0, color="k", lw=0.8)
    ax1.set_ylabel("speedup (constant / schedule drying time)")
    ax2.plot(x, [rows[s][2] for s in x], "s-", color="0.35", label="constant critical rate")
    ax2.plot(x, [rows[s][1] for s in x], "o-", color="C3", label="stress-limited schedule")
    ax2.set_xscale("log")
    ax2.set_yscale("log")
    ax2.set_xlabel("fracture stress (kPa)")
    ax2.set_ylabel("drying time t99 (h)")
    ax2.legend(fontsize=8)
    ax1.set_title(f"paper's drying scene, {A_D} bead", fontsize=9)
    fig.tight_layout()
    save_figure(fig, out)
    return rows


def schedule(out):
    """KIND schedule: draw and print the numbers."""
    nums = schedule_figure(out)
    print(
        f"schedule at {FRACTURE}: {nums['stages']} stages, drying time {nums['drying_time_h']:.5g} h against "
        f"{nums['constant_drying_time_h']:.5g} h at the constant critical rate (speedup {nums['speedup']:.4f}), "
        f"max s_theta {nums['max_s_theta_kpa']:.5g} kPa"
    )


def speedup(out):
    """KIND speedup: draw and print the numbers."""
    for s, (sp, t1, t0) in speedup_figure(out).items():
        print(f"{s:g} kPa: speedup {sp:.4f} (schedule {t1:.5g} h, constant {t0:.5g} h)")


__all__ = ["schedule", "schedule_figure", "speedup", "speedup_figure"]
