"""Figures from a result file; the figure type comes from the ``plot_kind`` attribute.

- ``fracture_map``: the overall max azimuthal stress as a smooth field over (F_d*, beta) (kPa when
  the study has scales, log colours), free drying as a strip of its own beside it (same colours),
  with the critical-rate curve of each fracture stress from ``critical_fd_star`` (root finding,
  sweep.analysis.fracture) and its error bars; fracture levels without a curve listed in words
  ("1 MPa: never cracks by drying"); below it, on shared axes, the crossover time in hours; twin
  axes in mm/h (the exact conversion a_d/tau).  Beside them, against beta: the critical drying
  rate in mm/h (twin axis F_d*) and the drying time t99 at it.  A file without critical curves
  (written before issue #11) gets contours interpolated between its rows, said so in the title.
- ``max_stress_curve``: max_s_theta vs fd_star (log-log) with the quasi-static limit and the
  free-drying limit taken from the run's free-drying point (marked at its stand-in fd_star, or
  the largest fd_star when there is none), crossover time on a second axis, error bars: the
  grid-ladder estimate, or |fine - coarse| from a refinement pair.

Every input is checked before anything is drawn (``load_result``, ``check_out``); a bad one is a
``PlotError`` naming the file.  The figure is written atomically (temp file + rename).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import xarray as xr

from sweep import meta

KINDS = ("fracture_map", "max_stress_curve", "profiles")
NEEDS = {  # per plot kind: dimensions, and variables (alternatives: the first present is used)
    "fracture_map": (
        ("fd_star", "beta"),
        (("status",), ("max_s_theta_pa", "max_s_theta"), ("t_crossover_s", "t_crossover")),
    ),
    "max_stress_curve": (("fd_star",), (("status",), ("max_s_theta",))),
    "profiles": (("time", "R"), (("phi_f",), ("s_r",), ("p",), ("u_s",), ("s_theta",), ("mu_f",))),
}


class PlotError(ValueError):
    pass


def pyplot():
    """matplotlib.pyplot on the Agg backend (files only, no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure_formats() -> list:
    """File suffixes (without the dot) that matplotlib can write."""
    from matplotlib.backend_bases import FigureCanvasBase

    return sorted(FigureCanvasBase.get_supported_filetypes())


def check_out(out, inputs=()) -> None:
    """Refuse an --out that cannot be written, before any work: unknown figure suffix, an existing
    directory, a parent that is missing, is a file or is not writable, or one of the inputs."""
    out = Path(out)
    formats = figure_formats()
    suffix = out.suffix.lower().lstrip(".")
    if suffix not in formats:
        got = f"suffix {out.suffix!r}" if out.suffix else "no suffix"
        raise PlotError(
            f"--out {out}: {got} is not a figure format; matplotlib writes " + ", ".join("." + f for f in formats)
        )
    if out.is_dir():
        raise PlotError(f"--out {out}: is a directory; give a file name such as {out / 'figure.png'}")
    parent = out.parent
    # the nearest existing ancestor tells whether the parent is missing or lies under a file
    anc = parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise PlotError(f"--out {out}: {anc} is a file, not a directory; give a path in an existing directory")
    if anc != parent:
        raise PlotError(
            f"--out {out}: directory {parent} does not exist; create it or give a path in an existing directory"
        )
    if not os.access(parent, os.W_OK | os.X_OK):
        raise PlotError(f"--out {out}: directory {parent} is not writable; give a path in a writable directory")
    for p in inputs:
        if out.exists() and Path(p).exists() and out.samefile(p):
            raise PlotError(f"--out {out}: is an input of this plot; give another file name")


def load_result(path, option: str = "", kinds=KINDS) -> xr.Dataset:
    """Open ``path`` as a gelsweep result of one of ``kinds`` and load it, or raise PlotError
    naming the file (``option``: "--compare" for an overlay, "" for the plotted result)."""
    path = Path(path)
    name = f"{option} {path}" if option else str(path)
    allowed = "give a RESULT.nc written by `python -m sweep run`"
    if not path.exists():
        raise PlotError(f"{name}: no such file; {allowed}")
    if path.is_dir():
        raise PlotError(f"{name}: is a directory; {allowed}")
    if path.stat().st_size == 0:
        raise PlotError(f"{name}: is empty; {allowed}")
    try:
        ds = xr.open_dataset(path, engine="netcdf4")
    except Exception as e:  # noqa: BLE001 -- netCDF4/HDF5 raise OSError, RuntimeError or ValueError
        raise PlotError(f"{name}: not a netCDF file ({type(e).__name__}); {allowed}") from None
    with ds:
        a = ds.attrs
        # a study result carries its study_hash; a scene's fields file (sweep.analysis.fields) has no study
        ours = "study_hash" in a or a.get("plot_kind") == "profiles"
        if not (str(a.get("source", "")).startswith("gelsweep") and ours and "plot_kind" in a):
            raise PlotError(
                f"{name}: a netCDF file but not a gelsweep result (no gelsweep source, study_hash, "
                f"plot_kind attributes); {allowed}"
            )
        kind = a["plot_kind"]
        if kind not in kinds:
            what = "overlays" if option == "--compare" else "plots"
            raise PlotError(f"{name}: a result of kind {kind!r}; {what} exist for " + ", ".join(kinds))
        dims, variables = NEEDS[kind]
        for d in dims:
            if d not in ds.dims:
                raise PlotError(f"{name}: a {kind} result without an {d} axis; a {kind} needs axes " + ", ".join(dims))
        for alts in variables:
            if not any(v in ds for v in alts):
                raise PlotError(
                    f"{name}: variable {alts[-1]!r} is missing; a {kind} needs "
                    + ", ".join(alts[-1] for alts in variables)
                )
        try:
            return ds.load()
        except Exception as e:  # noqa: BLE001 -- a truncated or corrupt file fails here
            raise PlotError(f"{name}: cannot read its data ({type(e).__name__}: {e}); {allowed}") from None


def free_mask(ds) -> np.ndarray:
    """Free-drying entries along fd_star: the ``free_drying`` flag, or fd_star = inf (older files)."""
    if "free_drying" in ds.coords and ds["free_drying"].dims == ("fd_star",):
        return ds["free_drying"].values.astype(bool)
    return ~np.isfinite(ds["fd_star"].values)


def _free_x(fd, free):
    """Where the free-drying point is drawn on the fd_star axis: its stand-in coordinate value."""
    from sweep.pipeline.result import free_drying_standin

    x = fd[free]
    return float(x[0]) if x.size and np.isfinite(x[0]) else free_drying_standin(fd[~free])


def _squeeze_to(da, keep):
    """Select the first value along every dimension not in ``keep`` (noting it in the title)."""
    note = []
    for d in list(da.dims):
        if d not in keep:
            note.append(f"{d}={da[d].values[0]:g}" if da[d].dtype.kind == "f" else f"{d}={da[d].values[0]}")
            da = da.isel({d: 0})
    return da, note


def _edges(v, log=False):
    """Cell edges around the centres ``v`` (midpoints; in log10 for a log axis): pcolormesh's
    "nearest" shading takes linear midpoints, which on a log axis shifts the cells and can put
    the first edge below zero."""
    v = np.asarray(v, dtype=float)
    w = np.log10(v) if log else v
    if w.size == 1:
        e = np.array([w[0] - 0.5, w[0] + 0.5])
    else:
        mid = 0.5 * (w[1:] + w[:-1])
        e = np.concatenate([[w[0] - (mid[0] - w[0])], mid, [w[-1] + (w[-1] - mid[-1])]])
    return 10.0**e if log else e


def save_figure(fig, out) -> None:
    """Temp file + rename: an existing figure is replaced whole or not at all."""
    out = Path(out)
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}{out.suffix}")
    try:
        fig.savefig(tmp, dpi=120, format=out.suffix.lstrip(".").lower())
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()


