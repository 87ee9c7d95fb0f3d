"""Typed results: what ``run_scene``, ``critical_rate`` and ``at_rate`` return.

Each result is an immutable object with one attribute per field (``r.max_s_theta``,
``r.max_s_theta_err``, ``r.verdict``, ...) and is also a read-only ``Mapping`` of the same
fields (``r["max_s_theta"]``, ``"t99" in r``, ``dict(r)``), so code that reads results by key
keeps working and a memoised result can be shared without being changed by a caller.
``to_dict()`` gives a plain, independent ``dict`` of exactly the keys the command line prints
with ``--json`` (``gelsweep scene --json``, ``gelsweep critical --json``).

Units and long names come from :mod:`sweep.meta`, the one table of every output variable:
``r.units("max_s_theta")``, ``r.long_name("t99")``, ``r.attrs("t99")`` (the CF attributes the
netCDF files carry) and, for a scene, ``r.to_xarray()``: a 0-d ``xarray.Dataset`` of the
observables with those attributes.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping

__all__ = ["Result", "SceneResult", "CriticalResult", "AtRateResult"]


_IMMUTABLE = (bool, int, float, str, type(None))


def _plain_copy(x):
    """A deep copy of result data (numbers, strings, None, lists, tuples, dicts, arrays), built
    directly for those types (copy.deepcopy for anything else): to_dict runs once per scene of
    a study, where deepcopy's generic machinery cost ~5x as much."""
    if isinstance(x, _IMMUTABLE):
        return x
    if type(x) is list:
        return [_plain_copy(v) for v in x]
    if type(x) is tuple:
        return tuple(_plain_copy(v) for v in x)
    if type(x) is dict:
        return {k: _plain_copy(v) for k, v in x.items()}
    return copy.deepcopy(x)


def _fmt(v) -> str:
    if isinstance(v, float):
        return "NaN" if math.isnan(v) else f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        inner = ", ".join(_fmt(x) for x in v[:4])
        return f"[{inner}{', ...' if len(v) > 4 else ''}]"
    return repr(v) if isinstance(v, str) else str(v)


