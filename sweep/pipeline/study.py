"""Declarative studies: a TOML file -> a validated grid of ``Scene`` objects.

Layout of a study file (every key is checked; unknown keys are errors)::

    [study]       title, kind ("fracture_map" | "max_stress_curve" | "grid"), description,
                  observables (list, default all), batch (scenes per task; default: sized
                  by the run from the scenes' estimated cost)
    [scene]       fixed physical parameters: mu0, mu, fd_star, beta, omega_ratio, alpha, chi, times
    [tolerance]   rtol, cells, method, grid, refine (true: also run cells*2, adds a `cells` axis)
    [axes]        NAME = [v1, v2, ...]                      explicit values
                  NAME = {start, stop, num, spacing}        spacing "linear" (default) or "log"
                  NAME = {start, stop, per_decade}          log-spaced on the lattice 10**(k/per_decade)
                  any table form may add  extra = [values]  (e.g. extra = [inf] for free drying;
                  the result flags it with a coordinate free_drying, see sweep.pipeline.result)
    [scales]      a_d [m], k0 [m^2], eta [Pa s], T [K], Omega_f [m^3], kB [J/K, optional], source;
                  each an SI number or a quantity with its unit ("0.76 mm", "8e-20 m^2", "295 K")
    [fracture]    stresses_pa = [...], source
    [cluster]     where to run on an HPC job queue (sweep.pipeline.cluster): system, cores, memory, walltime,
                  queue, account, jobs or minimum/maximum, ...; not part of the study's hash

Every grid point is checked before anything runs, so an invalid point is refused up front with a
message naming the study key, but the grid is not built as a list of ``Scene`` objects: a Scene
takes ~31 us to build and validate (31 s and ~0.5 GB for a million scenes).  Scene checks
each parameter alone except the few it checks together (``JOINT``: mu0, mu, omega_ratio, alpha,
chi: mu differs from mu0, chi is below the critical value of alpha, one equilibrium), so the
study validates each axis value alone and every combination of the JOINT axes only (usually a
few hundred points), and ``study.scenes`` is a lazy sequence (``Scenes``) that builds a scene
when asked, without checking it again.
"""

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path

import numpy as np

from sweep import meta
from sweep.scene import Scene, SceneError
from sweep.units import Scales, UnitsError, quantity

SCENE_FIELDS = tuple(f.name for f in fields(Scene))
PHYSICAL = ("mu0", "mu", "fd_star", "beta", "omega_ratio", "alpha", "chi", "times")
NUMERICAL = ("rtol", "cells", "method", "grid")
AXIS_PARAMS = tuple(p for p in SCENE_FIELDS if p != "times")
KINDS = ("fracture_map", "max_stress_curve", "grid")
SECTIONS = {
    "study": ("title", "kind", "description", "observables", "batch"),
    "scene": PHYSICAL,
    "tolerance": NUMERICAL + ("refine",),
    "axes": AXIS_PARAMS,
    "scales": ("a_d", "k0", "eta", "T", "Omega_f", "kB", "source"),
    "fracture": ("stresses_pa", "source"),
    "cluster": (),  # checked by sweep.pipeline.cluster.parse_cluster
}
AXIS_KEYS = ("start", "stop", "num", "per_decade", "spacing", "extra", "values")
SCALE_UNITS = {"a_d": "m", "k0": "m^2", "eta": "Pa s", "T": "K", "Omega_f": "m^3", "kB": "J/K"}
# Parameters Scene.__post_init__ checks together (mu vs mu0, chi vs alpha's critical chi, the equilibrium
# of (mu0 or mu, omega_ratio, alpha, chi), sweep.equilibrium); every other one is checked alone.
JOINT = ("mu0", "mu", "omega_ratio", "alpha", "chi")


class StudyError(ValueError):
    """Invalid study file; the message names the offending key."""