CURVE_COLOURS = ("#ff4b4b", "#ff9f1c", "#f15bb5", "#00bbf9", "#9b5de5", "#00f5d4", "#fee440")
VERDICT_WORDS = {1: "cracks at any rate", 2: "never cracks by drying", 3: "search failed"}


def _fmt_stress(pa: float, digits: int = 3) -> str:
    """100000.0 -> '100 kPa', 1e6 -> '1 MPa' (Pa in, SI prefix out)."""
    for unit, f in (("MPa", 1e6), ("kPa", 1e3)):
        if abs(pa) >= f:
            return f"{pa / f:.{digits}g} {unit}"
    return f"{pa:.{digits}g} Pa"


def rate_factor(ds):
    """mm/h per unit F_d* (a_d/tau x 3.6e6, the conversion of sweep.analysis.critical and sweep.units), from
    the file's scale_a_d and tau; None without scales or when tau is not one number (an
    omega_ratio axis: no single rate axis)."""
    if "tau" not in ds or "scale_a_d" not in ds.attrs or ds["tau"].ndim != 0:
        return None
    return float(ds.attrs["scale_a_d"]) / float(ds["tau"]) * 3.6e6


def _rate_axis(ax, k, where="top", a_d=None):
    """The dimensionless F_d* axis's twin in mm/h: the exact conversion, one multiplication."""
    if where == "top":
        sec = ax.secondary_xaxis("top", functions=(lambda f: f * k, lambda r: r / k))
        sec.set_xlabel("drying rate [mm/h]" + ("" if a_d is None else f" for a dry radius a_d = {a_d * 1e3:.3g} mm"))
    else:
        sec = ax.secondary_yaxis("right", functions=(lambda r: r / k, lambda f: f * k))
        sec.set_ylabel("critical evaporation limit F_d* (dimensionless)")
    return sec


