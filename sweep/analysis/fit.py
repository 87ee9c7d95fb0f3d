"""Fit the model to measured beads: material parameters with standard errors from a(t) data (issue #13).

Data (``read_curve``): one experiment per CSV file, a header naming each column and its unit,
``time [min], radius [mm]`` (any pint unit of the right dimension: s, min, h; m, mm, um), or
``diameter [mm]`` instead of the radius (halved on reading; plots and residuals stay in diameters),
and optionally ``sigma [mm]``, the per-point standard uncertainty of the measured column.  Blank lines
and lines starting with ``#`` are skipped.  Every problem is one line naming the file, the line and
the column (``CurveError``).

Conditions of each experiment: initial and ambient relative humidity (``rh0``, ``rh``; or the
dimensionless ``mu0``, ``mu``; mu* = ln(RH)/omega_ratio, so an RH condition moves with omega_ratio),
the kind (swelling or drying: from the conditions, else from the trend of the data; the two must
agree) and any per-bead fixed parameter.  Defaults by kind: swelling from RH 60 % into water (the
paper's assumption for its beads, Sec. III.A); drying from water (RH 100 %), the room's RH has no
default.  A small TOML file beside the data (``DATA.toml`` for ``DATA.csv``) may hold them for that
bead: ``kind``, ``rh0``, ``rh``, ``mu0``, ``mu`` and fixed parameter values (``a_d = "0.81 mm"``); they
override the values given for all files.

Parameters (``PARAMS``): omega_ratio, k0, chi, alpha, beta, fd_star (dimensionless evaporation limit)
or drying_rate (the same limit in m/s: F_d* = rate tau / a_d), a_d (dry radius), t_offset (the time
on the data's clock at which the ambient changed: model time = (t - t_offset)/tau).  ``free``:
names, shared by all files (one k0 for all beads), or ``NAME@each`` for one value per file
(``"omega_ratio@each,k0"``, the paper's procedure).  ``fixed``: values, SI numbers or strings with
units (``"0.80 mm"``).  Neither free nor fixed: the default (the paper's material; fd_star = inf,
free drying; t_offset = 0; a_d has none).

Method: ``scipy.optimize.least_squares`` (trust-region reflective, bounded, x_scale="jac") in
ln(parameter) (chi and t_offset linear: chi may be <= 0, t_offset of either sign).  Residuals are
model minus data radius at the data times, from ``run_scene``'s ``times`` (the integrator's dense
output; no interpolation of stored steps), divided by sigma when given.  Scenes run on one fixed grid
per file during the fit so that the residuals are smooth in the parameters (a grid ladder could
switch levels inside a finite difference: a jump of the size of the grid error).

Scene tolerance ``a_rtol`` (finer than the data noise): a model error d common to all n points moves
a fitted parameter by about d sqrt(n)/noise of its standard errors, so a_rtol = noise/(10 sqrt(n))
(clipped to [1e-5, 1e-3]) keeps that bias near 0.1 standard error; noise = the median sigma/radius,
or without sigma estimated from the data (each point against the line through its neighbours,
median absolute deviation).  The grid: 24, 48, 96, ... cells until the a(t) of N and N/2 cells at
the data times differ by less than 3 a_rtol (relative; second order: the error of N is about a third
of the difference); time integration rtol = a_rtol/4.  The grid is checked again at the best fit
and the fit continues on a doubled grid when it no longer meets a_rtol.

Jacobian: forward differences with the step diff_step = sqrt(time rtol) in ln p (relative), in
units of the data's time span for t_offset (the step that balances integration noise tol/h against
truncation h; measured on swelling at 192 cells: the forward difference in ln omega_ratio is within
1.3e-3 of a central one at h = 3e-3 and shows no integration noise down to h = 3e-5).  Columns that
change only the time scale or the size (k0, t_offset, a_d in swelling) need no new solve: their
times are asked from the same scene (the step sequence does not depend on the requested times).
Columns are solved one after another: a process pool costs more than it saves here (measured on
this 2-core machine: 3.3 s to start two workers that load numba's cache; then 8 solves of a 192-cell
swelling scene took 0.19 s on two workers and 0.10 s in one process).

Result (``FitResult``, ``as_dict`` = the CLI's ``--json``): values and standard errors in SI, from
the Jacobian at the optimum, cov = (J^T J)^-1 s^2 with the residual variance s^2 = sum r^2/(n - p),
or, when every file gives sigma, cov = (J^T J)^-1 with chi^2 and no rescaling; the correlation
matrix as {name: {name: r}}; residual RMS (SI in ``rms``; per file also in the data's unit);
number of scene solves; wall time; warnings in words (|r| > 0.99, a rank-deficient Jacobian, a
parameter at a bound or not determined by the data, chi^2 inconsistent with the given sigma, grid
error at the optimum above a_rtol).  Status: "ok", "not_converged" (the solve budget ran out) or
"failed" (a scene failed at the start or no valid step was found: ``message`` says which).  The solve
budget ``max_solves`` counts every solve (starting values, grid choice, the fit); the curves at
the best fit take one more per file.
"""

from __future__ import annotations

import csv
import math
import re
import time
import tomllib
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from sweep.scene import Scene, SceneError, chi_critical
from sweep.scene import run_scene as _run_scene
from sweep.units import Scales, UnitsError, mu_from_rh, parse_quantity, quantity, relative_humidity

MIN_POINTS = 5  # per file: fewer cannot show a time course
A_RTOL_RANGE = (1e-5, 1e-3)  # scene tolerance on a(t): 1e-5 needs ~400 cells in swelling (measured)
TIME_TOL_FACTOR = 0.25  # time-integration rtol = a_rtol / 4 (its error then adds little to the grid's)
FIRST_CELLS = 24
MAX_CELLS = 1600
CORR_WARN = 0.99
MAX_GRID_ROUNDS = 3  # grid doublings at the optimum before giving up (with a warning)
MEMO_SIZE = 256  # solved scenes kept (a(t) at the times asked so far)
START_CELLS = 48  # grid of the starting-value solves (coarse: only a start)
MAX_SOLVES = 400  # default budget (a two-parameter fit of one curve takes 15-25)
PENALTY = 1e3  # residual of a trial point whose scene is invalid or fails (step rejected)


class FitInputError(ValueError):
    """Bad fit input (parameters, conditions, values): one line naming what is wrong and what is allowed."""


class CurveError(FitInputError):
    """Bad data file: one line naming the file, the line and the column."""


class FitError(RuntimeError):
    """The fit ran but could not go on (a scene failed where no other step was possible)."""


# --------------------------------------------------------------------------------------------------
# parameters


@dataclass(frozen=True)
class Param:
    name: str
    unit: str  # SI unit, as in the JSON "unit" fields ("1" = dimensionless)
    kind: str | None  # units.DIMENSIONS kind of a lab value; None = a plain number
    log: bool  # fitted in ln(value)
    default: float | None
    bounds: tuple  # default bounds of a free parameter (SI); None = from the data or the material
    words: str


PARAMS = {
    "omega_ratio": Param("omega_ratio", "1", None, True, 1.28e-4, (1e-6, 1e-2), "Omega_f/Omega_p"),
    "k0": Param("k0", "m^2", "area", True, 8.0e-20, (1e-26, 1e-12), "permeability scale"),
    "chi": Param("chi", "1", None, False, 0.4, (-10.0, None), "Flory-Huggins parameter"),
    "alpha": Param("alpha", "1", None, True, 250.0, (1.0, 1e6), "Flory-Huggins alpha"),
    "beta": Param("beta", "1", None, True, 1.5, (0.05, 4.0), "permeability exponent"),
    "fd_star": Param("fd_star", "1", None, True, math.inf, (1e-3, 1e9), "evaporation limit F_d* (dimensionless)"),
    "drying_rate": Param("drying_rate", "m/s", "speed", True, None, (1e-15, 1e-2), "evaporation limit (length/time)"),
    "a_d": Param("a_d", "m", "length", True, None, (1e-7, 1.0), "dry radius"),
    "t_offset": Param("t_offset", "s", "time", False, 0.0, None, "time of the ambient change on the data's clock"),
}
CONDITIONS = ("kind", "rh0", "rh", "mu0", "mu")
KINDS = ("swelling", "drying")
ALLOWED_WORDS = ", ".join(PARAMS) + " (NAME@each: one value per file)"
# what the value options of the CLI and the spec files look like, for messages
EXAMPLES = {
    "omega_ratio": "1.1e-4",
    "k0": "8e-20 m^2",
    "chi": "0.4",
    "alpha": "250",
    "beta": "1.5",
    "fd_star": "45 or inf",
    "drying_rate": "0.28 mm/h",
    "a_d": "0.80 mm",
    "t_offset": "-2 min",
}


