"""Figures from a result file; the figure type comes from the ``plot_kind`` attribute.

- ``fracture_map``: overall max azimuthal stress over fd_star x beta (Pa when the study has
  scales, log colours) with contours at the study's fracture stresses; the crossover-time map
  beside it.
- ``max_stress_curve``: max_s_theta vs fd_star (log-log) with the quasi-static limit and the
  free-drying limit taken from the run's fd_star = inf point (or its largest fd_star),
  crossover time on a second axis, error bars |fine - coarse| from a refinement pair.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from . import meta


class PlotError(ValueError):
    pass


def _mpl():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _squeeze_to(da, keep):
    """Select the first value along every dimension not in ``keep`` (noting it in the title)."""
    note = []
    for d in list(da.dims):
        if d not in keep:
            note.append(f"{d}={da[d].values[0]:g}" if da[d].dtype.kind == "f" else f"{d}={da[d].values[0]}")
            da = da.isel({d: 0})
    return da, note


def _label(ds, name):
    a = ds[name].attrs
    return f"{name} [{a.get('units', '?')}]"


def fracture_map(ds, out):
    plt = _mpl()
    from matplotlib.colors import LogNorm

    stress = "max_s_theta_pa" if "max_s_theta_pa" in ds else "max_s_theta"
    tc = "t_crossover_s" if "t_crossover_s" in ds else "t_crossover"
    for v in (stress, tc):
        if v not in ds:
            raise PlotError(f"a fracture map needs variable {v!r} (add it to study.observables)")
    finite = np.isfinite(ds["fd_star"].values)
    sub = ds.isel(fd_star=np.flatnonzero(finite))
    if sub.sizes["fd_star"] < 2 or sub.sizes["beta"] < 1:
        raise PlotError("a fracture map needs at least two finite fd_star values")
    s, note = _squeeze_to(sub[stress].where(sub["status"] == 0), ("fd_star", "beta"))
    t, _ = _squeeze_to(sub[tc].where(sub["status"] == 0), ("fd_star", "beta"))
    s = s.transpose("beta", "fd_star")
    t = t.transpose("beta", "fd_star")
    x, y = sub["fd_star"].values, sub["beta"].values
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    ax = axes[0]
    sv = s.values
    pos = sv[np.isfinite(sv) & (sv > 0)]
    if pos.size == 0:
        raise PlotError(f"no finite positive {stress} values to map")
    norm = LogNorm(vmin=pos.min(), vmax=pos.max())
    m = ax.pcolormesh(x, y, sv, norm=norm, shading="nearest", cmap="viridis")
    fig.colorbar(m, ax=ax, label="overall max azimuthal effective stress " + f"[{ds[stress].attrs['units']}]")
    levels = np.asarray(ds.attrs.get("fracture_stresses_pa", []), dtype=float).ravel()
    if stress.endswith("_pa") and levels.size and len(y) >= 2:
        inside = levels[(levels > pos.min()) & (levels < pos.max())]
        if inside.size:
            cs = ax.contour(x, y, sv, levels=inside, colors="white", linewidths=1.2)
            ax.clabel(cs, fmt=lambda v: f"{v / 1e6:g} MPa", fontsize=8)
    ax.set_xscale("log")
    ax.set_xlabel("evaporation limit F_d* (dimensionless)")
    ax.set_ylabel("permeability exponent beta")
    ax.set_title("overall max s_theta" + (" (contours: fracture stresses)" if levels.size else ""))
    ax = axes[1]
    tv = t.values
    tpos = tv[np.isfinite(tv) & (tv > 0)]
    if tpos.size:
        m2 = ax.pcolormesh(x, y, tv, norm=LogNorm(vmin=tpos.min(), vmax=tpos.max()), shading="nearest",
                           cmap="magma")
        fig.colorbar(m2, ax=ax, label=f"crossover time t_c [{ds[tc].attrs['units']}]")
    else:
        ax.text(0.5, 0.5, "never evaporation-limited", transform=ax.transAxes, ha="center")
    ax.set_xscale("log")
    ax.set_xlabel("evaporation limit F_d* (dimensionless)")
    ax.set_ylabel("permeability exponent beta")
    ax.set_title("crossover time (end of evaporation-limited drying)")
    fig.suptitle(ds.attrs.get("title", "") + (f"  [{', '.join(note)}]" if note else ""))
    fig.savefig(out, dpi=120)
    plt.close(fig)


def free_drying_limit(smax):
    """The curve's upper limit from the run itself: the fd_star = inf value, else the largest fd_star's."""
    fd = smax["fd_star"].values
    v = smax.values
    inf = ~np.isfinite(fd)
    if inf.any() and np.isfinite(v[inf]).any():
        free = float(v[inf][0])
        return free, f"free drying (fd_star = inf run): {free:.4g}"
    ok = np.isfinite(v) & np.isfinite(fd)
    if not ok.any():
        raise PlotError("no successful scene to take the free-drying limit from")
    k = np.flatnonzero(ok)[-1]
    return float(v[k]), f"largest fd_star run ({fd[k]:g}): {float(v[k]):.4g}"


def _overlay(ax, other):
    """Curves of another max-stress-curve result, one per value of its `cells` axis (if any)."""
    fd = other["fd_star"].values
    finite = np.isfinite(fd)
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
    finite = np.isfinite(fd)
    if finite.sum() < 2:
        raise PlotError("a max-stress curve needs at least two finite fd_star values")
    free, free_label = free_drying_limit(smax)
    fig, ax = plt.subplots(figsize=(7.5, 5.8), constrained_layout=True)
    y = smax.values[finite]
    yerr = err.values[finite] if err is not None else None
    ax.errorbar(fd[finite], y, yerr=yerr, fmt="o-", ms=3, lw=1, capsize=2, color="C0",
                label="overall max s_theta" + bars)
    for other in others:
        _overlay(ax, other)
    ax.axhline(meta.QUASI_STATIC_MAX, ls="-.", color="k", lw=1,
               label=f"quasi-static limit 2/(3 sqrt 3) = {meta.QUASI_STATIC_MAX:.4f}")
    ax.axhline(free, ls=":", color="k", lw=1, label=free_label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("evaporation limit F_d* (dimensionless)")
    ax.set_ylabel("overall max azimuthal effective stress (units of kB T/Omega_p)")
    if tcv is not None and np.isfinite(tcv.values[finite]).any():
        ax2 = ax.twinx()
        ax2.plot(fd[finite], tcv.values[finite], "s--", ms=3, lw=1, color="C3", label="crossover time t_c")
        ax2.set_yscale("log")
        ax2.set_ylabel("crossover time t_c (units of tau)", color="C3")
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    else:
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    ax.set_title(ds.attrs.get("title", "") + (f"  [{', '.join(note)}]" if note else ""), fontsize=10)
    fig.savefig(out, dpi=120)
    plt.close(fig)


def plot_result(path, out, compare=()) -> None:
    with xr.open_dataset(path) as ds:
        ds = ds.load()
    others = []
    for c in compare:
        with xr.open_dataset(c) as o:
            others.append(o.load())
    kind = ds.attrs.get("plot_kind")
    if kind == "fracture_map":
        if others:
            raise PlotError("--compare applies to max-stress curves")
        fracture_map(ds, out)
    elif kind == "max_stress_curve":
        max_stress_curve(ds, out, others)
    else:
        raise PlotError(f"no plot for plot_kind = {kind!r} (plots exist for fracture_map, max_stress_curve)")
