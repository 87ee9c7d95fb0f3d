"""The fit's parameter table (``PARAMS``: unit, fitting coordinate, default, bounds), the
experiment conditions, and the parsing of values and of ``free`` into (name, per-file) slots."""

from __future__ import annotations

import math
from dataclasses import dataclass

from sweep.units import UnitsError, parse_quantity, quantity


class FitInputError(ValueError):
    """Bad fit input (parameters, conditions, values): one line naming what is wrong and what is allowed."""


class FitError(RuntimeError):
    """The fit ran but could not go on (a scene failed where no other step was possible)."""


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