def parse_value(name: str, value, option: str) -> float:
    """A parameter value -> float in SI.  Strings of dimensional parameters must carry a unit; numbers
    are SI (the rule of sweep.units); t_offset may be <= 0, chi any number, fd_star 'inf'."""
    if name not in PARAMS:
        raise FitInputError(f"{option}: {name!r} is not a parameter; allowed: {', '.join(PARAMS)}")
    p = PARAMS[name]
    if isinstance(value, bool):
        raise FitInputError(f"{option}: {value!r} is not a value; give e.g. {name}={EXAMPLES[name]}")
    if p.kind is None:
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise FitInputError(
                f"{option}: {value!r} is not a number; {name} is dimensionless, e.g. {name}={EXAMPLES[name]}"
            ) from None
        if math.isnan(v) or (math.isinf(v) and not (name == "fd_star" and v > 0)):
            raise FitInputError(
                f"{option}: {value!r} is not allowed; give a finite number, e.g. {name}={EXAMPLES[name]}"
            )
        if p.log and not v > 0:
            raise FitInputError(f"{option}: {name} = {v!r} must be > 0, e.g. {name}={EXAMPLES[name]}")
        return v
    try:
        if name == "t_offset":
            return _signed_time(value, option)
        return quantity(value, p.kind, option)
    except UnitsError as e:
        raise FitInputError(str(e)) from None


def _signed_time(value, option: str) -> float:
    """A time of either sign (t_offset) -> s: the rules of units.quantity, without 'must be > 0'."""
    if isinstance(value, (int, float)):
        v = float(value)
    else:
        q = parse_quantity(value, "time", option) if isinstance(value, str) else value
        try:
            v = float(q.m_as("s"))
        except Exception:  # noqa: BLE001  (pint DimensionalityError, or not a Quantity)
            raise UnitsError(
                f"{option}: {str(value)!r} is not a time; give a time with its unit, e.g. '-2 min'"
            ) from None
    if not math.isfinite(v):
        raise UnitsError(f"{option}: {str(value)!r} must be finite; give a time with its unit, e.g. '-2 min'")
    return v


def parse_free(free) -> list:
    """'omega_ratio@each,k0' (or a list of such names) -> [(name, per_file)], in order."""
    items = [s.strip() for s in free.split(",")] if isinstance(free, str) else [str(s).strip() for s in free]
    out, seen = [], set()
    for it in items:
        if not it:
            continue
        name, _, suffix = it.partition("@")
        if name not in PARAMS:
            raise FitInputError(f"--free: {name!r} is not a parameter; allowed: {ALLOWED_WORDS}")
        if suffix not in ("", "each"):
            raise FitInputError(
                f"--free: {it!r}: the only suffix is @each (one value per file); allowed: {ALLOWED_WORDS}"
            )
        if name in seen:
            raise FitInputError(f"--free: {name} is given twice; name each parameter once")
        seen.add(name)
        out.append((name, suffix == "each"))
    if not out:
        raise FitInputError(f"--free: no parameter named; allowed: {ALLOWED_WORDS}")
    return out


# --------------------------------------------------------------------------------------------------
# data

COLUMN_NAMES = {
    "time": "time",
    "t": "time",
    "radius": "radius",
    "r": "radius",
    "a": "radius",
    "diameter": "diameter",
    "d": "diameter",
    "sigma": "sigma",
}
COLUMN_KIND = {"time": "time", "radius": "length", "diameter": "length", "sigma": "length"}
_HEADER_CELL = re.compile(r"\s*([A-Za-z_]+)\s*(?:\[\s*([^\]]*?)\s*\])?\s*\Z")
HEADER_WANT = (
    "a header naming each column with its unit in brackets, e.g. 'time [min], radius [mm]' "
    "(time: s, min, h; radius or diameter: m, mm, um; optional sigma [mm])"
)


@dataclass(frozen=True)
class Curve:
    """One measured a(t): times [s], radii [m], optional sigma [m] (of the radius), as read."""

    path: str
    t: np.ndarray
    a: np.ndarray
    sigma: np.ndarray | None = None
    time_unit: str = "s"
    length_unit: str = "m"
    measured: str = "radius"  # or "diameter": shown (plots, data-unit RMS) as measured
    lines: tuple = ()  # line number of each point in the file

    @property
    def n(self) -> int:
        return int(self.t.size)

    @property
    def trend(self) -> str:
        """'swelling' when the radius grows from the first to the last points, else 'drying'."""
        k = min(3, self.n)
        return "swelling" if np.median(self.a[-k:]) > np.median(self.a[:k]) else "drying"

    @property
    def time_factor(self) -> float:
        """seconds per data time unit."""
        return _unit_factor(self.time_unit, "s")

    @property
    def length_factor(self) -> float:
        """metres of radius per data length unit of the measured quantity (diameter: half)."""
        return _unit_factor(self.length_unit, "m") * (0.5 if self.measured == "diameter" else 1.0)


def _unit_factor(unit: str, si: str) -> float:
    from sweep.units import Q_

    return float(Q_(1.0, unit).m_as(si))


def read_curve(path) -> Curve:
    """A CSV file -> Curve.  Raises CurveError: one line naming the file, line and column."""
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise CurveError(f"{where}: no such file" if not path.exists() else f"{where}: not a file")
    raw = path.read_bytes()
    if b"\0" in raw[:4096]:
        raise CurveError(f"{where} line 1: not a CSV text file (binary content); {HEADER_WANT}")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise CurveError(f"{where} line {line}: not a CSV text file (not UTF-8); {HEADER_WANT}") from None
    rows = []
    try:
        for rec in csv.reader(text.splitlines(), skipinitialspace=True):
            rows.append(rec)
    except csv.Error as e:
        raise CurveError(f"{where} line {len(rows) + 1}: not CSV ({e}); {HEADER_WANT}") from None
    numbered = [
        (i + 1, r) for i, r in enumerate(rows) if any(c.strip() for c in r) and not r[0].lstrip().startswith("#")
    ]
    if not numbered:
        raise CurveError(f"{where}: no header and no data; {HEADER_WANT}")
    hline, header = numbered[0]
    cols = _read_header(where, hline, header)
    idx = {role: j for j, (role, _, _) in enumerate(cols)}
    data = {role: [] for role in idx}
    lines = []
    for ln, r in numbered[1:]:
        if len(r) != len(cols):
            raise CurveError(
                f"{where} line {ln}: {len(r)} cell{'s' if len(r) != 1 else ''}, the header (line "
                f"{hline}) names {len(cols)} columns; give one value per column, separated by commas"
            )
        for role, j in idx.items():
            cell = r[j].strip()
            name = f"column {j + 1} ({cols[j][1]})"
            try:
                v = float(cell)
            except ValueError:
                shown = "an empty cell" if not cell else f"{cell[:30]!r}"
                raise CurveError(
                    f"{where} line {ln}, {name}: {shown} is not a number; give a finite number in {cols[j][2]}"
                ) from None
            if not math.isfinite(v):
                raise CurveError(
                    f"{where} line {ln}, {name}: {cell!r} is not a finite number; give a finite number in {cols[j][2]}"
                )
            if role != "time" and not v > 0:
                what = "a sigma" if role == "sigma" else f"a {role}"
                raise CurveError(f"{where} line {ln}, {name}: {cell} {cols[j][2]} is not > 0; {what} must be positive")
            data[role].append(v)
        lines.append(ln)
    n = len(lines)
    if n < MIN_POINTS:
        last = lines[-1] if lines else hline
        raise CurveError(
            f"{where} line {last}: {n} data row{'s' if n != 1 else ''}; a curve needs at least "
            f"{MIN_POINTS} (time, radius) points"
        )
    tcol = idx["time"]
    t = np.array(data["time"])
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        k = int(bad[0]) + 1
        raise CurveError(
            f"{where} line {lines[k]}, column {tcol + 1} ({cols[tcol][1]}): {t[k]:g} {cols[tcol][2]} "
            f"is not after {t[k - 1]:g} {cols[tcol][2]} (line {lines[k - 1]}); times must increase "
            "strictly"
        )
    measured = "diameter" if "diameter" in idx else "radius"
    lcol = idx[measured]
    length_unit = cols[lcol][2]
    f_len = _unit_factor(length_unit, "m") * (0.5 if measured == "diameter" else 1.0)
    time_unit = cols[tcol][2]
    a = np.array(data[measured]) * f_len
    sigma = None
    if "sigma" in idx:
        scol = idx["sigma"]
        sigma = np.array(data["sigma"]) * _unit_factor(cols[scol][2], "m") * (0.5 if measured == "diameter" else 1.0)
    return Curve(
        path=where,
        t=t * _unit_factor(time_unit, "s"),
        a=a,
        sigma=sigma,
        time_unit=time_unit,
        length_unit=length_unit,
        measured=measured,
        lines=tuple(lines),
    )