@dataclass
class Study:
    """A validated grid of scenes and what to record: what :func:`sweep.run_study` runs.

    Made by :func:`load_study` from a TOML file or by :meth:`Study.from_dict` from Python; never
    by hand.  ``fixed`` holds every Scene parameter that is not swept, ``axes`` the swept ones
    (the dimensions of the result, in order), ``scenes`` the flat, C-ordered lazy sequence of
    ``Scene`` objects; ``hash`` identifies the study (checkpoints and resumed runs).

    Attributes
    ----------
    title, kind, description : str
        From the ``[study]`` table (kind: fracture_map, max_stress_curve or grid).
    fixed : dict
        Every Scene parameter that is not swept -> its value.
    axes : dict
        Swept parameter -> tuple of values, in file order.
    observables : tuple of str
        The run_scene keys recorded.
    scenes : sequence of Scene
        Lazy, flat, C order over the axes.
    scales, fracture, cluster : dict or None
        The ``[scales]``, ``[fracture]`` and ``[cluster]`` tables.

    Examples
    --------
    >>> from sweep import load_study
    >>> study = load_study("studies/smoke.toml")  # doctest: +SKIP
    >>> study.shape, study.scenes[0]  # doctest: +SKIP
    """

    path: str
    text: str
    title: str
    kind: str
    description: str
    fixed: dict  # every Scene field not swept -> value
    axes: dict  # name -> tuple of values, in file order (dims of the result)
    observables: tuple
    batch: int | None  # scenes per task; None: sized by the run from the scenes' estimated cost
    scales: dict | None
    fracture: dict | None
    refine: bool
    scenes: Scenes = field(repr=False)  # flat, C order over the axes (a lazy sequence)
    cluster: dict | None = field(default=None, repr=False)  # [cluster], sweep.pipeline.cluster.parse_cluster

    @property
    def shape(self):
        return tuple(len(v) for v in self.axes.values())

    def normalised(self) -> dict:
        """Everything that defines the study, fully resolved (defaults filled in, axes expanded)."""
        return {
            "title": self.title,
            "kind": self.kind,
            "fixed": _plain(self.fixed),
            "axes": {k: _plain(list(v)) for k, v in self.axes.items()},
            "observables": list(self.observables),
            "scales": self.scales,
            "fracture": self.fracture,
            "refine": self.refine,
        }

    @property
    def hash(self) -> str:
        blob = json.dumps(self.normalised(), sort_keys=True, allow_nan=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    @classmethod
    def from_dict(cls, doc: dict | None = None, /, **sections) -> Study:
        """A study from a Python dict of the study file's tables, validated exactly as the file is.

        The dict is written out as TOML and read back by the same parser as a study file, so every
        key is checked with the same messages, and the result's ``study_toml`` attribute is a study
        file that reproduces it.

        Parameters
        ----------
        doc : dict, optional
            {section: {key: value}} with the sections of a study file: ``study`` (title, kind,
            description, observables, batch), ``scene``, ``tolerance``, ``axes``, ``scales``,
            ``fracture``, ``cluster``.  Axes as lists of values or tables
            (``{"start": 1e2, "stop": 1e6, "per_decade": 4}``).
        **sections
            The same sections as keyword arguments (merged over ``doc``).

        Returns
        -------
        Study
            What :func:`load_study` gives for that file, or the ``StudyError`` it raises.

        Examples
        --------
        >>> from sweep import Study, run_study
        >>> study = Study.from_dict(
        ...     study={"title": "two beta", "kind": "grid"},
        ...     scene={"mu0": 0.0, "mu": -5e3, "fd_star": 1e4},
        ...     tolerance={"rtol": 1e-2},
        ...     axes={"beta": [1.5, 1.85]},
        ... )
        >>> study.shape
        (2,)
        >>> ds = run_study(study, workers=0, progress=False)  # doctest: +SKIP
        """
        merged = dict(doc or {})
        merged.update(sections)
        if not all(isinstance(k, str) for k in merged):
            raise StudyError("a study's sections are named by strings: study, scene, tolerance, axes, ...")
        try:
            text = to_toml(merged)
        except TypeError as e:
            raise StudyError(str(e)) from None
        return parse_study(tomllib.loads(text), text=text, path="<dict>")


def _toml_value(v, where: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        if math.isnan(f):
            return "nan"
        if math.isinf(f):
            return "inf" if f > 0 else "-inf"
        return repr(f)
    if isinstance(v, str):
        return json.dumps(v)  # a TOML basic string: JSON's escapes are TOML's
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x, where) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x, f'{where}.{k}')}" for k, x in v.items()) + "}"
    raise TypeError(f"{where} = {v!r}: a study value is a number, string, bool, list or table")