def _plain_log(axis):
    """Plain numbers at 1, 2, 5 x 10^k (2, 5, 10, 20 ...) on a log axis spanning a few decades, instead
    of 2x10^1; the default decade labels when it spans more than four."""
    from matplotlib.ticker import FuncFormatter, LogLocator

    lo, hi = sorted(axis.get_view_interval())
    if not (lo > 0 and hi / lo < 1e4):
        return
    plain = FuncFormatter(lambda v, _: f"{v:g}")
    axis.set_major_formatter(plain)
    axis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
    axis.set_minor_formatter(plain)


def _smooth(ax, x, y, v, norm, cmap):
    """The field drawn smooth (Gouraud shading between the grid values; failed scenes left blank)."""
    return ax.pcolormesh(x, y, np.ma.masked_invalid(v), shading="gouraud", norm=norm, cmap=cmap)


def _curves(ds):
    """(fracture stresses [Pa], critical_fd_star, its error, verdict codes), each (beta, stress), or None
    for a file without critical curves (written before issue #11)."""
    if "critical_fd_star" not in ds or "fracture_stress" not in ds.dims:
        return None
    keep = ("beta", "fracture_stress")
    out = []
    for name in ("critical_fd_star", "critical_fd_star_err", "critical_verdict", "critical_t99", "critical_t99_err"):
        if name not in ds:
            out.append(None)
            continue
        v, _ = _squeeze_to(ds[name], keep)
        out.append(v.transpose(*keep).values)
    return (ds["fracture_stress"].values.astype(float), *out)


def _out_of_range(stresses, verdict, y):
    """The fracture levels without a (full) curve, in words: '1 MPa: never cracks by drying'."""
    lines = []
    for j, s in enumerate(stresses):
        codes = verdict[:, j]
        for code, words in VERDICT_WORDS.items():
            rows = np.flatnonzero(codes == code)
            if rows.size == 0:
                continue
            where = (
                ""
                if rows.size == len(y)
                else (
                    f" at beta = {y[rows[0]]:g}"
                    if rows.size == 1
                    else f" at {rows.size} beta in {y[rows[0]]:g}-{y[rows[-1]]:g}"
                )
            )
            lines.append(f"{_fmt_stress(s)}: {words}{where}")
    return lines