def _read_header(where, ln, header):
    """[(role, shown name, unit)] of the header cells; one-line errors naming the column."""
    from sweep.units import DIM_OF, UREG, kind_words

    if len(header) < 2:
        cell = header[0].strip()[:40] if header else ""
        hint = " (semicolons? use commas)" if ";" in cell or "\t" in cell else ""
        raise CurveError(f"{where} line {ln}: the header {cell!r} names one column{hint}; {HEADER_WANT}")
    cols, seen = [], {}
    for j, cell in enumerate(header):
        shown = cell.strip()
        m = _HEADER_CELL.match(cell)
        name = f"column {j + 1} ({shown[:30]!r})"
        if m is None:
            raise CurveError(f"{where} line {ln}, {name}: not 'name [unit]'; {HEADER_WANT}")
        word, unit = m.group(1).lower(), m.group(2)
        if word not in COLUMN_NAMES:
            raise CurveError(
                f"{where} line {ln}, {name}: unknown column {m.group(1)!r}; allowed: time, radius, "
                f"diameter, sigma (each with its unit, e.g. 'radius [mm]')"
            )
        role = COLUMN_NAMES[word]
        if role in seen or (role in ("radius", "diameter") and ({"radius", "diameter"} & set(seen))):
            raise CurveError(
                f"{where} line {ln}, {name}: a second {role} column (column {seen.get(role, '?')}); "
                "give one time, one radius or diameter and at most one sigma column"
            )
        kind = COLUMN_KIND[role]
        example = "min" if kind == "time" else "mm"
        if unit is None or not unit:
            raise CurveError(
                f"{where} line {ln}, {name}: no unit; name each column with its unit in brackets, e.g. "
                f"'{m.group(1)} [{example}]' ({'s, min, h' if kind == 'time' else 'm, mm, um'})"
            )
        try:
            u = UREG.parse_units(unit)
        except Exception:  # noqa: BLE001  (pint: UndefinedUnitError, DefinitionSyntaxError, ...: one line)
            raise CurveError(
                f"{where} line {ln}, {name}: {unit!r} is not a unit pint knows; give "
                f"{'s, min or h' if kind == 'time' else 'm, mm or um'}, "
                f"e.g. '{m.group(1)} [{example}]'"
            ) from None
        if u.dimensionality != DIM_OF[kind]:
            raise CurveError(
                f"{where} line {ln}, {name}: {unit!r} is {kind_words(u.dimensionality)}, not "
                f"{'a time' if kind == 'time' else 'a length'}; give "
                f"{'s, min or h' if kind == 'time' else 'm, mm or um'}, e.g. '{m.group(1)} [{example}]'"
            )
        seen[role] = j + 1
        cols.append((role, shown, unit))
    missing = [r for r in ("time",) if r not in seen] + ([] if {"radius", "diameter"} & set(seen) else ["radius"])
    if missing:
        raise CurveError(f"{where} line {ln}: no {' and no '.join(missing)} column; {HEADER_WANT}")
    return cols


def read_spec(path) -> dict:
    """The TOML fit spec beside a data file (DATA.toml for DATA.csv), or {} when there is none:
    kind, rh0, rh, mu0, mu and fixed parameter values for that bead."""
    path = Path(path)
    if not path.is_file():
        return {}
    try:
        spec = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise FitInputError(
            f"{path}: not a TOML fit spec ({e}); allowed keys: {', '.join(CONDITIONS + tuple(PARAMS))}"
        ) from None
    for k, v in spec.items():
        if k not in CONDITIONS and k not in PARAMS:
            raise FitInputError(f"{path}: unknown key {k!r}; allowed: {', '.join(CONDITIONS + tuple(PARAMS))}")
        if isinstance(v, dict):
            raise FitInputError(f'{path}: {k} is a table; give a value, e.g. rh0 = "60 %" or a_d = "0.80 mm"')
    return spec


def spec_path(data_path) -> Path:
    return Path(data_path).with_suffix(".toml")


# --------------------------------------------------------------------------------------------------
# experiments and the fit problem


@dataclass
class Experiment:
    """A curve with its conditions (None: taken from ``fit(conditions=...)`` or the kind's default)
    and per-bead fixed parameter values (SI numbers or strings with units)."""

    curve: Curve
    kind: str | None = None
    rh0: object = None
    rh: object = None
    mu0: float | None = None
    mu: float | None = None
    fixed: dict = field(default_factory=dict)
    label: str | None = None
    spec: str | None = None  # the spec file it came with, if any


def load_experiment(path) -> Experiment:
    """read_curve(path) with the spec file beside it (if any)."""
    curve = read_curve(path)
    sp = spec_path(path)
    spec = read_spec(sp)
    cond = {k: spec[k] for k in CONDITIONS if k in spec}
    fixed = {k: v for k, v in spec.items() if k in PARAMS}
    return Experiment(curve, fixed=fixed, spec=str(sp) if spec else None, **cond)


@dataclass
class _Exp:
    """An experiment resolved for the fit: conditions as ('rh', x) or ('mu', x), fixed values SI."""

    curve: Curve
    label: str
    kind: str
    cond0: tuple
    cond: tuple
    fixed: dict
    cells: int = FIRST_CELLS
    source: Experiment | None = None


def _condition(value, rhname, muname, option):
    if value[0] == "rh":
        try:
            return ("rh", relative_humidity(value[1], option))
        except UnitsError as e:
            raise FitInputError(str(e)) from None
    v = value[1]
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise FitInputError(
            f"{option}: {value[1]!r} is not a number; {muname} is the dimensionless chemical "
            f"potential (<= 0), or give {rhname} as a relative humidity"
        ) from None
    if not (math.isfinite(v) and v <= 0.0):
        raise FitInputError(f"{option}: {muname} = {v!r} must be finite and <= 0 (no wetter than pure water)")
    return ("mu", v)


def _mu_of(cond, w):
    return mu_from_rh(cond[1], w) if cond[0] == "rh" else cond[1]


def _cond_words(c, which):
    return f"RH{which} {c[1] * 100:g} %" if c[0] == "rh" else f"mu{which} {c[1]:g}"