class Result(Mapping):
    """A read-only mapping of named values with attribute access (the base of the typed results).

    Parameters
    ----------
    data : Mapping
        The fields, by name; copied.

    Notes
    -----
    Fields are read as attributes or as keys; neither can be assigned.  ``to_dict()`` returns a
    deep copy as a plain ``dict``.  The metadata of a field, ``attrs(name)``, ``units(name)`` and
    ``long_name(name)``, takes the name of a field of this result and raises ``KeyError`` for a
    name that is not one or has no declared metadata (bookkeeping such as ``levels``).
    """

    __slots__ = ("_data",)
    # the groups of sweep/variables.toml's [results] that declare the fields sweep.meta's other
    # groups do not declare under that name (sweep.meta.result_fields; a later group wins)
    _OWN_GROUPS: tuple = ()
    # field -> sweep.meta variable name, where they differ
    _META_NAME: dict = {}
    _HEADLINE: tuple = ()  # the fields the repr shows first

    def __init__(self, data: Mapping):
        object.__setattr__(self, "_data", dict(data))

    # -- Mapping ----------------------------------------------------------------------------------
    def __getitem__(self, key):
        return self._data[key]

    def __iter__(self):
        return iter(self._data)

    def __len__(self):
        return len(self._data)

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self._data[name]
        except KeyError:
            raise AttributeError(
                f"{type(self).__name__} has no field {name!r}; fields: {', '.join(self._data)}"
            ) from None

    def __setattr__(self, name, value):
        raise AttributeError(f"{type(self).__name__} is read-only (use to_dict() for a mutable copy)")

    def __delattr__(self, name):
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __dir__(self):
        return sorted(set(super().__dir__()) | {k for k in self._data if k.isidentifier()})

    def __reduce__(self):
        return (type(self), (self._data,))

    def __copy__(self):
        return self

    def __deepcopy__(self, memo):
        return type(self)(copy.deepcopy(self._data, memo))

    # -- plain data and metadata ------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The fields as a new plain ``dict``, exactly the keys and values of the result in order (a
        deep copy: changing it leaves the result as it is)."""
        return {k: _plain_copy(v) for k, v in self._data.items()}

    def attrs(self, name: str) -> dict:
        """The CF attributes of field ``name``: ``units``, ``long_name``, and where declared
        ``paper_equation``, ``comment``, ``flag_values``/``flag_meanings``."""
        if name not in self._data:
            raise KeyError(f"{name!r} is not a field of this {type(self).__name__}")
        from sweep import meta

        own = meta.result_fields(*self._OWN_GROUPS)
        if name in own:
            units, long_name = own[name]
            return ({} if units is None else {"units": units}) | {"long_name": long_name}
        return meta.attrs_of(self._META_NAME.get(name, name))

    def units(self, name: str) -> str | None:
        """The units of field ``name``: ``"1"`` for a dimensionless number (in the paper's scales,
        named in its long name), an SI or lab unit for a dimensional one, ``None`` for text.

        Examples
        --------
        >>> r = run_scene(Scene(fd_star=1e4))  # doctest: +SKIP
        >>> r.units("max_s_theta"), r.long_name("max_s_theta")  # doctest: +SKIP
        ('1', 'overall maximum over r and t of the azimuthal effective stress s_theta, scaled by ...')
        """
        return self.attrs(name).get("units")

    def long_name(self, name: str) -> str:
        """What field ``name`` is, in words (with the scale of a dimensionless value), as in the
        netCDF files."""
        return self.attrs(name)["long_name"]

    # -- display ------------------------------------------------------------------------------------
    def _title(self) -> str:
        return type(self).__name__

    def __repr__(self) -> str:
        keys = [k for k in self._HEADLINE if k in self._data]
        width = max((len(k) for k in keys), default=0)
        lines = [self._title()]
        for k in keys:
            v = self._data[k]
            err = self._data.get(k + "_err")
            text = _fmt(v) + ("" if err is None or k + "_err" in keys else f" +- {_fmt(err)}")
            lines.append(f"  {k:<{width}}  {text}")
        rest = len(self._data) - len(keys)
        if rest > 0:
            lines.append(f"  ... and {rest} more fields (to_dict(), or by attribute)")
        return "\n".join(lines)

    def _repr_pretty_(self, p, cycle):  # IPython
        p.text(repr(self))


class SceneResult(Result):
    """The observables of one scene: what :func:`sweep.run_scene` returns.

    Every field is an attribute (``r.max_s_theta``, ``r.max_s_theta_err``, ``r.t99``, ``r.a_at``,
    ``r.status``, ``r.warnings``, ...), and the object is also a read-only ``Mapping`` of the same
    fields.  ``to_dict()`` gives exactly the keys of ``gelsweep scene --json`` (without the
    command's own ``startup_s``).  ``None`` means "no value" (e.g. ``t_crossover`` of a scene that
    is never evaporation-limited, ``*_err`` without a grid ladder).  Values are dimensionless, in
    the paper's scales; :func:`sweep.units.dimensional_twins` adds SI and lab-unit twins.

    Attributes
    ----------
    scene : Scene or None
        The scene that was solved.

    Examples
    --------
    >>> from sweep import Scene, run_scene
    >>> r = run_scene(Scene(fd_star=1e4))
    >>> round(r.max_s_theta, 2), r.status
    (2.93, 'ok')
    >>> r.units("t99"), r["t99"] == r.t99
    ('1', True)
    >>> ds = r.to_xarray()  # 0-d Dataset, CF attributes from sweep.meta
    """

    __slots__ = ("scene",)
    _META_NAME = {"status_code": "status", "cells": "cells_used", "method": "method_used", "grid": "grid_used"}
    _OWN_GROUPS = ("scene",)
    _HEADLINE = (
        "max_s_theta",
        "t_max_s_theta",
        "r_max_s_theta",
        "t_crossover",
        "t50",
        "t99",
        "a0",
        "a_eq",
        "a_at",
    )

    def __init__(self, data: Mapping, scene=None):
        super().__init__(data)
        object.__setattr__(self, "scene", scene)

    def __reduce__(self):
        return (type(self), (self._data, self.scene))

    def __deepcopy__(self, memo):
        return type(self)(copy.deepcopy(self._data, memo), self.scene)

    def _title(self) -> str:
        d = self._data
        where = d.get("method", "?")
        lv = d.get("levels") or []
        if len(lv) > 1:
            where += f" on a ladder of {len(lv)} grids up to {d.get('cells')} cells"
        elif d.get("cells") is not None:
            where += f" on {d.get('cells')} cells"
        res = {1: "meets rtol", 0: "above rtol", -1: "no error estimate"}.get(d.get("resolved"), "")
        head = f"SceneResult: {d.get('status', '?')} ({where}{', ' + res if res else ''})"
        warn = d.get("warnings") or []
        return head + "".join(f"\n  warning: {w}" for w in warn)

    def to_xarray(self):
        """The result as a 0-d ``xarray.Dataset``, like one point of a study's output file.

        The observables and bookkeeping declared in :mod:`sweep.meta` become variables with its
        CF attributes (``units``, ``long_name``, ``paper_equation``, ...) under the dataset's
        names (``status`` the status code, ``cells_used``, ``method_used``, ``grid_used``); ``a_at``
        and ``a_at_err`` lie along ``time`` (the scene's ``times``); the scene's parameters are
        scalar coordinates.  ``None`` becomes NaN (floats) or -1 (integers); ``warnings`` is one
        "; "-joined string.  Fields without declared metadata (``levels``, ``extrapolated``,
        ``trace``) are left out.

        Returns
        -------
        xarray.Dataset

        Examples
        --------
        >>> ds = run_scene(Scene(fd_star=1e4)).to_xarray()  # doctest: +SKIP
        >>> ds.max_s_theta.attrs["units"], float(ds.max_s_theta)  # doctest: +SKIP
        ('1', 2.930...)
        """
        import numpy as np
        import xarray as xr

        from sweep import meta

        def value(v, dtype):
            if dtype == "str":
                return "; ".join(map(str, v)) if isinstance(v, (list, tuple)) else ("" if v is None else str(v))
            if v is None:
                return np.nan if dtype == "f8" else -1
            return v

        data = {}
        for key, v in self._data.items():
            name = self._META_NAME.get(key, key)
            var = meta.OBSERVABLES.get(name) or meta.BOOKKEEPING.get(name)
            if var is None or key == "status":
                continue
            if key in ("a_at", "a_at_err"):
                arr = np.array([np.nan if x is None else x for x in (v or [])], dtype="f8")
                data[name] = ("time", arr, meta.attrs_of(name))
                continue
            dt = var.dtype
            arr = np.array(value(v, dt), dtype=object if dt == "str" else dt)
            data[name] = ((), arr, meta.attrs_of(name))
        coords = {}
        if self.scene is not None:
            for name, var in meta.PARAMETERS.items():
                v = getattr(self.scene, name)
                if v is None:
                    continue
                coords[name] = ((), np.array(v, dtype=object if var.dtype == "str" else var.dtype), meta.attrs_of(name))
            n = len(data.get("a_at", ((), []))[1])
            if n and len(self.scene.times) == n:
                coords["time"] = ("time", np.array(self.scene.times, dtype="f8"), meta.attrs_of("time"))
        ds = xr.Dataset(data, coords=coords)
        code = self._data.get("status_code")
        if "status" in ds and code is not None and self._data.get("status"):
            words = dict(meta.STATUS_WORDS)
            words.setdefault(int(code), str(self._data["status"]).replace(" ", "_"))
            ds["status"].attrs["flag_values"] = np.array(sorted(words), dtype="i8")
            ds["status"].attrs["flag_meanings"] = " ".join(words[k] for k in sorted(words))
        ds.attrs = {"Conventions": "CF-1.8", "references": meta.PAPER}
        return ds


class _SearchResult(Result):
    """The base of critical_rate's and at_rate's results: the metadata of the fields both calls
    give (the group ``results.search``, after each subclass's own), and a title naming the field
    that says how the call ended (``_TITLE_FIELD``)."""

    __slots__ = ()
    _TITLE_FIELD = ""

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls._OWN_GROUPS = cls._OWN_GROUPS + ("search",)

    def _title(self) -> str:
        return f"{type(self).__name__}: {self._data.get(self._TITLE_FIELD)}"


class CriticalResult(_SearchResult):
    """The critical drying rate of one drying scene: what :func:`sweep.critical_rate` returns.

    Every field is an attribute and a key of this read-only ``Mapping``; ``to_dict()`` gives
    exactly the keys of ``gelsweep critical --json`` (without the command's ``scene`` and
    ``scales``).  ``None``: no value (e.g. no rate in m/s without a dry radius).

    Attributes
    ----------
    verdict : str
        ``critical``, ``cracks-at-any-rate``, ``never-cracks`` or ``failed``.
    critical_fd_star, critical_fd_star_err : float or None
        The largest solved F_d* below the fracture stress, and its error bar.
    critical_rate_m_s, critical_rate_mm_h : float or None
        The same in m/s and mm/h (each with ``_err``), given a dry radius.
    fracture_stress, fracture_stress_pa, stress_scale_pa : float
        The fracture stress (dimensionless and in Pa) and the stress scale kB T/Omega_p.
    max_s_theta_qs, max_s_theta_free : float or None
        The quasi-static and free-drying limits of the max stress (``max_s_theta_free_err``).
    bracket, points : list
        The final bracket, and every solved [F_d*, max_s_theta, max_s_theta_err], sorted.
    monotone : bool or None
        Whether the solved stresses rise with F_d* within their error estimates.
    tau_s, rtol, solves, wall_s, message
        Time scale, accuracy asked, new solves, time spent, and the verdict in words.

    Examples
    --------
    >>> from sweep import Scene, critical_rate
    >>> c = critical_rate(Scene(mu0=0.0, mu=-5e3), "100 kPa")  # doctest: +SKIP
    >>> c.verdict, c.critical_fd_star, c.units("critical_fd_star")  # doctest: +SKIP
    ('critical', 2.1..., '1')
    """

    __slots__ = ()
    _TITLE_FIELD = "verdict"
    _HEADLINE = (
        "verdict",
        "critical_fd_star",
        "critical_rate_mm_h",
        "fracture_stress",
        "fracture_stress_pa",
        "max_s_theta_qs",
        "max_s_theta_free",
        "solves",
        "message",
    )
    _OWN_GROUPS = ("critical",)


class AtRateResult(_SearchResult):
    """Max stress and crossover time at one drying rate: what :func:`sweep.at_rate` returns.

    Every field is an attribute and a key of this read-only ``Mapping``; ``to_dict()`` gives a
    plain dict of them.

    Attributes
    ----------
    fd_star, rate_m_s, rate_mm_h : float or None
        The evaporation limit, dimensionless and (given a dry radius) in m/s and mm/h.
    max_s_theta, max_s_theta_err : float or None
        The overall max azimuthal stress and its error estimate, with ``_pa``/``_kpa`` twins.
    t_crossover, t_crossover_err : float or None
        The crossover time (None when never evaporation-limited), with ``_s``/``_h`` twins.
    tau_s, stress_scale_pa : float or None
        The scales used.
    status, message, solves, wall_s
        How the scene ended, new solves, time spent.

    Examples
    --------
    >>> from sweep import Scene, at_rate
    >>> a = at_rate(Scene(mu0=0.0, mu=-5e3), 1e4)  # doctest: +SKIP
    >>> a.max_s_theta, a.units("max_s_theta_kpa")  # doctest: +SKIP
    (2.93..., 'kPa')
    """

    __slots__ = ()
    _TITLE_FIELD = "status"
    _HEADLINE = ("fd_star", "rate_mm_h", "max_s_theta", "max_s_theta_kpa", "t_crossover", "t_crossover_h", "status")
    _OWN_GROUPS = ("at_rate",)
