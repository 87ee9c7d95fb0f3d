"""Space-time fields of one scene as an ``xarray.Dataset`` (``scene_fields(scene, times)``,
``gelsweep fields``).

Layout:
- dims ``(time, R)``: R the dry (Lagrangian) radius, the cell centres of the finest grid the
  ladder used and then the surface R = 1; the coordinate ``r(time, R)`` is the current radius
  (``r(time, R=1) = a``).  Variables phi_f, J, u_s, s_r, s_theta, p, mu_f, Pi, sigma_r,
  sigma_theta, sigma_mean, sigma_shear, each with ``<name>_err`` (the ladder's coarse/fine
  difference, solver.fields.ladder_fields: how) when a ladder ran; ``r_face(time, R_face)`` the
  current radius of the cell faces (solid volume: sum (1 - phi_f) d(r_face**3)/3 = 1/3).
- ``time``: exactly the requested times (sorted, duplicates once), by dense output of the
  integrator (kernels.dense.snapshot: per-face cubic Hermite of the state between the two
  accepted steps around each time, from the right-hand sides at both ends, as a(t) is
  interpolated).  Chosen over stepping onto the times: the run is the run without fields, step
  for step, so the fields agree with the scene's scalars and a study scene's numbers do not
  depend on whether fields were asked for.  After the run settled: the final state.
- dim ``t_step``: every accepted step of the finest grid, a, F_d, phi_s, max_r_s_theta, mu_s,
  capped (the kernel's trace rows).
- dim ``level``: porosity isolines ``r_phi(time, level)``; ``a_core(time)`` the core-shell
  interface.
- Attributes: the scene's parameters, its scalar results (max_s_theta and its error, ...),
  ``plot_kind = "profiles"`` (sweep.plot).  Units, long names and paper equations: sweep.meta.
- With ``scales`` (sweep.units.Scales): dimensional twins (``_pa``, ``_s``, ``_m``, ``_m_s``).
"""

from __future__ import annotations

import json
import math

import numpy as np
import xarray as xr

from sweep import meta

PLOT_KIND = "profiles"
ISOLINE_LEVELS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95)
TRACE_VARS = ("t_step", "a", "F_d", "phi_s", "max_r_s_theta", "mu_s", "capped")  # kernels.solve trace columns
MAX_TIMES = 2000


class FieldsError(ValueError):
    """Bad input of a fields request (the message names what is wrong and what is allowed)."""


def check_times(times) -> np.ndarray:
    """The requested times as a sorted array of distinct finite numbers >= 0; FieldsError otherwise."""
    try:
        t = np.asarray([float(x) for x in times], dtype=float)
    except (TypeError, ValueError):
        raise FieldsError(f"field times must be numbers, got {times!r}; allowed: finite numbers >= 0") from None
    if t.size == 0:
        raise FieldsError(f"no field times given; allowed: 1 to {MAX_TIMES} finite numbers >= 0")
    bad = t[~(np.isfinite(t) & (t >= 0.0))]
    if bad.size:
        raise FieldsError(f"field time {bad[0]!r} is not finite and >= 0; allowed: finite numbers >= 0")
    t = np.unique(t)
    if t.size > MAX_TIMES:
        raise FieldsError(f"{t.size} field times; allowed: at most {MAX_TIMES} (each costs a state of every cell)")
    return t


def log_times(a: float, b: float, n: int) -> np.ndarray:
    """n times log-spaced from a to b (0 < a < b, n >= 2), with t = 0 first (the initial state)."""
    if not (math.isfinite(a) and math.isfinite(b) and 0.0 < a < b):
        raise FieldsError(f"log times need 0 < A < B, both finite, got A = {a!r}, B = {b!r}; allowed: 0 < A < B")
    if not (2 <= n <= MAX_TIMES - 1):
        raise FieldsError(f"log times need N in [2, {MAX_TIMES - 1}], got {n}")
    return np.concatenate(([0.0], np.logspace(math.log10(a), math.log10(b), n)))


def _v(data, dims, name):
    return xr.Variable(dims, data, attrs=meta.attrs_of(name))


def _field_runs(out: dict):
    """(finest full run, next coarser run or None) among the runs with snapshots."""
    runs = [r for r in out.get("field_runs", []) if "snap_v" in r and r["status_code"] == 0]
    if not runs:
        runs = [r for r in out.get("field_runs", []) if "snap_v" in r]
    if not runs:
        return None, None
    top = max(r["cells"] for r in runs)
    fine = [r for r in runs if r["cells"] == top][-1]
    coarser = [r for r in runs if r["cells"] < top]
    return fine, (coarser[-1] if coarser else None)