def _resolve_experiments(experiments, conditions):
    """Experiments (or paths, Curves) -> _Exp with conditions, kind and label; FitInputError."""
    out, labels = [], set()
    conditions = dict(conditions or {})
    for k in conditions:
        if k not in CONDITIONS:
            raise FitInputError(f"conditions: unknown key {k!r}; allowed: {', '.join(CONDITIONS)}")
    for i, e in enumerate(experiments):
        if isinstance(e, (str, Path)):
            e = load_experiment(e)
        elif isinstance(e, Curve):
            e = Experiment(e)
        where = e.spec or e.curve.path
        opt = (lambda k: f"{e.spec}: {k}") if e.spec else (lambda k: "--" + k.replace("_", "-"))  # noqa: B023 (called within this iteration)
        own = {k: getattr(e, k) for k in CONDITIONS if getattr(e, k) is not None}
        for a, b in (("rh0", "mu0"), ("rh", "mu")):
            if a in own and b in own:
                raise FitInputError(f"{where}: {a} and {b} exclude each other; give one of them")
        merged = dict(conditions)
        for a, b in (("rh0", "mu0"), ("rh", "mu")):  # a bead's own condition replaces the global one
            if a in own or b in own:
                merged.pop(a, None)
                merged.pop(b, None)
        merged.update(own)
        for a, b in (("rh0", "mu0"), ("rh", "mu")):
            if a in merged and b in merged:
                raise FitInputError(f"--{a} and --{b} exclude each other; give one of them")
        kind = merged.get("kind")
        if kind is not None and kind not in KINDS:
            raise FitInputError(f"{opt('kind') if 'kind' in own else '--kind'}: {kind!r}; allowed: swelling, drying")
        trend = e.curve.trend
        if kind is not None and kind != trend:
            raise FitInputError(
                f"{e.curve.path}: kind {kind} ({opt('kind') if 'kind' in own else '--kind'}), but "
                f"the radius {'grows' if trend == 'swelling' else 'shrinks'} from the first to the "
                "last points"
            )
        c0 = ("rh", merged["rh0"]) if "rh0" in merged else ("mu", merged["mu0"]) if "mu0" in merged else None
        c1 = ("rh", merged["rh"]) if "rh" in merged else ("mu", merged["mu"]) if "mu" in merged else None
        k_ = kind or trend
        if c0 is None:
            c0 = ("rh", 0.6) if k_ == "swelling" else ("rh", 1.0)
        if c1 is None:
            if k_ == "drying":
                raise FitInputError(
                    f"{e.curve.path}: a drying curve needs the room's humidity: give --rh (e.g. "
                    "--rh 40%) or --mu, or rh in the spec file beside the data"
                )
            c1 = ("rh", 1.0)
        c0 = _condition(c0, "rh0", "mu0", opt("rh0" if c0[0] == "rh" else "mu0"))
        c1 = _condition(c1, "rh", "mu", opt("rh" if c1[0] == "rh" else "mu"))
        # the direction of the change: an RH comparison holds for every omega_ratio; a mu with an RH
        # is compared at the default omega_ratio
        w = PARAMS["omega_ratio"].default
        m0, m1 = _mu_of(c0, w), _mu_of(c1, w)
        if m0 == m1:
            raise FitInputError(
                f"{where}: the initial and the ambient conditions are equal ({_cond_words(c0, '0')}, "
                f"{_cond_words(c1, '')}): nothing would happen; give different rh0 and rh"
            )
        cond_kind = "swelling" if m1 > m0 else "drying"
        if cond_kind != trend:  # (a given kind already agrees with the trend)
            raise FitInputError(
                f"{e.curve.path}: the radius {'grows' if trend == 'swelling' else 'shrinks'} from the "
                f"first to the last points, but the conditions ({_cond_words(c0, '0')} -> "
                f"{_cond_words(c1, '')}) give {cond_kind}; check --rh0/--rh (or the file)"
            )
        fx = {}
        for k, v in (e.fixed or {}).items():
            fx[k] = parse_value(k, v, opt(k) if e.spec else f"fixed {k}")
        base = e.label or Path(e.curve.path).stem or f"curve{i + 1}"
        label, k = base, 1
        while label in labels:  # two files of one name in different folders: b, b_2
            k += 1
            label = f"{base}_{k}"
        labels.add(label)
        out.append(_Exp(e.curve, label, cond_kind, c0, c1, fx, source=e))
    return out


class _Problem:
    """The fit as residuals of x (the free slots in their fitting coordinates)."""

    def __init__(self, exps, free, fixed, scales, a_rtol, cells):
        self.exps = exps
        self.free = free
        self.fixed = fixed
        self.scales = scales
        self.slots = []  # (name, experiment index or None)
        for name, each in free:
            if each and len(exps) > 1:
                self.slots += [(name, i) for i in range(len(exps))]
            else:
                self.slots.append((name, None))
        self.names = [n if i is None else f"{n}@{exps[i].label}" for n, i in self.slots]
        self.a_rtol = a_rtol
        self.time_rtol = a_rtol * TIME_TOL_FACTOR
        self.diff_step = math.sqrt(self.time_rtol)
        self.cells_given = cells
        self.memo = OrderedDict()
        self.solves = 0
        self.failures = []
        self.weighted = all(e.curve.sigma is not None for e in exps)
        self.scale = float(np.median(np.concatenate([e.curve.a for e in exps])))
        t_all = np.concatenate([e.curve.t for e in exps])
        self.t_span = float(t_all.max() - t_all.min())
        self.rate_name = next(
            (
                n
                for n in ("drying_rate", "fd_star")
                if n in fixed or any(n in e.fixed for e in exps) or any(n == f for f, _ in free)
            ),
            None,
        )

    # -- values ------------------------------------------------------------------------------------
    def to_value(self, k, xk):
        return math.exp(xk) if PARAMS[self.slots[k][0]].log else float(xk)

    def to_x(self, k, v):
        return math.log(v) if PARAMS[self.slots[k][0]].log else v

    def values(self, x, i):
        """All parameter values (SI) of experiment i at x."""
        v = {n: p.default for n, p in PARAMS.items()}
        v.update(self.fixed)
        v.update(self.exps[i].fixed)
        for k, (n, j) in enumerate(self.slots):
            if j is None or j == i:
                v[n] = self.to_value(k, x[k])
        return v

    def scene_and_times(self, x, i):
        """(Scene without times, dimensionless data times, a_d) of experiment i at x."""
        e = self.exps[i]
        v = self.values(x, i)
        w = v["omega_ratio"]
        sc = replace(self.scales, a_d=v["a_d"], k0=v["k0"])
        tau = sc.tau(w)
        if self.rate_name == "drying_rate" and v["drying_rate"] is not None:
            fd = v["drying_rate"] / sc.rate_scale(w)
        else:
            fd = v["fd_star"]
        if e.kind == "swelling":
            fd = math.inf  # the limit caps outflow only: a swelling scene is the same for every F_d*
        scene = Scene(
            mu0=_mu_of(e.cond0, w),
            mu=_mu_of(e.cond, w),
            fd_star=fd,
            beta=v["beta"],
            omega_ratio=w,
            alpha=v["alpha"],
            chi=v["chi"],
            rtol=self.time_rtol,
            cells=e.cells,
            method="rosenbrock",
        )
        tt = np.maximum((e.curve.t - v["t_offset"]) / tau, 0.0)  # before the change: the initial radius
        return scene, tt, v["a_d"]

    # -- solves ------------------------------------------------------------------------------------
    def _solve(self, scene, times):
        times = np.unique(np.asarray(times, dtype=float))
        self.solves += 1
        r = _run_scene(scene.replace(times=tuple(float(t) for t in times)))
        if r["status_code"] != 0 or any(a is None for a in r["a_at"]):
            raise FitError(
                f"the scene failed ({r['status']}: {r['message']}) at omega_ratio = "
                f"{scene.omega_ratio:.6g}, mu0 = {scene.mu0:.6g}, mu = {scene.mu:.6g}, fd_star = "
                f"{scene.fd_star:.6g}, chi = {scene.chi:.6g}, alpha = {scene.alpha:.6g}, beta = "
                f"{scene.beta:.6g}, {scene.cells} cells"
            )
        return times, np.array(r["a_at"], dtype=float), r

    def evaluate(self, xs):
        """Model radii [m] at the data times of every experiment, for each x in xs: a list (one entry
        per x) of lists (one array per experiment), or None for an x whose scene is invalid or fails.
        Requests of the same scene are answered by one solve (the union of their times)."""
        reqs = []
        need = OrderedDict()
        for x in xs:
            row = []
            try:
                for i in range(len(self.exps)):
                    sc, tt, ad = self.scene_and_times(x, i)
                    row.append((sc, tt, ad))
                    have = self.memo.get(sc)
                    if have is None or not np.all(np.isin(tt, have[0])):
                        need.setdefault(sc, []).append(tt)
            except SceneError as e:
                self.failures.append(str(e))
                row = None
            reqs.append(row)
        bad = set()
        for sc, tts in need.items():
            have = self.memo.get(sc)
            allt = np.concatenate(tts + ([have[0]] if have is not None else []))
            try:
                self.memo[sc] = self._solve(sc, allt)[:2]
            except FitError as e:
                self.failures.append(str(e))
                bad.add(sc)
                continue
            self.memo.move_to_end(sc)
            while len(self.memo) > MEMO_SIZE:
                self.memo.popitem(last=False)
        out = []
        for row in reqs:
            if row is None or any(sc in bad for sc, _, _ in row):
                out.append(None)
                continue
            vals = []
            for sc, tt, ad in row:
                ts, av = self.memo[sc]
                vals.append(ad * av[np.searchsorted(ts, tt)])
            out.append(vals)
        return out

    def residual_of(self, model):
        parts = []
        for e, m in zip(self.exps, model):
            d = m - e.curve.a
            parts.append(d / e.curve.sigma if self.weighted else d / self.scale)
        return np.concatenate(parts)

    def steps(self, x, lb, ub):
        """Forward-difference points: x + h_k e_k (backward at an upper bound)."""
        pts, hs = [], []
        for k, (n, _) in enumerate(self.slots):
            h = self.diff_step if PARAMS[n].log else self.diff_step * (1.0 if n == "chi" else self.t_span)
            if x[k] + h > ub[k]:
                h = -h
            xp = np.array(x, dtype=float)
            xp[k] += h
            pts.append(xp)
            hs.append(h)
        return pts, hs


