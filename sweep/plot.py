"""Figures from a result file; the figure type comes from the ``plot_kind`` attribute.

- ``fracture_map``: overall max azimuthal stress over fd_star x beta (Pa when the study has
  scales, log colours) with contours at the study's fracture stresses, free drying as a strip of
  its own beside it (same colours); the crossover-time map beside them.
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

from . import meta

KINDS = ("fracture_map", "max_stress_curve")
NEEDS = {   # per plot kind: dimensions, and variables (alternatives: the first present is used)
    "fracture_map": (("fd_star", "beta"), (("status",), ("max_s_theta_pa", "max_s_theta"),
                                           ("t_crossover_s", "t_crossover"))),
    "max_stress_curve": (("fd_star",), (("status",), ("max_s_theta",))),
}


class PlotError(ValueError):
    pass


def _mpl():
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
        raise PlotError(f"--out {out}: {got} is not a figure format; matplotlib writes "
                        + ", ".join("." + f for f in formats))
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
        raise PlotError(f"--out {out}: directory {parent} does not exist; create it or give a path in an "
                        "existing directory")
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
        if not (str(a.get("source", "")).startswith("gelsweep") and "study_hash" in a and "plot_kind" in a):
            raise PlotError(f"{name}: a netCDF file but not a gelsweep result (no gelsweep source, study_hash, "
                            f"plot_kind attributes); {allowed}")
        kind = a["plot_kind"]
        if kind not in kinds:
            what = "overlays" if option == "--compare" else "plots"
            raise PlotError(f"{name}: a result of kind {kind!r}; {what} exist for " + ", ".join(kinds))
        dims, variables = NEEDS[kind]
        for d in dims:
            if d not in ds.dims:
                raise PlotError(f"{name}: a {kind} result without an {d} axis; a {kind} needs axes "
                                + ", ".join(dims))
        for alts in variables:
            if not any(v in ds for v in alts):
                raise PlotError(f"{name}: variable {alts[-1]!r} is missing; a {kind} needs "
                                + ", ".join(alts[-1] for alts in variables))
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
    from .result import free_drying_standin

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
    return 10.0 ** e if log else e


def _save(fig, out) -> None:
    """Temp file + rename: an existing figure is replaced whole or not at all."""
    out = Path(out)
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}{out.suffix}")
    try:
        fig.savefig(tmp, dpi=120, format=out.suffix.lstrip(".").lower())
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()


def fracture_map(ds, out):
    plt = _mpl()
    from matplotlib.colors import LogNorm

    stress = "max_s_theta_pa" if "max_s_theta_pa" in ds else "max_s_theta"
    tc = "t_crossover_s" if "t_crossover_s" in ds else "t_crossover"
    for v in (stress, tc):
        if v not in ds:
            raise PlotError(f"a fracture map needs variable {v!r} (add it to study.observables)")
    free = free_mask(ds)
    sub = ds.isel(fd_star=np.flatnonzero(~free))
    if sub.sizes["fd_star"] < 2 or sub.sizes["beta"] < 1:
        raise PlotError("a fracture map needs at least two finite fd_star values")
    s, note = _squeeze_to(sub[stress].where(sub["status"] == 0), ("fd_star", "beta"))
    t, _ = _squeeze_to(sub[tc].where(sub["status"] == 0), ("fd_star", "beta"))
    s = s.transpose("beta", "fd_star")
    t = t.transpose("beta", "fd_star")
    x, y = sub["fd_star"].values, sub["beta"].values
    sv = s.values
    fv = None
    if free.any():   # free drying: a strip of its own beside the map, on the same colour scale
        fsub = ds.isel(fd_star=np.flatnonzero(free)[:1])
        f, _ = _squeeze_to(fsub[stress].where(fsub["status"] == 0), ("fd_star", "beta"))
        fv = f.transpose("beta", "fd_star").values
    both = sv if fv is None else np.concatenate([sv.ravel(), fv.ravel()])
    pos = both[np.isfinite(both) & (both > 0)]
    if pos.size == 0:
        raise PlotError(f"no finite positive {stress} values to map (did every scene fail? see status, message)")
    norm = LogNorm(vmin=pos.min(), vmax=pos.max())
    if fv is None:
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
        ax, ax_free, ax_tc = axes[0], None, axes[1]
    else:
        fig, axes = plt.subplots(1, 3, figsize=(13, 4.8), constrained_layout=True,
                                 gridspec_kw={"width_ratios": [8, 1, 8]})
        ax, ax_free, ax_tc = axes
    xe, ye = _edges(x, log=True), _edges(y)
    m = ax.pcolormesh(xe, ye, sv, norm=norm, shading="flat", cmap="viridis")
    levels = np.asarray(ds.attrs.get("fracture_stresses_pa", []), dtype=float).ravel()
    if stress.endswith("_pa") and levels.size and len(y) >= 2:
        inside = levels[(levels > pos.min()) & (levels < pos.max())]
        if inside.size:
            cs = ax.contour(x, y, sv, levels=inside, colors="white", linewidths=1.2)
            ax.clabel(cs, fmt=lambda v: f"{v / 1e6:g} MPa", fontsize=8)
    ax.set_xscale("log")
    ax.set_xlim(xe[0], xe[-1])      # the contours would shrink the limits to the cell centres
    ax.set_ylim(ye[0], ye[-1])
    ax.set_xlabel("evaporation limit F_d* (dimensionless)")
    ax.set_ylabel("permeability exponent beta")
    ax.set_title("overall max s_theta" + (" (contours: fracture stresses)" if levels.size else ""))
    if ax_free is not None:
        ax_free.pcolormesh([-0.5, 0.5], ye, fv, norm=norm, shading="flat", cmap="viridis")
        ax_free.set_xticks([0.0], ["free"])
        ax_free.set_yticks([])
        ax_free.set_ylim(ax.get_ylim())
        ax_free.set_title("free\ndrying", fontsize=9)
        if len(y) <= 12:
            for yi, v in zip(y, fv[:, 0]):
                label = "failed" if not np.isfinite(v) else (f"{v / 1e6:.3g}\nMPa" if stress.endswith("_pa")
                                                             else f"{v:.4g}")
                dark = np.isfinite(v) and v > 0 and norm(v) < 0.6     # viridis: dark below ~0.6
                ax_free.text(0.0, yi, label, ha="center", va="center", fontsize=7, color="white" if dark else "black")
    fig.colorbar(m, ax=[a for a in (ax, ax_free) if a is not None],
                 label="overall max azimuthal effective stress " + f"[{ds[stress].attrs.get('units', '?')}]")
    tv = t.values
    tpos = tv[np.isfinite(tv) & (tv > 0)]
    if tpos.size:
        m2 = ax_tc.pcolormesh(xe, ye, tv, norm=LogNorm(vmin=tpos.min(), vmax=tpos.max()), shading="flat",
                              cmap="magma")
        fig.colorbar(m2, ax=ax_tc, label=f"crossover time t_c [{ds[tc].attrs.get('units', '?')}]")
    else:
        ax_tc.text(0.5, 0.5, "never evaporation-limited", transform=ax_tc.transAxes, ha="center")
    ax_tc.set_xscale("log")
    ax_tc.set_xlabel("evaporation limit F_d* (dimensionless)")
    ax_tc.set_ylabel("permeability exponent beta")
    ax_tc.set_title("crossover time (end of evaporation-limited drying)"
                    + ("\nfree drying: never limited" if fv is not None else ""))
    fig.suptitle(ds.attrs.get("title", "") + (f"  [{', '.join(note)}]" if note else ""))
    _save(fig, out)
    plt.close(fig)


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
    plt = _mpl()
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
    ax.errorbar(fd[finite], y, yerr=yerr, fmt="o-", ms=3, lw=1, capsize=2, color="C0",
                label="overall max s_theta" + bars)
    if free.any() and np.isfinite(smax.values[free]).any():
        # free drying has no F_d*: drawn at its stand-in coordinate, right of the finite values
        xf = _free_x(fd, free)
        ax.plot([xf], [smax.values[free][0]], "*", ms=11, color="C1")   # its value: the dotted line's label
        ax.annotate("free drying", (xf, smax.values[free][0]), textcoords="offset points", xytext=(4, -14),
                    ha="right", fontsize=8, color="C1")
    for other in others:
        _overlay(ax, other)
    ax.axhline(meta.QUASI_STATIC_MAX, ls="-.", color="k", lw=1,
               label=f"quasi-static limit 2/(3 sqrt 3) = {meta.QUASI_STATIC_MAX:.4f}")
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
    _save(fig, out)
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
    else:
        max_stress_curve(ds, out, others)
    failed = []
    for p, d in [(path, ds), *zip(compare, others)]:
        n = int((d["status"] != 0).sum())
        if n:
            failed.append((str(p), n, int(d["status"].size)))
    return failed