def to_toml(doc: dict) -> str:
    """A study document ({section: {key: value}}) as the text of a study file."""
    out = []
    for sec, table in doc.items():
        if not isinstance(table, dict):
            raise TypeError(f"{sec!r} must be a table (a dict of keys), got {type(table).__name__}")
        out.append(f"[{sec}]")
        out += [f"{json.dumps(str(k))} = {_toml_value(v, f'{sec}.{k}')}" for k, v in table.items()]
        out.append("")
    return "\n".join(out)


def _plain(x):
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    return x


class Scenes:
    """The study's grid as a lazy sequence of Scene objects, flat in C order over the axes.

    ``scenes[i]`` builds the scene of flat index i from the axes and the fixed parameters without
    validating it again (parse_study validated the grid: see the module docstring); it equals
    ``Scene(**point)``.  Small and picklable: a task carries it to the worker with its indices."""

    def __init__(self, axes: dict, fixed: dict):
        self.names = tuple(axes)
        self.values = tuple(tuple(v) for v in axes.values())
        self.fixed = dict(fixed)
        self.shape = tuple(len(v) for v in self.values)
        self.n = int(np.prod(self.shape, dtype=np.int64)) if self.shape else 1

    def __len__(self):
        return self.n

    def point(self, i: int) -> dict:
        """The axis values of flat index i."""
        idx = np.unravel_index(int(i), self.shape)
        return {name: vals[k] for name, vals, k in zip(self.names, self.values, idx)}

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(self.n))]
        i = int(i)
        if i < 0:
            i += self.n
        if not 0 <= i < self.n:
            raise IndexError(f"scene {i} of {self.n}")
        return trusted_scene({**self.fixed, **self.point(i)})

    def __iter__(self):
        for i in range(self.n):
            yield self[i]

    def __eq__(self, other):
        return isinstance(other, Scenes) and (self.names, self.values, self.fixed) == (
            other.names,
            other.values,
            other.fixed,
        )

    def kinds(self) -> list:
        """The (method, grid) pairs of the grid: what the compiled kernels depend on (sweep.pipeline.execute.warm)."""

        def vals(name):
            return self.values[self.names.index(name)] if name in self.names else (self.fixed[name],)

        return sorted({(m, g) for m in vals("method") for g in vals("grid")})


def trusted_scene(kw: dict) -> Scene:
    """A Scene from values that were validated already (a study's grid): built without __post_init__,
    ~1.5 us instead of ~31 us.  tests/sweep/test_streaming.py checks it equals Scene(**kw) field for field."""
    s = object.__new__(Scene)
    for name in SCENE_FIELDS:
        object.__setattr__(s, name, kw[name])
    return s