# --------------------------------------------------------------------------------------------------
# result


@dataclass
class FitResult:
    """Best-fit values with standard errors (SI), correlation, residuals and bookkeeping."""

    status: str
    message: str
    names: list
    values: dict
    stderr: dict
    units: dict
    correlation: dict
    rms: float | None
    solves: int
    wall_s: float
    warnings: list
    start: dict = field(default_factory=dict)
    bounds: dict = field(default_factory=dict)
    at_bound: dict = field(default_factory=dict)
    chi2: float | None = None
    dof: int | None = None
    stderr_from: str = "residual variance"
    singular_values: list = field(default_factory=list)
    tolerance: dict = field(default_factory=dict)
    experiments: list = field(default_factory=list)
    fixed: dict = field(default_factory=dict)
    nfev: int = 0
    njev: int = 0
    curves: list = field(default_factory=list)  # per experiment: data and model (for plots); not in as_dict

    def as_dict(self) -> dict:
        """The ``--json`` object: params {name: {value, stderr, unit, start, bounds, at_bound}}, correlation
        {name: {name: r}} (null where it cannot be estimated), rms [m], solves, wall_s, status, warnings, ..."""
        params = {
            n: {
                "value": self.values.get(n),
                "stderr": self.stderr.get(n),
                "unit": self.units[n],
                "start": self.start.get(n),
                "bounds": self.bounds.get(n),
                "at_bound": self.at_bound.get(n),
            }
            for n in self.names
        }
        return {
            "params": params,
            "correlation": self.correlation,
            "rms": self.rms,
            "rms_unit": "m",
            "solves": self.solves,
            "wall_s": self.wall_s,
            "status": self.status,
            "message": self.message,
            "warnings": list(self.warnings),
            "chi2": self.chi2,
            "dof": self.dof,
            "stderr_from": self.stderr_from,
            "singular_values": self.singular_values,
            "tolerance": self.tolerance,
            "experiments": self.experiments,
            "fixed": self.fixed,
            "nfev": self.nfev,
            "njev": self.njev,
        }


def _failed(message, problem, names, units, t0, start=None):
    return FitResult(
        status="failed",
        message=message,
        names=names,
        values={},
        stderr={},
        units=units,
        correlation={},
        rms=None,
        solves=problem.solves if problem else 0,
        wall_s=time.perf_counter() - t0,
        warnings=[],
        start=start or {},
    )


# --------------------------------------------------------------------------------------------------
# starting values (the paper's procedure)


def _wet_dry_ends(e: _Exp):
    """(radius at the wet end, radius at the dry end) of the data: swelling ends wet, drying starts wet."""
    a = e.curve.a
    k = min(3, a.size)
    first, last = float(np.median(a[:k])), float(np.median(a[-k:]))
    return (last, first) if e.kind == "swelling" else (first, last)


def omega_ratio_from_size(a_ratio, cond, alpha, chi):
    """The omega_ratio whose equilibrium radius under ``cond`` (('rh', RH) or ('mu', mu)) is a_ratio
    (in units of a_d): a 1-D root of ln a_eq(mu*(RH, w), w, alpha, chi) - ln a_ratio in ln w; mu*
    depends on w through ln(RH)/w.  None when no w in PARAMS' bounds gives that size."""
    from scipy.optimize import brentq

    from kernels.laws import a_eq

    lo, hi = PARAMS["omega_ratio"].bounds

    def g(lw):
        w = math.exp(lw)
        return math.log(a_eq(_mu_of(cond, w), w, alpha, chi)) - math.log(a_ratio)

    try:
        glo, ghi = g(math.log(lo)), g(math.log(hi))
    except (ValueError, ZeroDivisionError):
        return None
    if not (np.isfinite(glo) and np.isfinite(ghi)) or glo * ghi > 0:
        return None
    return math.exp(brentq(g, math.log(lo), math.log(hi), xtol=1e-12))