def fracture_map(ds, out):
    """Stress field over (F_d*, beta) with the critical-rate curves, the crossover-time field below it
    (shared axes), and, when the file has them, the critical rate and the drying time at it against beta."""
    plt = pyplot()
    from matplotlib import patheffects
    from matplotlib.colors import LogNorm

    stress = "max_s_theta_pa" if "max_s_theta_pa" in ds else "max_s_theta"
    tc = "t_crossover_s" if "t_crossover_s" in ds else "t_crossover"
    for v in (stress, tc):
        if v not in ds:
            raise PlotError(f"a fracture map needs variable {v!r} (add it to study.observables)")
    free = free_mask(ds)
    sub = ds.isel(fd_star=np.flatnonzero(~free))
    if sub.sizes["fd_star"] < 2 or sub.sizes["beta"] < 2:
        raise PlotError("a fracture map needs at least two finite fd_star values and two beta values")
    pa = stress.endswith("_pa")
    su, sunit = (1e-3, "kPa") if pa else (1.0, "scaled by kB T/Omega_p")  # colours in kPa
    hours = tc.endswith("_s")
    tu, tunit = (1.0 / 3600.0, "h") if hours else (1.0, "scaled by tau")
    s, note = _squeeze_to(sub[stress].where(sub["status"] == 0), ("fd_star", "beta"))
    t, _ = _squeeze_to(sub[tc].where(sub["status"] == 0), ("fd_star", "beta"))
    sv = s.transpose("beta", "fd_star").values * su
    tv = t.transpose("beta", "fd_star").values * tu
    x, y = sub["fd_star"].values, sub["beta"].values
    fv = None
    if free.any():  # free drying: a strip of its own beside the map, on the same colour scale
        fsub = ds.isel(fd_star=np.flatnonzero(free)[:1])
        f, _ = _squeeze_to(fsub[stress].where(fsub["status"] == 0), ("fd_star", "beta"))
        fv = f.transpose("beta", "fd_star").values[:, 0] * su
    both = sv.ravel() if fv is None else np.concatenate([sv.ravel(), fv])
    pos = both[np.isfinite(both) & (both > 0)]
    if pos.size == 0:
        raise PlotError(f"no finite positive {stress} values to map (did every scene fail? see status, message)")
    norm = LogNorm(vmin=pos.min(), vmax=pos.max())
    k = rate_factor(ds)
    curves = _curves(ds)
    levels = np.asarray(ds.attrs.get("fracture_stresses_pa", []), dtype=float).ravel()

    right = curves is not None
    mosaic = [["A", "fA", "cA"] + (["B"] if right else []), ["C", "fC", "cC"] + (["D"] if right else [])]
    fig, axd = plt.subplot_mosaic(
        mosaic,
        figsize=(15.5 if right else 11, 9.6),
        layout="constrained",
        width_ratios=[8, 0.55, 0.28] + ([5.6] if right else []),
        gridspec_kw={"hspace": 0.08},
    )
    ax, ax_tc = axd["A"], axd["C"]
    ax_tc.sharex(ax)
    ax_tc.sharey(ax)
    m = _smooth(ax, x, y, sv, norm, "viridis")
    cb = fig.colorbar(
        m, cax=axd["cA"], label="overall max azimuthal effective stress " + (f"[{sunit}]" if pa else f"({sunit})")
    )
    _plain_log(cb.ax.yaxis)
    tpos = tv[np.isfinite(tv) & (tv > 0)]
    if tpos.size:
        m2 = _smooth(ax_tc, x, y, tv, LogNorm(vmin=tpos.min(), vmax=tpos.max()), "magma")
        fig.colorbar(m2, cax=axd["cC"], label="crossover time t_c " + (f"[{tunit}]" if hours else f"({tunit})"))
    else:
        axd["cC"].set_axis_off()
        ax_tc.text(0.5, 0.5, "never evaporation-limited", transform=ax_tc.transAxes, ha="center")
    halo = [patheffects.withStroke(linewidth=3.2, foreground="black")]
    words = []
    if curves is not None:
        stresses, fc, fe, verdict, _, _ = curves
        qs = ds["quasi_static_max_s_theta_pa"] if "quasi_static_max_s_theta_pa" in ds else None
        if qs is not None:
            qs, _ = _squeeze_to(qs, ("beta",))
            qs = qs.values
        words = _out_of_range(stresses, verdict, y)
        if qs is not None and fv is not None and pa and np.isfinite(qs).any() and np.isfinite(fv).any():
            # the two ends that decide cracks-at-any-rate and never-cracks
            words.insert(
                0,
                "max stress reachable by drying:\n"
                f"  {_fmt_stress(np.nanmin(qs))} (slow) to {_fmt_stress(np.nanmax(fv) / su)} (free)",
            )
        for j, s_pa in enumerate(stresses):
            ok = np.isfinite(fc[:, j])
            if not ok.any():
                continue
            c = CURVE_COLOURS[j % len(CURVE_COLOURS)]
            xerr = None if fe is None else np.where(np.isfinite(fe[:, j]), fe[:, j], 0.0)[ok]
            for a, lw in ((ax, 1.8), (ax_tc, 1.4)):
                eb = a.errorbar(
                    fc[ok, j], y[ok], xerr=xerr, fmt="-o", ms=2.8, lw=lw, elinewidth=1.2, capsize=2.5, color=c, zorder=3
                )
                for art in (eb.lines[0], *eb.lines[2]):
                    art.set_path_effects(halo)
            i = np.flatnonzero(ok)[len(np.flatnonzero(ok)) // 2]
            ax.annotate(
                _fmt_stress(s_pa),
                (fc[i, j], y[i]),
                xytext=(5, 0),
                textcoords="offset points",
                fontsize=9,
                color=c,
                fontweight="bold",
                va="center",
                path_effects=halo,
                zorder=4,
            )
        rel = fe / fc if fe is not None else np.array([np.nan])
        rel = rel[np.isfinite(rel)]
        lines = "critical rate per fracture stress" + (f" (bars <= {100 * rel.max():.2g} %)" if rel.size else "")
    else:
        # a file written before the critical curves (issue #11): contours interpolated between the grid rows
        lines = "fracture stresses, interpolated (file has no critical_fd_star)"
        inside = levels[(levels * su > pos.min()) & (levels * su < pos.max())] if pa else np.array([])
        if inside.size:
            cs = ax.contour(x, y, sv, levels=inside * su, colors="white", linewidths=1.2)
            ax.clabel(cs, fmt=lambda v: _fmt_stress(v / su), fontsize=8)
        if pa and levels.size:
            words = [
                f"{_fmt_stress(v)}: outside the mapped range {_fmt_stress(pos.min() / su)}-"
                f"{_fmt_stress(pos.max() / su)}"
                for v in levels
                if not pos.min() < v * su < pos.max()
            ]
    if words:
        # upper left: slow drying, below every curve's lowest rate (the curves start at the quasi-static end)
        ax.text(
            0.015,
            0.97,
            "\n".join(words),
            transform=ax.transAxes,
            fontsize=9,
            va="top",
            ha="left",
            bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.85, "edgecolor": "0.6"},
            zorder=5,
        )
    for a in (ax, ax_tc):
        a.set_xscale("log")
        a.set_xlim(x[0], x[-1])
        a.set_ylim(y[0], y[-1])
        a.set_ylabel("permeability exponent beta")
        if k is not None:
            _rate_axis(a, k, a_d=ds.attrs.get("scale_a_d"))
    ax.tick_params(labelbottom=False)
    ax_tc.set_xlabel("evaporation limit F_d* (dimensionless)")
    ax.set_title("overall max azimuthal effective stress; lines: " + lines, fontsize=10)
    ax_tc.set_title(
        "crossover time t_c (end of evaporation-limited drying)" + ("; lines as above" if curves else ""), fontsize=10
    )
    for key, vals, label in (("fA", fv, "free drying"), ("fC", None, "free drying:\nnever limited")):
        a = axd[key]
        a.sharey(ax)
        a.set_xticks([])
        a.tick_params(labelleft=False)
        if key == "fA" and vals is not None:
            _smooth(a, [0.0, 1.0], y, np.column_stack([vals, vals]), norm, "viridis")
            a.set_xlim(0.0, 1.0)
            finite = vals[np.isfinite(vals)]
            if finite.size and np.ptp(finite) <= 1e-3 * finite.max():  # one value for every beta: say it once
                a.text(
                    0.5,
                    0.5,
                    (_fmt_stress(finite[0] / su, 3) if pa else f"{finite[0]:.4g}").replace(" ", "\n"),
                    transform=a.transAxes,
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="black",
                )
            a.set_title(label, fontsize=9)
        elif key == "fC" and fv is not None:
            a.text(0.5, 0.5, label, transform=a.transAxes, rotation=90, ha="center", va="center", fontsize=9)
        else:
            a.set_axis_off()
    if right:
        _critical_panels(ds, axd["B"], axd["D"], curves, y, k, hours)
    fig.suptitle(ds.attrs.get("title", "") + (f"  [{', '.join(note)}]" if note else ""), fontsize=12)
    save_figure(fig, out)
    plt.close(fig)


