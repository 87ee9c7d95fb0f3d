"""Measured curves: the CSV files (``read_curve``), the spec file beside each (``read_spec``), an
``Experiment`` (a curve with its conditions) and the noise estimate of a curve."""

from __future__ import annotations

import csv
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sweep.analysis.fit.parameters import CONDITIONS, PARAMS, FitInputError

MIN_POINTS = 5  # per file: fewer cannot show a time course


class CurveError(FitInputError):
    """Bad data file: one line naming the file, the line and the column."""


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
    """A measured curve with the spec file beside it (``DATA.toml`` for ``DATA.csv``), if any.

    Parameters
    ----------
    path : str or Path
        The CSV file (header ``time [min], radius [mm]``, or ``diameter``, optionally ``sigma``).

    Returns
    -------
    Experiment
        The curve, its conditions and per-bead fixed values from the spec file.

    Raises
    ------
    CurveError
        One line naming the file, the line and the column.

    Examples
    --------
    >>> e = load_experiment("bead1.csv")  # doctest: +SKIP
    >>> e.curve.n, e.kind  # doctest: +SKIP
    """
    curve = read_curve(path)
    sp = spec_path(path)
    spec = read_spec(sp)
    cond = {k: spec[k] for k in CONDITIONS if k in spec}
    fixed = {k: v for k, v in spec.items() if k in PARAMS}
    return Experiment(curve, fixed=fixed, spec=str(sp) if spec else None, **cond)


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