def fields_over_rtol(f: dict, rtol: float) -> dict:
    """name -> relative error of the fields whose error estimate is above rtol, by the measure of
    docs/numerics.md "Error estimates": max over (time, R) of |<name>_err| divided by the field's
    range max - min over (time, R) (a field's own scale: sigma_r is 0 at the surface, a stress
    changes sign, so a pointwise relative error says nothing there)."""
    out = {}
    for name, x in f.items():
        if not name.endswith("_err") or name[:-4] not in f:
            continue
        v = f[name[:-4]]
        ok = np.isfinite(v) & np.isfinite(x)
        if not ok.any():
            continue
        span = float(np.max(v[ok]) - np.min(v[ok]))
        e = float(np.max(x[ok]))
        rel = e / span if span > 0.0 else (0.0 if e == 0.0 else math.inf)
        if rel > rtol:
            out[name[:-4]] = rel
    return out


def isolines(R, r, phi, levels=ISOLINE_LEVELS) -> np.ndarray:
    """r_phi(time, level): the current radius where phi_f crosses each level, the outermost
    crossing (between neighbouring points along R, linear in R, r interpolated alike); NaN where
    the level is not crossed."""
    phi, r = np.asarray(phi, dtype=float), np.asarray(r, dtype=float)
    d = phi[:, None, :] - np.asarray(levels, dtype=float)[None, :, None]  # (time, level, R)
    lo, hi = d[:, :, :-1], d[:, :, 1:]
    cross = (np.sign(lo) * np.sign(hi) <= 0) & (lo != hi)  # NaN rows never cross
    has = cross.any(axis=2)
    i = cross.shape[2] - 1 - np.argmax(cross[:, :, ::-1], axis=2)  # the last crossing, (time, level)
    dl = np.take_along_axis(lo, i[:, :, None], axis=2)[:, :, 0]
    dh = np.take_along_axis(hi, i[:, :, None], axis=2)[:, :, 0]
    r0 = np.take_along_axis(r, i, axis=1)
    r1 = np.take_along_axis(r, i + 1, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = r0 + dl / (dl - dh) * (r1 - r0)
    return np.where(has, out, np.nan)


def core_interface(R, r, phi, phi0: float, phi_eq: float) -> np.ndarray:
    """a_core(time): the core-shell interface, the current radius of the porosity isoline midway
    between the initial and the equilibrium porosity, (phi0 + phi_eq)/2 (the outermost crossing):
    the boundary between the low-porosity core and the high-porosity shell of swelling, and the
    drying front of drying.  The paper thresholds a shadowgraph (app:coreshell); this is the
    model's counterpart.  NaN where that porosity is not crossed (before t = 0+, after the front)."""
    return isolines(R, r, phi, (core_level(phi0, phi_eq),))[:, 0]


def core_level(phi0: float, phi_eq: float) -> float:
    """The porosity of the core-shell interface: midway between the initial and the equilibrium one."""
    return 0.5 * (phi0 + phi_eq)


def _attr_value(v):
    if isinstance(v, bool):
        return int(v)
    if v is None:
        return np.nan
    if isinstance(v, (int, float, str)):
        return v
    return None


SCALAR_KEYS = (
    "a0",
    "a_eq",
    "a_final",
    "t_final",
    "max_s_theta",
    "max_s_theta_err",
    "t_max_s_theta",
    "r_max_s_theta",
    "max_at_surface",
    "t_crossover",
    "t_crossover_err",
    "t50",
    "t90",
    "t99",
    "t99_err",
    "fd_initial",
    "fd_max",
    "min_J",
    "resolved",
    "status",
    "status_code",
    "message",
    "cells",
    "grid",
    "method",
    "steps",
    "wall_s",
)


def scene_fields(scene, times, policy=None, scales=None) -> xr.Dataset:
    """The space-time fields of one scene at the requested times.

    Asking for fields runs the full model (never the quasi-static shortcut) and records every
    accepted step; the scalars (attributes of the Dataset) are those of ``run_scene(scene)``.

    Parameters
    ----------
    scene : Scene
        The scene to solve (not ``grid="paper"``: the paper's scheme keeps no snapshots).
    times : sequence of float
        Times >= 0 (in tau), at most MAX_TIMES; sorted, duplicates kept once.
    policy : solver.policy.Policy, optional
        The numerics constants (default: ``DEFAULT_POLICY``).
    scales : sweep.units.Scales, optional
        If given, dimensional twins (``_pa``, ``_s``, ``_m``, ``_m_s``) are added.

    Returns
    -------
    xarray.Dataset
        Fields on ``(time, R)``, the time series of every accepted step on ``t_step``, isolines on
        ``level`` (layout: this module's docstring), CF attributes from ``sweep.meta``.

    Raises
    ------
    FieldsError
        On bad input, before any work: the message names what is wrong and what is allowed.

    Examples
    --------
    >>> from sweep import Scene, scene_fields
    >>> ds = scene_fields(Scene(mu0=-5e3, mu=0.0), [0.0, 1e-4, 1e-3])
    >>> ds.phi_f.dims
    ('time', 'R')
    """
    from solver.fields import FIELD_NAMES, FIELD_TRACE_ROWS, ladder_fields
    from solver.policy import DEFAULT_POLICY
    from solver.resolution import run, time_regime, time_tolerance

    t = check_times(times)
    if scene.grid == "paper":
        raise FieldsError(
            "grid = paper has no fields (the paper's Eulerian scheme keeps no snapshots); "
            "allowed: grid clustered or uniform"
        )
    policy = DEFAULT_POLICY if policy is None else policy
    sc = scene.replace(times=tuple(float(x) for x in t))
    out = run(sc, 0, policy, fields_at=t)
    fine, coarse = _field_runs(out)
    if fine is None:
        raise RuntimeError("the solver returned no snapshots")
    tol = time_tolerance(sc, policy)
    f = ladder_fields(fine, coarse, sc, dict(policy.time_err_c)["fields"][time_regime(sc, tol)] * tol)
    # one Dataset constructor call over plain Variables: assigning ~40 variables one by one aligns
    # and copies the whole Dataset each time (measured 55 ms of a 13 ms free-swelling scene)
    tr2 = ("time", "R")
    coords = {
        "time": _v(t, ("time",), "time"),
        "R": _v(f["R"], ("R",), "R"),
        "R_face": _v(f["R_face"], ("R_face",), "R_face"),
        "r": _v(f["r"], tr2, "r"),
    }
    data = {"r_face": _v(f["r_face"], ("time", "R_face"), "r_face")}
    for name in FIELD_NAMES:
        if name == "r":
            continue
        data[name] = _v(f[name], tr2, name)
        if name + "_err" in f:
            data[name + "_err"] = _v(f[name + "_err"], tr2, name + "_err")
    a_at = np.array([np.nan if x is None else x for x in out["a_at"]], dtype=float)
    a_err = np.array([np.nan if x is None else x for x in out["a_at_err"]], dtype=float)
    data["a_at"] = _v(a_at, ("time",), "a_at")
    data["a_at_err"] = _v(a_err, ("time",), "a_at_err")
    data["F_d_at"] = _v(f["F_d"], ("time",), "F_d_at")
    data["capped_at"] = _v(f["capped"].astype("i8"), ("time",), "capped_at")
    trace = fine.get("trace")
    trace = np.zeros((0, len(TRACE_VARS))) if trace is None else trace
    coords["t_step"] = _v(trace[:, 0], ("t_step",), "t_step")
    for j, name in enumerate(TRACE_VARS[1:], start=1):
        col = trace[:, j].astype("i8") if name == "capped" else trace[:, j]
        data[name] = _v(col, ("t_step",), name)
    coords["level"] = _v(np.array(ISOLINE_LEVELS), ("level",), "level")
    # the isolines and the core-shell interface (core_interface) in one pass
    phi0, phi_eq = 1.0 - 1.0 / out["a0"] ** 3, 1.0 - 1.0 / out["a_eq"] ** 3
    lines = isolines(f["R"], f["r"], f["phi_f"], ISOLINE_LEVELS + (core_level(phi0, phi_eq),))
    data["r_phi"] = _v(lines[:, :-1], ("time", "level"), "r_phi")
    data["a_core"] = _v(lines[:, -1], ("time",), "a_core")

    warnings = list(out.get("warnings", []))
    over = {} if coarse is None else fields_over_rtol(f, scene.rtol)
    if trace.shape[0] >= FIELD_TRACE_ROWS:
        warnings.append(f"the t_step series holds the first {FIELD_TRACE_ROWS} accepted steps only")
    if coarse is None:
        warnings.append("no field error estimate: one grid (the _err variables are absent)")
    elif over:
        warnings.append(
            f"fields above rtol = {scene.rtol:g} (max |<name>_err| / the field's range over time and R): "
            + ", ".join(f"{k} {v:.2g}" for k, v in over.items())
        )
    attrs = {
        "title": "space-time fields of one scene",
        "Conventions": "CF-1.8",
        "source": (
            "gelsweep: Bertrand et al. (2016) poromechanical gel-sphere model, sweep.analysis.fields.scene_fields"
        ),
        "references": meta.PAPER,
        "plot_kind": PLOT_KIND,
        "comment": (
            "fields of the finest grid (cells_fields) at exactly the requested times (dense output); "
            "scalars from the grid ladder"
        ),
        "cells_fields": int(fine["cells"]),
        "cells_coarse": int(coarse["cells"]) if coarse is not None else -1,
        "levels": json.dumps(out.get("levels", [])),
        "warnings": "; ".join(warnings),
        # 1: every field's error estimate within rtol (fields_over_rtol), 0: not, -1: no estimate
        "fields_resolved": -1 if coarse is None else int(not over),
        "scene": json.dumps(
            {
                k: getattr(scene, k)
                for k in (
                    "mu0",
                    "mu",
                    "fd_star",
                    "beta",
                    "omega_ratio",
                    "alpha",
                    "chi",
                    "rtol",
                    "cells",
                    "method",
                    "grid",
                )
            },
            allow_nan=True,
        ),
    }
    for k in ("mu0", "mu", "fd_star", "beta", "omega_ratio", "alpha", "chi", "rtol"):
        attrs[k] = float(getattr(scene, k))
    for k in SCALAR_KEYS:
        v = _attr_value(out.get(k))
        if v is not None:
            attrs[k] = v
    ds = xr.Dataset(data, coords=coords, attrs=attrs)
    if scales is not None:
        ds = with_twins(ds, scales, scene.omega_ratio)
    return ds


def with_twins(ds: xr.Dataset, scales, omega_ratio: float) -> xr.Dataset:
    """Dimensional twins of every variable and coordinate with a twin kind in sweep.meta
    (stresses without a dry radius; times, lengths and fluxes need a_d)."""
    factor = {"stress": scales.stress_scale(omega_ratio)}
    if scales.a_d is not None:
        factor.update(time=scales.tau(omega_ratio), length=scales.a_d, flux=scales.rate_scale(omega_ratio))
    coords, data = {}, {}
    for name, var in ds.variables.items():
        v = meta.FIELDS.get(name) or meta.COORDS.get(name) or meta.OBSERVABLES.get(name)
        kind = "time" if name == "time" else (v.twin if v is not None else None)
        if kind is None or kind not in factor:
            continue
        suffix, _ = meta.TWIN[kind]
        twin = xr.Variable(var.dims, var.values * factor[kind], attrs=_twin_attrs(name, kind))
        (coords if name in ds.coords else data)[name + suffix] = twin
    ds = ds.assign_coords(coords).assign(data)  # two calls, not one per twin (each copies ds)
    ds.attrs["stress_scale_pa"] = factor["stress"]
    for k, val in scales.as_dict().items():
        if val is not None:
            ds.attrs[f"scale_{k}"] = val
    return ds


def _twin_attrs(name: str, kind: str) -> dict:
    if name == "time":
        return {"units": "s", "long_name": "requested output time", "paper_equation": "eq:tau"}
    return meta.attrs_of(name + meta.TWIN[kind][0])


def check_out(out) -> None:
    """Refuse an --out for the fields file before any work: not .nc, a directory, a parent that is
    missing or not writable, or an existing file that is not a fields result (never overwritten;
    an existing fields result is replaced, atomically, as a figure is)."""
    import os
    from pathlib import Path

    out = Path(out)
    if out.suffix != ".nc":
        raise FieldsError(f"--out {out}: the fields file is netCDF; give a name ending in .nc")
    if out.is_dir():
        raise FieldsError(f"--out {out}: is a directory; give a file name such as {out / 'scene.nc'}")
    parent = out.parent
    if not parent.is_dir():
        raise FieldsError(
            f"--out {out}: directory {parent} does not exist; create it or give a path in an existing directory"
        )
    if not os.access(parent, os.W_OK | os.X_OK):
        raise FieldsError(f"--out {out}: directory {parent} is not writable; give a path in a writable directory")
    if out.exists():
        try:
            with xr.open_dataset(out) as old:
                kind = old.attrs.get("plot_kind")
        except Exception:  # noqa: BLE001  (any unreadable file: not ours, so not overwritten)
            kind = None
        if kind != PLOT_KIND:
            raise FieldsError(
                f"--out {out} exists and is not a gelsweep fields file; it will not be overwritten: "
                "choose another --out or remove it"
            )