def _critical_panels(ds, ax_r, ax_t, curves, y, k, hours):
    """Right column: the critical drying rate (mm/h, twin F_d*) and the drying time at it, against beta."""
    stresses, fc, fe, verdict, t99, t99e = curves
    tau_h = None
    t_unit = "h"
    if hours and "tau" in ds and ds["tau"].ndim == 0:
        tau_h = float(ds["tau"]) / 3600.0
        if t99 is not None and np.isfinite(t99).any() and np.nanmax(t99) * tau_h < 2.0:
            tau_h, t_unit = tau_h * 60.0, "min"  # 0.8-47 min reads better than 0.013-0.78 h
    f = 1.0 if k is None else k
    drawn = False
    for j, s_pa in enumerate(stresses):
        ok = np.isfinite(fc[:, j])
        if not ok.any():
            continue
        drawn = True
        c = CURVE_COLOURS[j % len(CURVE_COLOURS)]
        err = None if fe is None else np.where(np.isfinite(fe[:, j]), fe[:, j], 0.0)[ok] * f
        ax_r.errorbar(
            y[ok], fc[ok, j] * f, yerr=err, fmt="-o", ms=3, lw=1.5, capsize=2.5, color=c, label=_fmt_stress(s_pa)
        )
        first = np.flatnonzero(ok)[0]
        ax_r.annotate(
            _fmt_stress(s_pa),
            (y[first], fc[first, j] * f),
            xytext=(2, 7),
            textcoords="offset points",
            ha="left",
            va="bottom",
            fontsize=9,
            color=c,
            fontweight="bold",
        )
        if t99 is not None:
            tf = tau_h if tau_h is not None else 1.0
            te = None if t99e is None else np.where(np.isfinite(t99e[:, j]), t99e[:, j], 0.0)[ok] * tf
            ax_t.errorbar(
                y[ok], t99[ok, j] * tf, yerr=te, fmt="-o", ms=3, lw=1.5, capsize=2.5, color=c, label=_fmt_stress(s_pa)
            )
    ax_r.set_yscale("log")
    ax_r.set_ylabel("critical drying rate [mm/h]" if k is not None else "critical evaporation limit F_d*")
    if k is not None:
        _rate_axis(ax_r, k, where="right")
    ax_r.set_title(
        "critical drying rate (dry slower than this), by fracture stress\n(root finding; bars: error estimate)",
        fontsize=10,
    )
    ax_t.sharex(ax_r)
    ax_t.set_yscale("log")
    ax_t.set_ylabel("t99 at the critical rate " + (f"[{t_unit}]" if tau_h is not None else "(scaled by tau)"))
    ax_t.set_xlabel("permeability exponent beta")
    ax_t.set_title("shortest safe drying: time to 99 % of the shrinkage\nwhen drying at the critical rate", fontsize=10)
    ax_r.tick_params(labelbottom=False)
    for a in (ax_r, ax_t):
        a.grid(True, which="both", alpha=0.3)
        a.set_xlim(y[0] - 0.01, y[-1] + 0.01)
        a.margins(y=0.12)
        _plain_log(a.yaxis)
    if drawn:
        ax_t.legend(title="fracture stress", fontsize=8, title_fontsize=8, loc="best")
    else:
        ax_r.text(0.5, 0.5, "no fracture stress has a critical rate", transform=ax_r.transAxes, ha="center")