def _initial_slope(e: _Exp, t_offset):
    """-da/dt [m/s] from a straight line through the points of the first half of the change."""
    c = e.curve
    a0, a1 = c.a[0], c.a[-1]
    sel = (c.t >= t_offset) & (np.abs(c.a - a0) <= 0.5 * abs(a1 - a0))
    if sel.sum() < 3:
        sel = np.zeros(c.n, bool)
        sel[: max(3, c.n // 3)] = True
    slope = np.polyfit(c.t[sel], c.a[sel], 1)[0]
    return -float(slope)


def _start_values(pb: _Problem, user_start, notes):
    """x0 by the paper's procedure: omega_ratio from the wet-end size (1-D root), a_d from the dry end,
    the drying rate from the initial slope, k0 from the time at which the data reach half their
    change (or the largest fraction they reach, below half), t_offset 0; then any user start."""
    from kernels.laws import a_eq

    lb, ub = _bounds(pb)
    x = _default_x(pb, user_start)
    vals = lambda i: pb.values(x, i)  # noqa: E731

    def set_slot(name, per_exp):
        """per_exp: {i: value}; a shared slot takes their geometric mean (all are ln-fitted, positive)."""
        for k, (n, j) in enumerate(pb.slots):
            if n != name or name in user_start:
                continue
            got = [
                v for i, v in per_exp.items() if (j is None or j == i) and v is not None and math.isfinite(v) and v > 0
            ]
            if got:
                x[k] = pb.to_x(k, float(np.exp(np.mean(np.log(got)))))

    free_names = {n for n, _ in pb.slots}
    for _ in range(3):  # omega_ratio and a_d depend on each other weakly (the dry size hardly on w)
        if "a_d" in free_names:
            est = {}
            for i, e in enumerate(pb.exps):
                v = vals(i)
                _, dry = _wet_dry_ends(e)
                dry_cond = e.cond0 if e.kind == "swelling" else e.cond
                est[i] = dry / a_eq(_mu_of(dry_cond, v["omega_ratio"]), v["omega_ratio"], v["alpha"], v["chi"])
            set_slot("a_d", est)
        if "omega_ratio" in free_names:
            est = {}
            for i, e in enumerate(pb.exps):
                v = vals(i)
                wet, _ = _wet_dry_ends(e)
                if v["a_d"] is None:
                    continue
                wet_cond = e.cond if e.kind == "swelling" else e.cond0
                w = omega_ratio_from_size(wet / v["a_d"], wet_cond, v["alpha"], v["chi"])
                if w is None:
                    notes.append(
                        f"{e.label}: no omega_ratio in {PARAMS['omega_ratio'].bounds} gives the wet-end "
                        f"radius {wet * 1e3:.4g} mm with a_d = {v['a_d'] * 1e3:.4g} mm; started at the "
                        "default"
                    )
                est[i] = w
            set_slot("omega_ratio", est)
    if "drying_rate" in free_names or "fd_star" in free_names:
        est_rate, est_fd = {}, {}
        for i, e in enumerate(pb.exps):
            if e.kind != "drying":
                continue
            v = vals(i)
            rate = _initial_slope(e, v["t_offset"])
            if rate > 0:
                est_rate[i] = rate
                sc = replace(pb.scales, a_d=v["a_d"], k0=v["k0"])
                est_fd[i] = rate / sc.rate_scale(v["omega_ratio"])
        set_slot("drying_rate", est_rate)
        set_slot("fd_star", est_fd)
    if "k0" in free_names:
        est = {}
        for i, e in enumerate(pb.exps):
            if e.kind == "drying" and pb.rate_name == "drying_rate":
                continue  # the lab rate, not k0, sets the time course of evaporation-limited drying
            k0 = _k0_from_time_scale(pb, x, i)
            if k0 is not None:
                est[i] = k0
        set_slot("k0", est)
    for k, (n, _i) in enumerate(pb.slots):
        if n in user_start:
            x[k] = pb.to_x(k, user_start[n])
            if not (lb[k] <= x[k] <= ub[k]):
                raise FitInputError(
                    f"--start {n}: {user_start[n]:g} {PARAMS[n].unit} is outside the bounds "
                    f"[{pb.to_value(k, lb[k]):g}, {pb.to_value(k, ub[k]):g}]"
                )
    # strictly inside the bounds (trf needs an interior start)
    span = ub - lb
    x = np.minimum(np.maximum(x, lb + 1e-6 * span), ub - 1e-6 * span)
    return x, lb, ub


# starting points of parameters without a usable default (a_d, a drying rate): replaced by the
# estimates from the data in _start_values; used as they are only to validate the input
PROBE = {"a_d": 1e-3, "drying_rate": 1e-7, "fd_star": 50.0}


def _default_x(pb: _Problem, user_start):
    """x of the defaults (PROBE where there is none), with the user's start values."""
    x = np.zeros(len(pb.slots))
    for k, (n, _) in enumerate(pb.slots):
        v = user_start.get(n, PARAMS[n].default)
        if v is None or not math.isfinite(v):
            v = PROBE[n]
        x[k] = pb.to_x(k, v)
    return x


def _k0_from_time_scale(pb: _Problem, x, i):
    """k0 that puts the model's time to the data's fraction f* of the change at the data's time."""
    e = pb.exps[i]
    v = pb.values(x, i)
    try:
        sc, _, ad = pb.scene_and_times(x, i)
    except SceneError:
        return None
    sc = sc.replace(cells=START_CELLS, rtol=max(pb.time_rtol, 1e-4))
    try:
        _, _, r = pb._solve(sc, [])
        tt = np.geomspace(max(r["t_final"], 1e-12) * 1e-9, r["t_final"], 400)
        ts, am, _ = pb._solve(sc, tt)
    except FitError:
        return None
    A0, Aeq = ad * r["a0"], ad * r["a_eq"]
    fd = (e.curve.a - A0) / (Aeq - A0)
    fm = (am * ad - A0) / (Aeq - A0)
    fmax = float(np.max(fd))
    if fmax < 0.05:
        return None
    f = 0.5 if fmax >= 0.6 else 0.8 * fmax
    t_data = _crossing(np.concatenate([[v["t_offset"]], e.curve.t]), np.concatenate([[0.0], fd]), f) - v["t_offset"]
    t_model = _crossing(ts, fm, f)
    if not (t_data > 0 and t_model > 0):
        return None
    tau_now = replace(pb.scales, a_d=v["a_d"], k0=v["k0"]).tau(v["omega_ratio"])
    return v["k0"] * tau_now * t_model / t_data  # tau ~ 1/k0


def _crossing(t, f, level):
    """First time at which f reaches level (linear between samples); nan if never."""
    j = np.nonzero(f >= level)[0]
    if j.size == 0:
        return math.nan
    j = int(j[0])
    if j == 0:
        return float(t[0])
    return float(t[j - 1] + (level - f[j - 1]) * (t[j] - t[j - 1]) / (f[j] - f[j - 1]))


def _bounds(pb: _Problem):
    lb, ub = [], []
    t0 = min(float(e.curve.t[0]) for e in pb.exps)
    for k, (n, _i) in enumerate(pb.slots):
        p = PARAMS[n]
        if n == "t_offset":
            lo, hi = min(t0, 0.0) - pb.t_span, t0 + 0.5 * pb.t_span
        elif n == "chi":
            # below the Flory-Huggins critical chi of the largest alpha the fit may reach
            alphas = [pb.values(np.zeros(len(pb.slots)), j)["alpha"] for j in range(len(pb.exps))]
            a_max = PARAMS["alpha"].bounds[1] if "alpha" in {m for m, _ in pb.slots} else max(alphas)
            lo, hi = p.bounds[0], chi_critical(a_max) - 1e-3
        else:
            lo, hi = p.bounds
        lb.append(pb.to_x(k, lo))
        ub.append(pb.to_x(k, hi))
    return np.array(lb), np.array(ub)


# --------------------------------------------------------------------------------------------------
# noise, tolerance, grid


def noise_estimate(curve: Curve) -> float:
    """Relative noise of one curve: median sigma/radius, or from the data alone: each point against
    the cubic through its four neighbours (two each side; the line through one each side for fewer
    than 7 points), r_i / sqrt(1 + sum w_j^2) (the residual's std for iid noise, w_j the Lagrange
    weights), median absolute value / 0.6745 (robust to the few points where the curve bends).
    Measured over 200 seeds of 40-point curves: median 0.97-1.05 of the true noise, 10-90 %
    range 0.7-1.4; the line instead overestimates 0.2 % noise on swelling by 1.2x (curvature)."""
    if curve.sigma is not None:
        return float(np.median(curve.sigma / curve.a))
    t, a = curve.t, curve.a
    k = 2 if t.size >= 7 else 1
    out = []
    for i in range(k, t.size - k):
        nb = [j for j in range(i - k, i + k + 1) if j != i]
        w = np.ones(len(nb))
        for m, j in enumerate(nb):
            for other in nb:
                if other != j:
                    w[m] *= (t[i] - t[other]) / (t[j] - t[other])
        out.append(abs(a[i] - w @ a[nb]) / math.sqrt(1.0 + w @ w) / a[i])
    return float(np.median(out) / 0.6745)


def _grid_error(pb: _Problem, x, i, cells):
    """Relative a(t) difference at the data times between cells and cells/2, divided by 3 (order 2)."""
    e = pb.exps[i]
    out = []
    for c in (cells // 2, cells):
        e.cells = c
        sc, tt, ad = pb.scene_and_times(x, i)
        ts, av = pb.memo[sc] if sc in pb.memo and np.all(np.isin(tt, pb.memo[sc][0])) else pb._solve(sc, tt)[:2]
        pb.memo[sc] = (ts, av)
        out.append(ad * av[np.searchsorted(ts, tt)])
    e.cells = cells
    return float(np.max(np.abs(out[1] - out[0]) / e.curve.a) / 3.0)


def _choose_grid(pb: _Problem, x, i):
    """The smallest of 48, 96, ... cells whose grid error estimate at the data times is <= a_rtol."""
    cells = 2 * FIRST_CELLS
    while True:
        err = _grid_error(pb, x, i, cells)
        if err <= pb.a_rtol or 2 * cells > MAX_CELLS:
            return cells, err
        cells *= 2


# --------------------------------------------------------------------------------------------------
# the fit


def fit(
    experiments,
    free,
    fixed=None,
    *,
    conditions=None,
    start=None,
    rtol=None,
    cells=None,
    scales=None,
    max_solves=MAX_SOLVES,
) -> FitResult:
    """Fit the model to one or more measured curves.

    experiments: paths of CSV files (with their spec files), Curves or Experiments.
    free: 'omega_ratio@each,k0' or a list of names (NAME@each: one value per file).
    fixed: {name: value} for all files (SI numbers or strings with units, e.g. {'a_d': '0.80 mm'}).
    conditions: {'rh0': '60 %', 'rh': '100 %', 'kind': ..., 'mu0': ..., 'mu': ...} for the files
    that do not give their own.  start: {name: value} starting values of free (shared) parameters.
    rtol: the scene tolerance on a(t) (default: from the data noise, see the module docstring);
    cells: one fixed grid instead of the chosen one.  scales: Scales for eta, T, Omega_f, kB (its
    a_d and k0 are not used: give them in ``fixed``).  max_solves: budget of scene solves.

    Bad input raises FitInputError (CurveError for the data) before any scene is solved.
    """
    t_start = time.perf_counter()
    if not experiments:
        raise FitInputError("no data: give at least one CSV file")
    free = parse_free(free)
    fixed_g = {k: parse_value(k, v, f"--fix {k}") for k, v in (fixed or {}).items()}
    start = {k: parse_value(k, v, f"--start {k}") for k, v in (start or {}).items()}
    exps = _resolve_experiments(experiments, conditions)
    free_names = [n for n, _ in free]
    for n in free_names:
        if n in fixed_g:
            raise FitInputError(
                f"{n} is both free (--free) and fixed (--fix {n} or its option); a parameter is either free or fixed"
            )
        for e in exps:
            if n in e.fixed:
                raise FitInputError(
                    f"{e.source.spec or e.curve.path}: {n} is fixed there and free (--free); a "
                    "parameter is either free or fixed"
                )
    for n in start:
        if n not in free_names:
            raise FitInputError(f"--start {n}: {n} is not free; a start value is for a parameter in --free")
    rate_given = {
        n for n in ("drying_rate", "fd_star") if n in free_names or n in fixed_g or any(n in e.fixed for e in exps)
    }
    if len(rate_given) == 2:
        raise FitInputError(
            "drying_rate and fd_star are the same evaporation limit (F_d* = rate tau/a_d); free or fix one of them"
        )
    if rate_given & set(free_names) and not any(e.kind == "drying" for e in exps):
        raise FitInputError(
            f"{(rate_given & set(free_names)).pop()} is free but no curve dries: the evaporation limit "
            "only acts in drying"
        )
    for _i, e in enumerate(exps):
        if "a_d" not in free_names and "a_d" not in fixed_g and "a_d" not in e.fixed:
            raise FitInputError(
                f"{e.curve.path}: the dry radius a_d is needed: fix it (--fix a_d=0.80mm, "
                "--a-d 0.80mm or a_d in the spec file beside the data) or free it (--free ...,a_d)"
            )
    if len({e.curve.sigma is None for e in exps}) > 1:
        raise FitInputError("some files have a sigma column and some do not; give sigma in every file or in none")
    if cells is not None:
        if not (isinstance(cells, int) and 8 <= cells <= 20000):
            raise FitInputError(f"--cells: {cells!r}; give a whole number in [8, 20000]")
    if isinstance(max_solves, bool) or not isinstance(max_solves, int) or max_solves < 1:
        raise FitInputError(f"--max-solves: {max_solves!r}; give a whole number >= 1")
    if rtol is not None:
        rtol = float(rtol)
        if not (1e-8 <= rtol <= 1e-2):
            raise FitInputError(f"--rtol: {rtol!r}; give the scene tolerance on a(t) in [1e-8, 1e-2]")
    n_points = sum(e.curve.n for e in exps)
    sc_base = scales or Scales()
    noise = float(np.median([noise_estimate(e.curve) for e in exps]))
    a_rtol = rtol if rtol is not None else float(np.clip(noise / (10.0 * math.sqrt(n_points)), *A_RTOL_RANGE))
    pb = _Problem(exps, free, fixed_g, sc_base, a_rtol, cells)
    p = len(pb.slots)
    if n_points <= p:
        raise FitInputError(
            f"{n_points} points for {p} free parameters ({', '.join(pb.names)}); a fit needs more "
            "points than free parameters"
        )
    units = {nm: PARAMS[n].unit for nm, (n, _) in zip(pb.names, pb.slots)}
    # input validation that needs the material: every start scene must be a valid Scene
    x_probe = _default_x(pb, start)
    for i in range(len(exps)):
        try:
            pb.scene_and_times(x_probe, i)
        except SceneError as e:
            raise FitInputError(f"{exps[i].curve.path}: {e}") from None
        except UnitsError as e:
            raise FitInputError(str(e)) from None
    notes = []
    try:
        x0, lb, ub = _start_values(pb, start, notes)
    except FitError as e:
        return _failed(f"starting values: {e}", pb, pb.names, units, t_start)
    start_vals = {nm: pb.to_value(k, x0[k]) for k, nm in enumerate(pb.names)}
    try:
        grid_err = {}
        for i, e in enumerate(exps):
            if cells is not None:
                e.cells = cells
                grid_err[i] = None
            else:
                e.cells, grid_err[i] = _choose_grid(pb, x0, i)
        res, rounds, warn_grid = None, 0, []
        x = x0
        while True:
            res = _least_squares(pb, x, lb, ub, max_solves)
            x = res.x
            if cells is not None or res.status_code != "ok":
                break
            # the grid was chosen at the start: check it at the best fit
            worse = []
            for i, e in enumerate(exps):
                grid_err[i] = _grid_error(pb, x, i, e.cells)
                if grid_err[i] > pb.a_rtol:
                    worse.append(i)
            if not worse:
                break
            rounds += 1
            if rounds > MAX_GRID_ROUNDS or any(exps[i].cells * 2 > MAX_CELLS for i in worse):
                warn_grid = [
                    f"{exps[i].label}: the grid error estimate at the best fit ({grid_err[i]:.2g}) is above "
                    f"the scene tolerance {pb.a_rtol:.2g} on {exps[i].cells} cells"
                    for i in worse
                ]
                break
            for i in worse:
                exps[i].cells *= 2
    except FitError as e:
        return _failed(str(e), pb, pb.names, units, t_start, start_vals)
    if res.status_code == "failed":
        return _failed(res.message, pb, pb.names, units, t_start, start_vals)
    return _result(pb, res, x0, lb, ub, grid_err, notes + warn_grid, t_start, noise)


@dataclass
class _LSQ:
    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray
    active_mask: np.ndarray
    nfev: int
    njev: int
    status_code: str
    message: str


def _least_squares(pb: _Problem, x0, lb, ub, max_solves):
    from scipy.optimize import least_squares

    cache = {}
    n_res = sum(e.curve.n for e in pb.exps)
    budget = {"on": True}

    def fun(x):
        if budget["on"] and pb.solves >= max_solves:  # every solve counts: start, grid and fit
            raise _Budget()
        key = x.tobytes()
        if key in cache:
            return cache[key][0]
        # the columns that leave every scene unchanged (time scale, size) are asked from the same solve
        pts, hs = pb.steps(x, lb, ub)
        try:
            base = [pb.scene_and_times(x, i)[0] for i in range(len(pb.exps))]
            cheap = [
                k
                for k, xp in enumerate(pts)
                if all(pb.scene_and_times(xp, i)[0] == base[i] for i in range(len(pb.exps)))
            ]
        except SceneError:
            cheap = []
        got = pb.evaluate([x] + [pts[k] for k in cheap])
        if got[0] is None:
            r = np.full(n_res, PENALTY)
        else:
            r = pb.residual_of(got[0])
        cache.clear()
        cache[key] = (r, {k: (None if g is None else pb.residual_of(g)) for k, g in zip(cheap, got[1:])})
        return r

    def jac(x):
        if budget["on"] and pb.solves >= max_solves:
            raise _Budget()
        key = x.tobytes()
        if key not in cache:
            fun(x)
        r0, have = cache[key]
        pts, hs = pb.steps(x, lb, ub)
        todo = [k for k in range(len(pts)) if have.get(k) is None]
        got = pb.evaluate([pts[k] for k in todo]) if todo else []
        cols = dict(have)
        for k, g in zip(todo, got):
            if g is None:
                # the forward point is invalid: a backward difference
                xp = np.array(x, dtype=float)
                xp[k] -= hs[k]
                g2 = pb.evaluate([xp])[0]
                if g2 is None:
                    raise FitError(
                        f"no valid scene on either side of {pb.names[k]} at the current point: "
                        + (pb.failures[-1] if pb.failures else "")
                    )
                cols[k] = pb.residual_of(g2)
                hs[k] = -hs[k]
            else:
                cols[k] = pb.residual_of(g)
        J = np.empty((r0.size, len(pts)))
        for k in range(len(pts)):
            J[:, k] = (cols[k] - r0) / hs[k]
        return J

    state = {}

    def jac_kept(x):
        J = jac(x)
        state["x"], state["J"] = x.copy(), J
        return J

    try:
        r = least_squares(
            fun,
            x0,
            jac=jac_kept,
            bounds=(lb, ub),
            x_scale="jac",
            method="trf",
            ftol=1e-10,
            xtol=1e-8,
            gtol=1e-10,
            max_nfev=10**6,
        )
    except _Budget:
        budget["on"] = False  # the last accepted point (or the start), evaluated past the budget
        xb = state.get("x", x0)
        rb = fun(xb)
        Jb = state["J"] if "J" in state else jac_kept(x0)
        return _LSQ(
            xb,
            rb,
            Jb,
            np.zeros(len(x0), int),
            0,
            0,
            "not_converged",
            f"stopped after {max_solves} scene solves before converging (the values are the last accepted point)",
        )
    if not np.all(np.isfinite(r.fun)) or np.all(r.fun == PENALTY):
        return _LSQ(
            r.x,
            r.fun,
            r.jac,
            r.active_mask,
            r.nfev,
            r.njev,
            "failed",
            "no valid scene near the start: " + (pb.failures[-1] if pb.failures else ""),
        )
    J = state["J"] if state.get("x") is not None and np.array_equal(state["x"], r.x) else jac_kept(r.x)
    return _LSQ(r.x, r.fun, J, r.active_mask, r.nfev, r.njev, "ok" if r.status > 0 else "not_converged", r.message)


class _Budget(Exception):
    pass


def _result(pb: _Problem, res: _LSQ, x0, lb, ub, grid_err, notes, t_start, noise) -> FitResult:
    names = pb.names
    p = len(names)
    n = res.fun.size
    dof = n - p
    J = res.jac
    r = res.fun
    warnings = list(notes)
    # covariance in the fitting coordinates (ln p; chi and t_offset linear), by SVD of the column-scaled J
    norms = np.linalg.norm(J, axis=0)
    norms_safe = np.where(norms > 0, norms, 1.0)
    U, s, Vt = np.linalg.svd(J / norms_safe, full_matrices=False)
    rank_tol = pb.diff_step  # the relative accuracy of the finite-difference columns
    smax = s[0] if s.size else 0.0
    null = s <= rank_tol * smax
    chi2 = float(r @ r)
    if pb.weighted:
        var = 1.0
        stderr_from = "sigma (chi^2 not rescaled)"
    else:
        var = chi2 / dof
        stderr_from = "residual variance"
    s_ok = np.where(null, np.inf, s)
    cov_scaled = (Vt.T / s_ok**2) @ Vt * var
    cov = cov_scaled / np.outer(norms_safe, norms_safe)
    cov = 0.5 * (cov + cov.T)  # symmetric to the last bit (the correlation table reads both ways)
    undetermined = set()
    if np.any(null):
        for kk in np.nonzero(null)[0]:
            v = Vt[kk]
            combo = " ".join(f"{c:+.2f} {_coord(pb, k)}" for k, c in enumerate(v) if abs(c) > 0.05)
            undetermined |= {k for k, c in enumerate(v) if abs(c) > 0.05}
            warnings.append(
                f"the Jacobian is rank deficient: singular value {s[kk]:.2g} of {smax:.2g} (column-scaled; "
                f"below {rank_tol:.1g}, the accuracy of its finite differences): the combination "
                f"{combo} is not determined by the data"
            )
    for k in np.nonzero(norms == 0)[0]:
        undetermined.add(int(k))
    sig = np.sqrt(np.maximum(np.diag(cov), 0.0))
    values, stderr, start, bounds, at_bound = {}, {}, {}, {}, {}
    for k, nm in enumerate(names):
        v = pb.to_value(k, res.x[k])
        values[nm] = v
        start[nm] = pb.to_value(k, x0[k])
        bounds[nm] = [pb.to_value(k, lb[k]), pb.to_value(k, ub[k])]
        at_bound[nm] = bool(res.active_mask[k] != 0)
        if k in undetermined or not np.isfinite(sig[k]):
            stderr[nm] = None
        else:
            stderr[nm] = float(v * sig[k]) if PARAMS[pb.slots[k][0]].log else float(sig[k])
    corr = {}
    for a in range(p):
        corr[names[a]] = {}
        for b in range(p):
            if a in undetermined or b in undetermined or not (sig[a] > 0 and sig[b] > 0):
                corr[names[a]][names[b]] = 1.0 if a == b else None
            else:
                corr[names[a]][names[b]] = float(np.clip(cov[a, b] / (sig[a] * sig[b]), -1.0, 1.0))
    for a in range(p):
        for b in range(a + 1, p):
            rr = corr[names[a]][names[b]]
            if rr is not None and abs(rr) > CORR_WARN:
                warnings.append(
                    f"{names[a]} and {names[b]} are correlated (r = {rr:+.4f}): the data cannot separate "
                    "them; fix one (--fix) or add data that constrain one of them alone"
                )
    for k, nm in enumerate(names):
        if at_bound[nm]:
            side = "lower" if abs(res.x[k] - lb[k]) <= abs(ub[k] - res.x[k]) else "upper"
            warnings.append(
                f"{nm} = {values[nm]:.6g} {units_of(nm, pb)} sits at its {side} bound "
                f"({bounds[nm][0]:.3g} .. {bounds[nm][1]:.3g}): its standard error is not meaningful"
            )
        elif stderr[nm] is not None and PARAMS[pb.slots[k][0]].log and sig[k] > 1.0:
            warnings.append(
                f"{nm} is not determined by the data: its standard error is {sig[k]:.2g} in ln({nm}), more "
                f"than a factor e"
            )
    chi2_out = None
    if pb.weighted:
        from scipy.stats import chi2 as chi2_dist

        chi2_out = chi2
        lo, hi = chi2_dist.cdf(chi2, dof), chi2_dist.sf(chi2, dof)
        if min(lo, hi) < 1e-3:
            warnings.append(
                f"chi^2 = {chi2:.4g} for {dof} degrees of freedom (chi^2/dof = {chi2 / dof:.3g}): the "
                f"sigma column {'understates' if hi < lo else 'overstates'} the scatter about the model, "
                "or the model does not describe the data; the standard errors take sigma as given"
            )
    if res.status_code == "not_converged":
        warnings.append(f"not converged: {res.message}")
    # model at the best fit: data times and a dense curve for plots (one solve per file)
    curves, exps_out = [], []
    for i, e in enumerate(pb.exps):
        sc, tt, ad = pb.scene_and_times(res.x, i)
        v = pb.values(res.x, i)
        tau = replace(pb.scales, a_d=v["a_d"], k0=v["k0"]).tau(v["omega_ratio"])
        # linear in time, plus geometric from the change (the fast start of swelling)
        t_a, t_b = float(e.curve.t[0]), float(e.curve.t[-1])
        t_geo = v["t_offset"] + np.geomspace(1e-5 * (t_b - t_a), max(t_b - v["t_offset"], 1e-5 * (t_b - t_a)), 150)
        t_dense = np.unique(np.concatenate([np.linspace(t_a, t_b, 300), t_geo[(t_geo > t_a) & (t_geo < t_b)]]))
        td = np.maximum((t_dense - v["t_offset"]) / tau, 0.0)
        ts, av, _ = pb._solve(sc, np.concatenate([tt, td]))
        model = ad * av[np.searchsorted(ts, tt)]
        dense = ad * av[np.searchsorted(ts, td)]
        resid = e.curve.a - model
        rms_m = float(np.sqrt(np.mean(resid**2)))
        f = e.curve.length_factor
        curves.append(
            {
                "label": e.label,
                "t": e.curve.t,
                "a": e.curve.a,
                "sigma": e.curve.sigma,
                "model": model,
                "t_dense": t_dense,
                "model_dense": dense,
                "curve": e.curve,
            }
        )
        exps_out.append(
            {
                "file": e.curve.path,
                "label": e.label,
                "kind": e.kind,
                "points": e.curve.n,
                "measured": e.curve.measured,
                "data_unit": e.curve.length_unit,
                "time_unit": e.curve.time_unit,
                "rms": rms_m,
                "rms_data_unit": rms_m / f,
                "cells": e.cells,
                "grid_error": grid_err.get(i),
                "rh0" if e.cond0[0] == "rh" else "mu0": e.cond0[1],
                "rh" if e.cond[0] == "rh" else "mu": e.cond[1],
                "mu0_fit": sc.mu0,
                "mu_fit": sc.mu,
                "fd_star_fit": sc.fd_star,
                "tau_s": tau,
                "spec": e.source.spec if e.source else None,
                "fixed": {k: {"value": x, "unit": PARAMS[k].unit} for k, x in e.fixed.items()},
            }
        )
    allres = np.concatenate([c["a"] - c["model"] for c in curves])
    rms = float(np.sqrt(np.mean(allres**2)))
    fixed_out = {}
    for nm, v in pb.fixed.items():
        fixed_out[nm] = {"value": v, "unit": PARAMS[nm].unit}
    status = res.status_code
    message = res.message if status != "ok" else f"converged ({res.message})"
    return FitResult(
        status=status,
        message=message,
        names=names,
        values=values,
        stderr=stderr,
        units={nm: PARAMS[pb.slots[k][0]].unit for k, nm in enumerate(names)},
        correlation=corr,
        rms=rms,
        solves=pb.solves,
        wall_s=time.perf_counter() - t_start,
        warnings=warnings,
        start=start,
        bounds=bounds,
        at_bound=at_bound,
        chi2=chi2_out,
        dof=dof,
        stderr_from=stderr_from,
        singular_values=[float(x) for x in s],
        tolerance={
            "a_rtol": pb.a_rtol,
            "time_rtol": pb.time_rtol,
            "diff_step": pb.diff_step,
            "noise_rel": noise,
            "points": int(n),
        },
        experiments=exps_out,
        fixed=fixed_out,
        nfev=res.nfev,
        njev=res.njev,
        curves=curves,
    )


def _coord(pb, k):
    n = pb.names[k]
    if n.split("@")[0] == "t_offset":
        return f"{n}/{pb.t_span:.3g}s"
    return f"ln({n})" if PARAMS[pb.slots[k][0]].log else n


def units_of(name, pb):
    return PARAMS[name.split("@")[0]].unit
