"""Finished scenes -> one labelled ``xarray.Dataset`` -> netCDF (netCDF4 engine, atomic write).

Dimensions are the study's axes, in file order.  Fixed numeric scene parameters become scalar
coordinates.  Units, long names and equation labels come from ``sweep.meta`` only.

Free drying (``fd_star = inf``) along an fd_star axis is written as a finite stand-in coordinate
value (``free_drying_standin``) flagged by the boolean coordinate ``free_drying(fd_star)``: plain
xarray plotting (pcolormesh needs finite coordinates) and CF tools then accept the file, and
``ds.sel(fd_star=...)`` still works for every finite value.  Strings are written as CF character
arrays (CF checkers refuse netCDF-4 variable-length strings); they read back as str.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import subprocess
from importlib import metadata as _md
from pathlib import Path

import numpy as np
import xarray as xr

from sweep import meta
from sweep.pipeline.checkpoint import BOOKKEEPING_KEYS, fsync_dir

FLOAT_FILL = np.nan
INT_FILL = -1
FREE_DRYING_STANDIN_MIN = 1e8
COMPRESSION = {"zlib": True, "complevel": 1, "shuffle": True}
CHUNK_CACHE_BYTES = 2 << 20  # per variable while writing (write_atomic)


def free_drying_standin(values) -> float:
    """The fd_star coordinate value of free drying along an axis: a power of ten at least 10x the
    largest finite F_d* of the axis and at least 1e8.  It sorts last (where inf was), sits a decade
    or more beyond the finite values on a log axis, and is 1e8 for every study that stops at
    F_d* <= 1e7 (all shipped studies), so such results line up by fd_star."""
    top = max((v for v in values if math.isfinite(v)), default=1.0)
    return max(FREE_DRYING_STANDIN_MIN, 10.0 ** (math.ceil(math.log10(top)) + 1))


def package_version() -> str:
    try:
        return _md.version("gelsweep")
    except _md.PackageNotFoundError:
        return "unknown"


def git_commit() -> str:
    root = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "describe", "--always", "--dirty", "--abbrev=40"],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "unknown"


def provenance() -> dict:
    import numba

    return {"package_version": package_version(), "git_commit": git_commit(), "numba_version": numba.__version__}


def _col(study, records, key, dtype, fill):
    shape = study.shape
    n = int(np.prod(shape))
    if dtype == "str":

        def text(v):
            return "; ".join(map(str, v)) if isinstance(v, (list, tuple)) else str(v or "")

        arr = np.array([text(records[i].get(key)) for i in range(n)], dtype=object)
    else:
        arr = np.full(n, fill, dtype=dtype)
        for i in range(n):
            v = records[i].get(key)
            if v is not None:
                arr[i] = v
    return arr.reshape(shape)


def _with_attrs(da: xr.DataArray, name: str) -> xr.DataArray:
    """``da`` with exactly the declared attributes of ``name`` (arithmetic can carry an operand's along)."""
    da = da.copy(deep=False)
    da.attrs = meta.attrs_of(name)
    return da


def _coords(study):
    """(dims, coords, free-drying stand-in or None) of a study's result."""
    dims = list(study.axes)
    coords = {}
    standin = None
    for name, values in study.axes.items():
        dt = meta.PARAMETERS[name].dtype
        arr = np.array(values, dtype=object if dt == "str" else dt)
        if name == "fd_star":
            free = np.isinf(arr)
            coords["free_drying"] = (name, free, meta.attrs_of("free_drying"))
            if free.any():
                standin = free_drying_standin(values)
                arr = np.where(free, standin, arr)
        coords[name] = (name, arr, meta.attrs_of(name))
    for name, v in study.fixed.items():
        if name in ("times", "method", "grid") or v is None:
            continue
        coords[name] = ((), np.array(v, dtype=meta.PARAMETERS[name].dtype), meta.attrs_of(name))
        if name == "fd_star":  # a scalar inf plots and checks fine: it stays, flagged like an axis
            coords["free_drying"] = ((), np.array(math.isinf(v)), meta.attrs_of("free_drying"))
    times = tuple(study.fixed.get("times") or ())
    if times:
        coords["time"] = ("time", np.array(times, dtype="f8"), meta.attrs_of("time"))
    return dims, coords, standin


def _observables(study):
    # `resolved` is always written: whether a value meets rtol is part of the value
    return list(study.observables) + ([] if "resolved" in study.observables else ["resolved"])


def build_dataset(study, records: dict, info: dict) -> xr.Dataset:
    """``records``: flat index -> run_scene dict, complete.  ``info``: command, executor.

    The in-memory build from one dict per scene (small studies, tests); ``run_study`` assembles its
    result from the checkpoint's columns instead (``dataset_from_reader``), to the same dataset."""
    n = int(np.prod(study.shape))
    missing = [i for i in range(n) if i not in records]
    if missing:
        raise ValueError(f"{len(missing)} of {n} scenes have no result (first: {missing[0]})")
    dims, coords, standin = _coords(study)
    times = tuple(study.fixed.get("times") or ())

    data = {}
    for name in _observables(study):
        if name in ("a_at", "a_at_err"):
            arr = np.full(study.shape + (len(times),), FLOAT_FILL)
            flat = arr.reshape(n, len(times))
            for i in range(n):
                a = records[i].get(name)
                if a is not None and len(a) == len(times):
                    flat[i] = [np.nan if x is None else x for x in a]
            data[name] = (dims + ["time"], arr, meta.attrs_of(name))
        else:
            dt = meta.OBSERVABLES[name].dtype
            data[name] = (
                dims,
                _col(study, records, name, dt, FLOAT_FILL if dt == "f8" else INT_FILL),
                meta.attrs_of(name),
            )
    for key in BOOKKEEPING_KEYS:
        name = meta.RENAMED.get(key, key)
        v = meta.BOOKKEEPING[name]
        fill = FLOAT_FILL if v.dtype == "f8" else INT_FILL
        data[name] = (dims, _col(study, records, key, v.dtype, fill), meta.attrs_of(name))
    words = dict(meta.STATUS_WORDS)
    for i in range(n):
        c, w = records[i].get("status_code"), records[i].get("status")
        if c is not None and w:
            words.setdefault(int(c), str(w).replace(" ", "_"))
    ds = xr.Dataset(data, coords=coords)
    return _finish(study, ds, words, standin, info)


def _finish(study, ds: xr.Dataset, words: dict, standin, info: dict) -> xr.Dataset:
    """Flag meanings, dimensional twins and global attributes."""
    st = ds["status"].attrs
    st["flag_values"] = np.array(sorted(words), dtype="i8")
    st["flag_meanings"] = " ".join(words[k] for k in sorted(words))

    if study.scales is not None:
        sc = study.scales
        w = ds["omega_ratio"]
        stress = (sc["kB"] * sc["T"] / sc["Omega_f"]) * w
        tau = sc["eta"] * sc["a_d"] ** 2 * (sc["Omega_f"] / w) / (sc["k0"] * sc["kB"] * sc["T"])
        ds["stress_scale"] = stress.reset_coords(drop=True).pipe(_with_attrs, "stress_scale")
        ds["tau"] = tau.reset_coords(drop=True).pipe(_with_attrs, "tau")
        factor = {"stress": ds["stress_scale"], "time": ds["tau"], "length": sc["a_d"], "flux": sc["a_d"] / ds["tau"]}
        for name in study.observables:
            kind = meta.OBSERVABLES[name].twin
            if kind is None:
                continue
            suffix, _ = meta.TWIN[kind]
            twin = (ds[name] * factor[kind]).transpose(*ds[name].dims)
            ds[name + suffix] = _with_attrs(twin, name + suffix)

    now = _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat()
    fixed_plain = {k: (list(v) if isinstance(v, tuple) else v) for k, v in study.fixed.items()}
    cells_attr = study.fixed.get("cells")
    if "cells" in study.axes:
        cells_attr = ", ".join(str(c) for c in study.axes["cells"]) + (" (refinement pair)" if study.refine else "")
    n = int(np.prod(study.shape))
    attrs = {
        "title": study.title,
        "Conventions": "CF-1.8",
        "source": "gelsweep: Bertrand et al. (2016) poromechanical gel-sphere model, sweep.scene.run_scene",
        "history": f"{now} {info.get('command', 'sweep run')}",
        "references": meta.PAPER + ("\n" + meta.GONG if study.fracture else ""),
        "comment": study.description,
        "study_file": study.path,
        "study_hash": study.hash,
        "study_toml": study.text,
        "plot_kind": study.kind,
        "method": str(study.fixed.get("method", "axis")),
        "grid": str(study.fixed.get("grid", "axis")),
        "tolerance": study.fixed["rtol"] if "rtol" in study.fixed else "axis",
        "cells": "auto (chosen from rtol)" if cells_attr is None else cells_attr,
        "refine": int(study.refine),
        "scene_fixed": json.dumps(fixed_plain, allow_nan=True),
        "creation_time": now,
        "executor": info.get("executor", ""),
        "scenes": n,
        "failed_scenes": int((ds["status"] != 0).sum()),
        # ok scenes whose values do not meet rtol (variables resolved, warnings say which and why)
        "unresolved_scenes": int(((ds["status"] == 0) & (ds["resolved"] != 1)).sum()),
    }
    if standin is not None:
        attrs["free_drying_fd_star"] = standin
    attrs.update(provenance())
    if study.scales is not None:
        for k, v in study.scales.items():
            attrs[f"scale_{k}"] = v
    if study.fracture is not None:
        attrs["fracture_stresses_pa"] = np.array(study.fracture["stresses_pa"], dtype="f8")
        attrs["fracture_source"] = study.fracture["source"]
    ds.attrs = attrs
    return ds


# --- the streaming path: the dataset from the checkpoint's columns, in chunks ---------------------

CHUNK_SCENES = 65536  # scenes per chunk of the assembly: 0.5 MB per float variable, ~U(width) x 4 per string


def contiguous_chunks(shape, target: int = CHUNK_SCENES) -> tuple:
    """dask chunks of a C-order array of ``shape`` whose every block is one contiguous run of the flat
    order (so a block is one range of the checkpoint's flat indices) of about ``target`` elements."""
    shape = tuple(int(s) for s in shape)
    for k in range(len(shape)):
        rest = int(np.prod(shape[k + 1 :], dtype=np.int64))
        if rest <= target:
            step = max(1, target // max(rest, 1))
            along = tuple(min(step, shape[k] - j) for j in range(0, shape[k], step)) or (0,)
            return tuple((1,) * shape[j] for j in range(k)) + (along,) + tuple((s,) for s in shape[k + 1 :])
    return tuple((s,) for s in shape)


class _Column:
    """One recorded key of every scene as an array-like over the study's shape (for dask.from_array):
    a block reads the checkpoint records around its range of flat indices (checkpoint.Reader)."""

    def __init__(self, reader, key, kind, shape, ntimes):
        self.reader, self.key, self.kind, self.ntimes = reader, key, kind, ntimes
        self.scene_shape = tuple(shape)
        self.shape = self.scene_shape + ((ntimes,) if kind == "times" else ())
        self.ndim = len(self.shape)
        if kind == "str":
            self.dtype = np.dtype(f"U{max(1, reader.longest.get(key, 0))}")
        elif kind == "times":
            self.dtype = np.dtype("f8")
        else:
            self.dtype = np.dtype(kind)

    def __getitem__(self, key):
        if not isinstance(key, tuple):
            key = (key,)
        key = key + (slice(None),) * (self.ndim - len(key))
        ranges = [range(*k.indices(n)) for k, n in zip(key, self.shape)]
        scene_ranges = ranges[: len(self.scene_shape)]
        out_shape = tuple(len(r) for r in ranges)
        if 0 in out_shape:
            return np.empty(out_shape, dtype=self.dtype)
        grids = np.meshgrid(*[np.asarray(r, dtype=np.int64) for r in scene_ranges], indexing="ij")
        flat = np.ravel_multi_index(grids, self.scene_shape).reshape(-1)
        a, b = int(flat.min()), int(flat.max()) + 1
        vals = self.reader.read(self.key, self.kind, a, b, self.ntimes)[flat - a]
        if self.kind == "times":
            vals = vals[:, np.asarray(ranges[-1], dtype=np.int64)]
        return vals.reshape(out_shape).astype(self.dtype, copy=False)


class RecordView:
    """flat index -> {"status_code", *keys} of one scene, read from the checkpoint's columns (floats;
    None for NaN): the records an analysis stage reads from the grid (sweep.pipeline.stages), as
    build_dataset's run_scene dicts give them for those keys."""

    def __init__(self, reader, n, keys):
        self.n = n
        self.status = reader.read("status_code", "i8", 0, n)
        self.cols = {k: reader.read(k, "f8", 0, n) for k in keys}

    def __len__(self):
        return self.n

    def get(self, i, default=None):
        if not 0 <= i < self.n:
            return default
        r = {"status_code": int(self.status[i])}
        for k, col in self.cols.items():
            v = float(col[i])
            r[k] = None if math.isnan(v) else v
        return r


def dataset_from_reader(study, reader, info: dict) -> xr.Dataset:
    """The result dataset of ``study`` with dask-backed variables that read the checkpoint's columns
    (``checkpoint.Reader``) chunk by chunk: nothing per scene in memory, ~CHUNK_SCENES scenes of one
    variable at a time while it is written.  Equal to build_dataset's, number for number."""
    import uuid

    import dask.array as da

    from sweep.pipeline.checkpoint import record_schema

    schema = record_schema(study)
    kinds = dict(schema.columns)
    dims, coords, standin = _coords(study)
    shape = tuple(study.shape)
    chunks = contiguous_chunks(shape)
    token = uuid.uuid4().hex

    def column(key):
        col = _Column(reader, key, kinds[key], shape, schema.ntimes)
        ch = chunks + (((schema.ntimes,),) if kinds[key] == "times" else ())
        return da.from_array(
            col,
            chunks=ch,
            asarray=False,
            lock=False,
            name=f"gelsweep-{key}-{token}",
            meta=np.empty((0,) * col.ndim, dtype=col.dtype),
        )

    data = {}
    for name in _observables(study):
        d = dims + (["time"] if name in ("a_at", "a_at_err") else [])
        data[name] = (d, column(name), meta.attrs_of(name))
    for key in BOOKKEEPING_KEYS:
        name = meta.RENAMED.get(key, key)
        # strings stay fixed-width unicode here (xarray encodes those lazily; they read back as str)
        data[name] = (dims, column(key), meta.attrs_of(name))
    words = dict(meta.STATUS_WORDS)
    for c, w in reader.words.items():
        words.setdefault(int(c), w)
    ds = xr.Dataset(data, coords=coords)
    return _finish(study, ds, words, standin, info)


def _chars_by_chunk(ds: xr.Dataset) -> xr.Dataset:
    """Dask-backed strings (dataset_from_reader's) as UTF-8 bytes, encoded chunk by chunk.

    xarray encodes a dask array of strings for netCDF by computing it whole (measured: 1e6 cheap
    scenes, client peak 824 MB with the four string variables, 420 MB without); here each chunk
    becomes its UTF-8 bytes padded to the longest string (what xarray does to an in-memory array:
    the same char dimension string{N}, the same _Encoding attribute, the same str on reading)."""
    import dask.array as da

    out = ds
    for name, v in ds.data_vars.items():
        if v.dtype.kind != "U" or not isinstance(v.data, da.Array):
            continue
        w = v.dtype.itemsize // 4  # sized by the longest UTF-8 string in bytes (checkpoint.Reader)

        def utf8(b, w=w):
            return np.char.encode(b, "utf-8").astype(f"S{w}")

        # fixed-width bytes: xarray splits those into characters lazily, block by block
        data = v.data.map_blocks(utf8, dtype=f"S{w}")
        if out is ds:
            out = ds.copy()
        out[name] = xr.Variable(v.dims, data, attrs={**v.attrs, "_Encoding": "utf-8"})
    return out


def write_atomic(ds: xr.Dataset, out) -> None:
    """Write ``out`` as temp file + fsync + ``os.replace``: readers see the old file or the new one."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}")
    # strings as CF character arrays (cfchecker 4.1 refuses netCDF-4 vlen strings); read back as str.
    # Compressed (zlib level 1 + shuffle): the 1e6-scene cheap result is 11.4 MB against 96.8 MB
    # uncompressed (docs/scaling.md)
    ds = _chars_by_chunk(ds)
    encoding = {}
    for name, v in ds.variables.items():
        if v.dtype == object or v.dtype.kind == "U":
            encoding[name] = {"dtype": "S1"}
        if name in ds.data_vars and v.ndim:
            encoding.setdefault(name, {}).update(COMPRESSION)
            if v.chunks:
                # netCDF chunks = the dask blocks, so that each block written fills whole chunks,
                # which HDF5 compresses and can drop (netCDF's default put a 1e6-scene variable in
                # one chunk, rewritten block by block); see the chunk cache below
                block = tuple(c[0] for c in v.chunks) + ((v.dtype.itemsize,) if v.dtype.kind == "S" else ())
                encoding[name]["chunksizes"] = block
    import netCDF4

    cache = netCDF4.get_chunk_cache()
    # HDF5's per-variable chunk cache (64 MiB by default) kept every written chunk: the whole result,
    # uncompressed, until the file closed (1e6 cheap scenes: client peak 568 MB, 399 MB with 2 MB)
    netCDF4.set_chunk_cache(CHUNK_CACHE_BYTES, 101, 1.0)
    try:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, out)
        fsync_dir(out.parent)
    finally:
        netCDF4.set_chunk_cache(*cache)
        if tmp.exists():
            tmp.unlink()