def free_drying_limit(smax):
    """The curve's upper limit from the run itself: the free-drying value, else the largest fd_star's."""
    fd = smax["fd_star"].values
    v = smax.values
    free = free_mask(smax)
    if free.any() and np.isfinite(v[free]).any():
        value = float(v[free][0])
        return value, f"free drying (F_d* = inf run): {value:.4g}"
    ok = np.isfinite(v) & ~free
    if not ok.any():
        raise PlotError("no successful scene to take the free-drying limit from")
    k = np.flatnonzero(ok)[-1]
    return float(v[k]), f"largest fd_star run ({fd[k]:g}): {float(v[k]):.4g}"


def _overlay(ax, other):
    """Curves of another max-stress-curve result, one per value of its `cells` axis (if any)."""
    fd = other["fd_star"].values
    finite = ~free_mask(other)
    sm = other["max_s_theta"].where(other["status"] == 0)
    grid = str(other.attrs.get("grid", "")) or "other"
    cells_list = list(other["cells"].values) if "cells" in other.dims else [None]
    styles = ["--", ":", "-."]
    for i, c in enumerate(cells_list):
        y = sm.sel(cells=c) if c is not None else sm
        y, _ = _squeeze_to(y, ("fd_star",))
        label = f"{grid} grid" + (f", {int(c)} cells" if c is not None else "")
        ax.plot(fd[finite], y.values[finite], styles[i % 3], lw=1.2, color=("C2", "C4", "C5")[i % 3], label=label)