def _unknown(where: str, keys, allowed):
    for k in keys:
        if k not in allowed:
            near = difflib.get_close_matches(k, allowed, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise StudyError(f"unknown key {where}{k!r}{hint}; allowed: {', '.join(allowed)}")


def _number(key, v, integer=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise StudyError(f"{key} must be a number, got {v!r}")
    if isinstance(v, float) and math.isnan(v):
        raise StudyError(f"{key} must be a number, got nan")
    if integer:
        if v != int(v) or math.isinf(v):
            raise StudyError(f"{key} must be a whole number, got {v!r}")
        return int(v)
    return float(v)


def expand_axis(name: str, spec) -> tuple:
    key = f"axes.{name}"
    if isinstance(spec, list):
        values = list(spec)
    elif isinstance(spec, dict):
        _unknown(key + ".", spec, AXIS_KEYS)
        extra = spec.get("extra", [])
        if not isinstance(extra, list):
            raise StudyError(f"{key}.extra must be a list, got {extra!r}")
        if "values" in spec:
            if set(spec) - {"values", "extra"}:
                raise StudyError(f"{key}: 'values' cannot be combined with {sorted(set(spec) - {'values', 'extra'})}")
            values = list(spec["values"]) if isinstance(spec["values"], list) else None
            if values is None:
                raise StudyError(f"{key}.values must be a list, got {spec['values']!r}")
        else:
            for k in ("start", "stop"):
                if k not in spec:
                    raise StudyError(f"{key} needs '{k}' (or give a list of values)")
            start = _number(f"{key}.start", spec["start"])
            stop = _number(f"{key}.stop", spec["stop"])
            if "per_decade" in spec:
                if "num" in spec or spec.get("spacing", "log") != "log":
                    raise StudyError(f"{key}: per_decade means log spacing; do not combine it with num or spacing")
                pd = _number(f"{key}.per_decade", spec["per_decade"], integer=True)
                if pd < 1:
                    raise StudyError(f"{key}.per_decade must be >= 1, got {pd}")
                if not (start > 0 and stop > 0 and math.isfinite(start) and math.isfinite(stop)):
                    raise StudyError(f"{key}: log spacing needs 0 < start, stop < inf, got {start!r}, {stop!r}")
                ks = []
                for k, v in (("start", start), ("stop", stop)):
                    x = math.log10(v) * pd
                    if abs(x - round(x)) > 1e-9:
                        raise StudyError(
                            f"{key}.{k} = {v!r} is not on the lattice 10**(k/{pd}); "
                            'use start/stop/num with spacing = "log" instead'
                        )
                    ks.append(round(x))
                if ks[1] < ks[0]:
                    raise StudyError(f"{key}: stop must be >= start")
                # Integer exponents k/pd give exact decades (10.0**3 == 1000.0).
                values = [10.0 ** (k // pd) if k % pd == 0 else 10.0 ** (k / pd) for k in range(ks[0], ks[1] + 1)]
            else:
                if "num" not in spec:
                    raise StudyError(f"{key} needs 'num' or 'per_decade'")
                num = _number(f"{key}.num", spec["num"], integer=True)
                if num < 1:
                    raise StudyError(f"{key}.num must be >= 1, got {num}")
                spacing = spec.get("spacing", "linear")
                if spacing == "linear":
                    values = list(np.linspace(start, stop, num))
                elif spacing == "log":
                    if not (start > 0 and stop > 0):
                        raise StudyError(f"{key}: log spacing needs start, stop > 0, got {start!r}, {stop!r}")
                    values = list(np.geomspace(start, stop, num))
                else:
                    raise StudyError(f'{key}.spacing must be "linear" or "log", got {spacing!r}')
                values = [float(v) for v in values]
        values = values + list(extra)
    else:
        raise StudyError(f"{key} must be a list of values or a table (start/stop/num...), got {spec!r}")
    if not values:
        raise StudyError(f"{key} is empty: an axis needs at least one value")
    out = []
    for i, v in enumerate(values):
        if name in ("method", "grid"):
            if not isinstance(v, str):
                raise StudyError(f"{key}[{i}] must be a string, got {v!r}")
            out.append(v)
        else:
            out.append(_number(f"{key}[{i}]", v, integer=(name == "cells")))
    if len(set(out)) != len(out):
        dup = sorted({v for v in out if out.count(v) > 1}, key=str)
        raise StudyError(f"{key} has repeated values {dup}: coordinates must be unique")
    if name not in ("method", "grid"):
        out.sort()
    return tuple(out)


def shipped_studies() -> dict:
    """{name: path} of the example studies shipped with the package, by file stem (``smoke``,
    ``fracture_map``, ...): the checkout's ``studies/*.toml``, which a wheel installs as the package
    data ``sweep/studies/`` (pyproject.toml's package-dir); a checkout (editable or not installed)
    reads its ``studies/``."""
    root = resources.files("sweep").joinpath("studies")  # a data directory, not imported
    if not root.is_dir():
        root = Path(__file__).resolve().parents[2] / "studies"
    files = [Path(str(f)) for f in root.iterdir() if f.name.endswith(".toml")] if root.is_dir() else []
    return {f.stem: f for f in sorted(files, key=lambda f: f.stem)}


def study_file(path_or_name) -> Path:
    """The study file meant by ``path_or_name``: a file that exists wins; else the shipped study of
    that name (``shipped_studies``); else StudyError saying what is allowed."""
    path = Path(path_or_name)
    if path.exists():
        return path
    shipped = shipped_studies()
    name = str(path_or_name)
    if name in shipped:
        return shipped[name]
    allowed = f"allowed: a study file, or a shipped study: {', '.join(shipped) or '(none found)'}"
    if path.suffix or len(path.parts) > 1:  # meant as a file
        raise StudyError(f"cannot read study file {name!r}: No such file or directory; {allowed}")
    raise StudyError(f"no such study file, nor a shipped study of that name; {allowed}")


def load_study(path) -> Study:
    """A study from its TOML file or a shipped study's name (``study_file``), every key checked.

    The layout of a study file: this module's docstring.

    Parameters
    ----------
    path : str or Path
        A study file, or the name of a shipped study (``gelsweep studies``).

    Returns
    -------
    Study

    Raises
    ------
    StudyError
        One line naming the offending key.

    Examples
    --------
    >>> from sweep import load_study
    >>> load_study("studies/smoke.toml").shape  # doctest: +SKIP
    """
    path = study_file(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise StudyError(f"cannot read study file {str(path)!r}: {e.strerror}") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise StudyError(f"{path}: not valid TOML: {e}") from None
    return parse_study(doc, text=text, path=str(path))


def parse_study(doc: dict, text: str = "", path: str = "<string>") -> Study:
    _unknown("", doc, tuple(SECTIONS))
    for sec, allowed in SECTIONS.items():
        if sec in doc:
            if not isinstance(doc[sec], dict):
                raise StudyError(f"{sec!r} must be a table [{sec}]")
            if sec != "cluster":
                _unknown(f"{sec}.", doc[sec], allowed)
    st = doc.get("study", {})
    if "title" not in st or not isinstance(st["title"], str):
        raise StudyError("study.title is required (a string)")
    kind = st.get("kind", "grid")
    if kind not in KINDS:
        raise StudyError(f"study.kind = {kind!r} is not one of {', '.join(KINDS)}")
    batch = None  # not given: the run sizes its tasks from the scenes' cost (sweep.pipeline.execute.size_tasks)
    if "batch" in st:
        batch = _number("study.batch", st["batch"], integer=True)
        if not 1 <= batch <= 1024:
            raise StudyError(f"study.batch = {batch} is outside the allowed range [1, 1024]")
    all_obs = tuple(meta.OBSERVABLES)
    obs = st.get("observables", [o for o in all_obs if o not in ("a_at", "a_at_err")])
    if not isinstance(obs, list) or not obs:
        raise StudyError("study.observables must be a non-empty list of names")
    for o in obs:
        if o not in all_obs:
            near = difflib.get_close_matches(str(o), all_obs, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            raise StudyError(f"study.observables: unknown observable {o!r}{hint}; known: {', '.join(all_obs)}")

    axes_doc = doc.get("axes", {})
    if not axes_doc:
        raise StudyError("[axes] is required and needs at least one axis")
    scene_doc = dict(doc.get("scene", {}))
    tol = dict(doc.get("tolerance", {}))
    refine = tol.pop("refine", False)
    if not isinstance(refine, bool):
        raise StudyError(f"tolerance.refine must be true or false, got {refine!r}")
    for sec, d in (("scene", scene_doc), ("tolerance", tol)):
        for k in d:
            if k in axes_doc:
                raise StudyError(f"{sec}.{k} is also an axis (axes.{k}): give it in one place only")
    axes = {name: expand_axis(name, spec) for name, spec in axes_doc.items()}

    defaults = Scene()
    fixed = {f: getattr(defaults, f) for f in SCENE_FIELDS if f not in axes}
    for sec, d in (("scene", scene_doc), ("tolerance", tol)):
        for k, v in d.items():
            if k == "times":
                if not isinstance(v, list):
                    raise StudyError(f"scene.times must be a list of numbers, got {v!r}")
                v = tuple(_number(f"scene.times[{i}]", t) for i, t in enumerate(v))
            elif k in ("method", "grid"):
                if not isinstance(v, str):
                    raise StudyError(f"{sec}.{k} must be a string, got {v!r}")
            else:
                v = _number(f"{sec}.{k}", v, integer=(k == "cells"))
            fixed[k] = v
    if refine:
        if "cells" in axes:
            raise StudyError("tolerance.refine needs a fixed tolerance.cells, but cells is an axis")
        if fixed.get("cells") is None:
            raise StudyError("tolerance.refine = true needs tolerance.cells (the pair runs cells and 2*cells)")
        axes["cells"] = (fixed["cells"], 2 * fixed["cells"])
        del fixed["cells"]
    for o in ("a_at", "a_at_err"):
        if o in obs and not fixed.get("times"):
            raise StudyError(f"study.observables lists {o} but scene.times is empty")

    # Fixed parameters alone, then each axis value alone (other axes at the Scene defaults),
    # then every grid point: each error names the study key it comes from.
    def lead(e):  # the parameter a SceneError message starts with, if any
        w = str(e).split(" ", 1)[0]
        return w if w in SCENE_FIELDS else None

    try:
        Scene(**fixed)
    except SceneError as e:
        if lead(e) not in axes:
            raise StudyError(f"[scene]/[tolerance]: {e}") from None
    for name, values in axes.items():
        for i, v in enumerate(values):
            try:
                Scene(**fixed, **{name: v})
            except SceneError as e:
                if lead(e) == name or lead(e) not in axes:
                    raise StudyError(f"axes.{name}[{i}] = {v!r}: {e}") from None
    # every combination of the axes Scene checks together; the other axes at their first value
    # (each of their values passed alone above)
    joint = [n for n in axes if n in JOINT]
    if len(joint) > 1:
        first = {n: v[0] for n, v in axes.items() if n not in JOINT}
        for point in itertools.product(*(axes[n] for n in joint)):
            kw = dict(zip(joint, point))
            try:
                Scene(**fixed, **first, **kw)
            except SceneError as e:
                where = ", ".join(f"{k}={v!r}" for k, v in kw.items())
                raise StudyError(f"grid point ({where}) of [axes]: {e}") from None
    scenes = Scenes(axes, fixed)
    cluster = None
    if "cluster" in doc:
        from sweep.pipeline.cluster import ClusterError, parse_cluster

        try:
            cluster = parse_cluster(doc["cluster"], where="cluster.")
        except ClusterError as e:
            raise StudyError(str(e)) from None

    scales = None
    if "scales" in doc:
        sd = dict(doc["scales"])
        src = sd.pop("source", "")
        scales = {}
        for k in ("a_d", "k0", "eta", "T", "Omega_f"):
            if k not in sd:
                raise StudyError(f"scales.{k} is required when [scales] is given ({SCALE_UNITS[k]})")
        for k, v in sd.items():
            if isinstance(v, str) and k in Scales.UNITS:  # a quantity with its unit, e.g. "0.76 mm"
                try:
                    v = quantity(v, Scales.UNITS[k], f"scales.{k}")
                except UnitsError as e:
                    raise StudyError(str(e)) from None
            v = _number(f"scales.{k}", v)
            if not (v > 0 and math.isfinite(v)):
                raise StudyError(f"scales.{k} = {v!r} must be finite and > 0 ({SCALE_UNITS[k]})")
            scales[k] = v
        scales.setdefault("kB", meta.BOLTZMANN)
        scales["source"] = str(src)
    fracture = None
    if "fracture" in doc:
        fd = doc["fracture"]
        s = fd.get("stresses_pa")
        if not isinstance(s, list) or not s:
            raise StudyError("fracture.stresses_pa must be a non-empty list of stresses in Pa")
        try:  # Pa, or quantities with their unit ("100 kPa")
            vals = [
                _number(
                    f"fracture.stresses_pa[{i}]",
                    quantity(v, "stress", f"fracture.stresses_pa[{i}]") if isinstance(v, str) else v,
                )
                for i, v in enumerate(s)
            ]
        except UnitsError as e:
            raise StudyError(str(e)) from None
        if any(not (v > 0 and math.isfinite(v)) for v in vals):
            raise StudyError(f"fracture.stresses_pa must be finite and > 0, got {vals}")
        if scales is None:
            raise StudyError("[fracture] stresses are in Pa: the study needs [scales] too")
        fracture = {"stresses_pa": sorted(vals), "source": str(fd.get("source", ""))}
    if kind == "fracture_map" and not {"fd_star", "beta"} <= set(axes):
        raise StudyError('study.kind = "fracture_map" needs axes fd_star and beta')
    if kind == "max_stress_curve" and "fd_star" not in axes:
        raise StudyError('study.kind = "max_stress_curve" needs an fd_star axis')
    return Study(
        path=path,
        text=text,
        title=st["title"],
        kind=kind,
        description=str(st.get("description", "")),
        fixed=fixed,
        axes=axes,
        observables=tuple(obs),
        batch=batch,
        scales=scales,
        fracture=fracture,
        refine=refine,
        scenes=scenes,
        cluster=cluster,
    )