def max_stress_curve(ds, out, others=()):
    plt = pyplot()
    if "max_s_theta" not in ds:
        raise PlotError("a max-stress curve needs variable 'max_s_theta'")
    ok = ds["status"] == 0
    smax = ds["max_s_theta"].where(ok)
    tcv = ds["t_crossover"].where(ok) if "t_crossover" in ds else None
    err = None
    bars = ""
    if "max_s_theta_err" in ds and "cells" not in ds.dims:
        err = ds["max_s_theta_err"].where(ok)
        bars = " (bars: grid-ladder error estimate)"
    elif "cells" in ds.dims and ds.sizes["cells"] >= 2:
        bars = " (bars: |N - 2N cells|)"
        coarse, fine = smax.isel(cells=0), smax.isel(cells=-1)
        err = np.abs(fine - coarse)
        smax = fine
        if tcv is not None:
            tcv = tcv.isel(cells=-1)
    smax, note = _squeeze_to(smax, ("fd_star",))
    if err is not None:
        err, _ = _squeeze_to(err, ("fd_star",))
    if tcv is not None:
        tcv, _ = _squeeze_to(tcv, ("fd_star",))
    fd = ds["fd_star"].values
    free = free_mask(ds)
    finite = ~free
    if finite.sum() < 2:
        raise PlotError("a max-stress curve needs at least two finite fd_star values")
    limit, limit_label = free_drying_limit(smax)
    fig, ax = plt.subplots(figsize=(7.5, 5.8), constrained_layout=True)
    y = smax.values[finite]
    yerr = err.values[finite] if err is not None else None
    ax.errorbar(
        fd[finite], y, yerr=yerr, fmt="o-", ms=3, lw=1, capsize=2, color="C0", label="overall max s_theta" + bars
    )
    if free.any() and np.isfinite(smax.values[free]).any():
        # free drying has no F_d*: drawn at its stand-in coordinate, right of the finite values
        xf = _free_x(fd, free)
        ax.plot([xf], [smax.values[free][0]], "*", ms=11, color="C1")  # its value: the dotted line's label
        ax.annotate(
            "free drying",
            (xf, smax.values[free][0]),
            textcoords="offset points",
            xytext=(4, -14),
            ha="right",
            fontsize=8,
            color="C1",
        )
    for other in others:
        _overlay(ax, other)
    ax.axhline(
        meta.QUASI_STATIC_MAX,
        ls="-.",
        color="k",
        lw=1,
        label=f"quasi-static limit 2/(3 sqrt 3) = {meta.QUASI_STATIC_MAX:.4f}",
    )
    ax.axhline(limit, ls=":", color="k", lw=1, label=limit_label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("evaporation limit F_d* (dimensionless)")
    ax.set_ylabel("overall max azimuthal effective stress (scaled by kB T/Omega_p)")
    if tcv is not None and np.isfinite(tcv.values[finite]).any():
        ax2 = ax.twinx()
        ax2.plot(fd[finite], tcv.values[finite], "s--", ms=3, lw=1, color="C3", label="crossover time t_c")
        ax2.set_yscale("log")
        ax2.set_ylabel("crossover time t_c (scaled by tau)", color="C3")
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    else:
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    ax.set_title(ds.attrs.get("title", "") + (f"  [{', '.join(note)}]" if note else ""), fontsize=10)
    save_figure(fig, out)
    plt.close(fig)


PROFILE_PANELS = (
    ("phi_f", "porosity $\\phi_f$"),
    ("s_r", "radial effective stress $s_r$"),
    ("p", "pressure $p$"),
    ("u_s", "displacement $u_s$"),
    ("s_theta", "azimuthal effective stress $s_\\theta$"),
    ("mu_f", "chemical potential $\\mu_f$"),
)


def profiles(ds, out, title=None) -> None:
    """The paper's six-panel profile figure (Figs. 2, 4): phi_f, s_r, p, u_s, s_theta, mu_f
    against the current radius r at each field time, light to dark red as time goes on (t = 0
    in grey).  Dimensionless, as the paper's."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.2), constrained_layout=True)
    t = ds["time"].values
    later = t[t > 0]
    cmap = plt.get_cmap("Reds")
    for ax, (name, label) in zip(axes.flat, PROFILE_PANELS):
        for k, tk in enumerate(t):
            r = ds["r"].isel(time=k).values
            y = ds[name].isel(time=k).values
            if tk <= 0:
                ax.plot(r, y, color="0.55", lw=1.2, ls="--", label="t = 0")
            else:
                j = int(np.searchsorted(later, tk))
                c = cmap(0.3 + 0.7 * j / max(len(later) - 1, 1))
                ax.plot(r, y, color=c, lw=1.3, label=f"t = {tk:.3g}")
        ax.set_xlabel("r (current radius, dry radius a_d = 1)")
        ax.set_title(label, fontsize=10)
        ax.set_xlim(0, None)
    axes.flat[0].legend(fontsize=7, loc="best")
    a = ds.attrs
    fd = a.get("fd_star", math.inf)
    head = title or (
        f"mu*_0 = {a.get('mu0'):g} -> mu* = {a.get('mu'):g}, "
        + ("free" if not math.isfinite(fd) else f"F_d* = {fd:g}")
        + f"; omega = {a.get('omega_ratio'):g}, alpha = {a.get('alpha'):g}, chi = {a.get('chi'):g}, "
        f"beta = {a.get('beta'):g}; {a.get('cells_fields')} cells"
    )
    fig.suptitle(head, fontsize=10)
    save_figure(fig, out)
    plt.close(fig)


def plot_result(path, out, compare=()) -> list:
    """Check every input, then draw ``path`` into ``out``.  Returns [(file, failed scenes, scenes)]
    for the inputs that hold failed scenes (they are left out of the figure)."""
    ds = load_result(path)
    others = [load_result(c, "--compare", kinds=("max_stress_curve",)) for c in compare]
    kind = ds.attrs["plot_kind"]
    if others and kind != "max_stress_curve":
        raise PlotError(f"{path}: --compare overlays max-stress curves; this is a {kind} result")
    check_out(out, inputs=[path, *compare])
    if kind == "fracture_map":
        fracture_map(ds, out)
    elif kind == "profiles":
        profiles(ds, out)
        return [] if int(ds.attrs.get("status_code", 0)) == 0 else [(str(path), 1, 1)]
    else:
        max_stress_curve(ds, out, others)
    failed = []
    for p, d in [(path, ds), *zip(compare, others)]:
        n = int((d["status"] != 0).sum())
        if n:
            failed.append((str(p), n, int(d["status"].size)))
    return failed
