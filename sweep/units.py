"""Lab units: quantities typed with units -> the paper's dimensionless scene, and back.

The model is dimensionless (Bertrand et al. 2016, Sec. II.C, eq:tau): lengths in units of the dry
radius a_d, times in units of tau = eta a_d**2 Omega_p / (k0 kB T), stresses and chemical
potentials in units of kB T / Omega_p, drying rates in units of a_d / tau, with
Omega_p = Omega_f / omega_ratio.  This module turns lab quantities ("0.76 mm", "0.284 mm/h",
"40 %", "295 K", "100 kPa") into those numbers and dimensionless results into lab values.

Why pint, not unyt or astropy.units: the field's default (pint-xarray, MetPy), small and pure Python;
it parses "0.284 mm/h" itself and raises DimensionalityError, which becomes one line naming the option.

Rules for values (one for every entry point: CLI, study TOML, Python):
- A string must carry its unit ("0.76 mm", "0.76mm"): a bare number in a string is refused for a
  dimensional quantity, because "0.76" could be m or mm; only a fraction (RH) may be bare ("0.4").
- A Python/TOML number for a dimensional quantity is in SI (what [scales] has always held).
- Values must be finite and > 0 (a temperature in degC is converted to K first).
- (The dimensionless API, sweep.analysis.critical, reads a plain number as dimensionless, like the Scene.)
Errors are ``UnitsError`` (a ValueError): one line naming the option, what was given and what
is allowed.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, fields, replace

import pint

UREG = pint.UnitRegistry()  # the one registry: quantities from two registries cannot be combined
Q_ = UREG.Quantity

PAPER_SOURCE = (
    "Bertrand et al., Phys. Rev. Applied 6, 064010 (2016), Sec. III.B: Omega_f = 2.99e-29 m^3, "
    "eta = 1e-3 Pa s, kB = 1.38e-23 J/K, T = 295 K, k0 = 8.0e-20 m^2 (fitted to swelling)"
)


class UnitsError(ValueError):
    """A lab quantity that cannot be used: the message names the option and what is allowed."""


# What each kind of quantity is converted to (SI), in words for messages, with an example.
DIMENSIONS = {
    "length": ("m", "a length", "0.76 mm"),
    "area": ("m^2", "an area", "8e-20 m^2"),
    "volume": ("m^3", "a volume", "2.99e-29 m^3"),
    "time": ("s", "a time", "3 h"),
    "speed": ("m/s", "a drying rate (length per time)", "0.284 mm/h"),
    "stress": ("Pa", "a stress", "100 kPa"),
    "viscosity": ("Pa*s", "a viscosity", "1e-3 Pa s"),
    "temperature": ("K", "a temperature", "295 K"),
    "entropy": ("J/K", "an energy per temperature", "1.38e-23 J/K"),
    "fraction": ("", "a dimensionless fraction", "40 %"),
}
DIM_OF = {k: UREG.parse_units(u).dimensionality for k, (u, _, _) in DIMENSIONS.items()}

# A leading number, then a unit expression: "0.76mm", "1e5 Pa", "-5 degC", "40%".
_NUMBER = re.compile(r"\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:inf|nan))(.*)\Z", re.I | re.S)
# pint evaluates exponents as integers: "m**9**9**9" would hang, so chained powers are refused
_CHAINED_POWER = re.compile(r"(\*\*|\^)\s*[-+]?[\d.]+\s*(\*\*|\^)")
MAX_TEXT = 100


def _want(kind: str) -> str:
    """What is allowed, in words (the second half of every message)."""
    if kind == "fraction":
        return "give a fraction or a percentage, e.g. '40 %', '40%' or '0.4'"
    _, words, example = DIMENSIONS[kind]
    return f"give {words} with its unit, e.g. {example!r}"


def kind_words(dimensionality) -> str:
    for k, d in DIM_OF.items():
        if d == dimensionality:
            return DIMENSIONS[k][1]
    return f"of dimension {dimensionality}"


def parse_quantity(text: str, kind: str, option: str):
    """text -> pint Quantity (not yet checked for dimension)."""
    words, want = DIMENSIONS[kind][1], _want(kind)
    if len(text) > MAX_TEXT:
        raise UnitsError(f"{option}: {text[:20]!r}... is longer than {MAX_TEXT} characters; {want}")
    m = _NUMBER.match(text)
    if m is None:
        raise UnitsError(f"{option}: {text!r} does not start with a number; {want}")
    number, unit = float(m.group(1)), m.group(2).strip()
    if not unit and kind != "fraction":
        raise UnitsError(f"{option}: {text!r} has no unit (a bare number is refused for {words}: m or mm?); {want}")
    if _CHAINED_POWER.search(unit):
        raise UnitsError(f"{option}: {text!r} has chained powers; {want}")
    try:
        # pint raises UndefinedUnitError (an AttributeError), DefinitionSyntaxError, AssertionError or
        # ValueError for malformed unit expressions: each becomes the one-line message below
        units = UREG.parse_units(unit)
    except pint.UndefinedUnitError as e:
        raise UnitsError(f"{option}: {text!r} has an unknown unit ({e}); {want}") from None
    except Exception as e:  # noqa: BLE001  (malformed expression; see the comment above)
        raise UnitsError(f"{option}: {text!r} is not a quantity pint can read ({type(e).__name__}); {want}") from None
    return Q_(number, units)


def quantity(value, dimension: str, option: str) -> float:
    """A lab value -> float in the SI unit of ``dimension`` (a key of DIMENSIONS).

    value: a string with its unit ("0.76 mm"; bare only for "fraction"), a pint Quantity of
    UREG, or a number (taken as SI).  Raises UnitsError for a wrong dimension, a missing or
    unknown unit, or a value that is not finite and > 0.
    """
    if dimension not in DIMENSIONS:
        raise KeyError(f"unknown dimension {dimension!r}; known: {', '.join(DIMENSIONS)}")
    si, words, _ = DIMENSIONS[dimension]
    want = _want(dimension)
    shown = value
    if isinstance(value, bool):
        raise UnitsError(f"{option}: {value!r} is not a quantity; {want}")
    if isinstance(value, (int, float)):
        v = float(value)
    else:
        if isinstance(value, str):
            q = parse_quantity(value, dimension, option)
        elif isinstance(value, UREG.Quantity):
            q = value
        else:
            raise UnitsError(f"{option}: {value!r} is not a quantity; {want}")
        try:
            v = float(q.m_as(si)) if si else float(q.m_as(UREG.dimensionless))
        except pint.DimensionalityError:
            raise UnitsError(
                f"{option}: {str(shown)!r} is {kind_words(q.dimensionality)}, not {words}; {want}"
            ) from None
    if not (math.isfinite(v) and v > 0.0):
        raise UnitsError(f"{option}: {str(shown)!r} must be finite and > 0 ({v!r} {si or '(fraction)'}); {want}")
    return v


def relative_humidity(value, option: str) -> float:
    """RH as a fraction in (0, 1] from "40 %", "40%", "0.4" or a number (a fraction)."""
    rh = quantity(value, "fraction", option)
    if rh > 1.0:
        raise UnitsError(
            f"{option}: {str(value)!r} is a relative humidity above 100 %; give a fraction in "
            "(0, 1] or a percentage, e.g. '40 %' or '0.4'"
        )
    return rh


def mu_from_rh(rh: float, omega_ratio: float) -> float:
    """mu* = (Omega_p/Omega_f) ln RH = ln(RH) / omega_ratio   (paper Sec. III.A)."""
    from kernels.laws import mu_from_rh as _mu

    return float(_mu(rh, omega_ratio))


def rh_from_mu(mu: float, omega_ratio: float) -> float:
    """RH = exp(omega_ratio mu*), the inverse of mu_from_rh."""
    from kernels.laws import rh_from_mu as _rh

    return float(_rh(mu, omega_ratio))


def a_d_from_swollen(a_swollen_m: float, omega_ratio: float, alpha: float, chi: float) -> float:
    """Dry radius [m] of a bead whose radius in pure water (mu* = 0, RH = 100 %) is a_swollen_m:
    a_d = a_swollen / a_eq(0), with a_eq the equilibrium radius in units of a_d (eq. 29)."""
    from kernels.laws import a_eq

    return a_swollen_m / float(a_eq(0.0, omega_ratio, alpha, chi))


@dataclass(frozen=True)
class Scales:
    """Lab scales of the model, in SI.  Defaults: the paper's Sec. III.B values (``source``).

    a_d is the dry radius; None means unknown (stresses convert, times, lengths and rates do not).
    The scales that depend on the material take omega_ratio = Omega_f/Omega_p as an argument,
    since it is a scene parameter (it may be a study axis).
    """

    a_d: float | None = None  # m, dry radius (paper Fig. 1 bead: 0.76 mm; no default: bead-specific)
    k0: float = 8.0e-20  # m^2, permeability scale fitted to the swelling beads (Sec. III)
    eta: float = 1e-3  # Pa s, water (Sec. III)
    T: float = 295.0  # K (Sec. III)
    Omega_f: float = 2.99e-29  # m^3, volume per water molecule (Sec. III)
    kB: float = 1.38e-23  # J/K, as the paper rounds it (exact SI: 1.380649e-23, meta.BOLTZMANN)
    source: str = PAPER_SOURCE

    UNITS = {
        "a_d": "length",
        "k0": "area",
        "eta": "viscosity",
        "T": "temperature",
        "Omega_f": "volume",
        "kB": "entropy",
    }

    def __post_init__(self):
        for name, kind in self.UNITS.items():
            v = getattr(self, name)
            if v is None and name == "a_d":
                continue
            object.__setattr__(self, name, quantity(v, kind, f"scales.{name}"))

    def _need_a_d(self, what: str) -> float:
        if self.a_d is None:
            raise UnitsError(
                f"{what} needs the dry radius a_d; give it (e.g. --a-d 0.76mm) or the swollen "
                "radius (--a-swollen 4.9mm)"
            )
        return self.a_d

    # -- scales (the formulas of sweep/pipeline/result.py, so study twins and these agree bit for bit) --
    def omega_p(self, omega_ratio: float) -> float:
        """Omega_p = Omega_f / omega_ratio [m^3]."""
        return self.Omega_f / omega_ratio

    def stress_scale(self, omega_ratio: float) -> float:
        """kB T / Omega_p [Pa] (eq:sigprime)."""
        return (self.kB * self.T / self.Omega_f) * omega_ratio

    def tau(self, omega_ratio: float) -> float:
        """tau = eta a_d**2 Omega_p / (k0 kB T) [s] (eq:tau)."""
        a_d = self._need_a_d("the time scale tau")
        return self.eta * a_d**2 * (self.Omega_f / omega_ratio) / (self.k0 * self.kB * self.T)

    def rate_scale(self, omega_ratio: float) -> float:
        """a_d / tau [m/s]: the unit of F_d and F_d*."""
        return self._need_a_d("a drying rate") / self.tau(omega_ratio)

    # -- conversions (x -> lab is one multiplication, lab -> x one division: round trips to 1 ulp) --
    def fd_star(self, rate, omega_ratio: float, option: str = "drying rate") -> float:
        """Dimensionless F_d* = rate / (a_d/tau) from a lab rate ("0.284 mm/h", a Quantity or m/s)."""
        return quantity(rate, "speed", option) / self.rate_scale(omega_ratio)

    def rate_m_s(self, fd_star: float, omega_ratio: float) -> float:
        return fd_star * self.rate_scale(omega_ratio)

    def stress_star(self, stress, omega_ratio: float, option: str = "stress") -> float:
        """Dimensionless stress = stress / (kB T/Omega_p) from "100 kPa", a Quantity or Pa."""
        return quantity(stress, "stress", option) / self.stress_scale(omega_ratio)

    def stress_pa(self, s: float, omega_ratio: float) -> float:
        return s * self.stress_scale(omega_ratio)

    def time_s(self, t: float, omega_ratio: float) -> float:
        return t * self.tau(omega_ratio)

    def time_star(self, t, omega_ratio: float, option: str = "time") -> float:
        return quantity(t, "time", option) / self.tau(omega_ratio)

    def length_m(self, x: float) -> float:
        return x * self._need_a_d("a length")

    def length_star(self, x, option: str = "length") -> float:
        return quantity(x, "length", option) / self._need_a_d("a length")

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def scales_from_mapping(mapping, *, defaults: Scales | None = None, where: str = "scales.") -> Scales:
    """A study's [scales] table (or any dict) -> Scales.

    Keys a_d, k0, eta, T, Omega_f, kB, source; each value an SI number (as [scales] always held)
    or a string with its unit ("0.76 mm", "295 K").  Missing keys take ``defaults`` (the paper's
    values; a_d unknown).  Unknown keys are errors naming ``where``+key.
    """
    base = Scales() if defaults is None else defaults
    allowed = tuple(Scales.UNITS) + ("source",)
    kw = {}
    for k, v in dict(mapping).items():
        if k not in allowed:
            raise UnitsError(f"{where}{k}: unknown scale; allowed: {', '.join(allowed)}")
        if k == "source":
            kw[k] = str(v)
        else:
            kw[k] = quantity(v, Scales.UNITS[k], f"{where}{k}")
    return replace(base, **kw)


# -- dimensional twins of a run_scene result ------------------------------------------------------
# SI and the lab units users type; the twin kinds come from sweep.meta (declared once there).
LAB_UNITS = {
    "stress": (("_pa", 1.0), ("_kpa", 1e-3)),
    "time": (("_s", 1.0), ("_h", 1.0 / 3600.0)),
    "length": (("_m", 1.0), ("_mm", 1e3)),
    "flux": (("_m_s", 1.0), ("_mm_h", 3.6e6)),
}
EXTRA_TWINS = {"a_stop": "length", "t_stop": "time", "t50_err": "time", "t90_err": "time"}


def _twin_kind(key: str):
    from sweep import meta

    if key in EXTRA_TWINS:
        return EXTRA_TWINS[key]
    v = meta.OBSERVABLES.get(key)
    return None if v is None else v.twin


def dimensional_twins(result: dict, scales: Scales, scene) -> dict:
    """A copy of a run_scene result with fd_star, the scales and every dimensional twin added.

    For each observable with a twin kind in sweep.meta (stress, time, length, flux), adds
    ``<key>_pa``/``_kpa``, ``_s``/``_h``, ``_m``/``_mm``, ``_m_s``/``_mm_h`` (None stays None;
    lists such as a_at convert element-wise).  Without a dry radius only the stress twins are
    added.  Also: fd_star (dimensionless) and its rate twins, tau_s, tau_h, stress_scale_pa,
    rate_scale_m_s, a_d_m, a_d_mm, rh0, rh (RH of mu0, mu).
    """
    w = scene.omega_ratio
    out = dict(result)
    out["fd_star"] = scene.fd_star
    factor = {"stress": scales.stress_scale(w)}
    out["stress_scale_pa"] = factor["stress"]
    if scales.a_d is not None:
        tau = scales.tau(w)
        factor.update(time=tau, length=scales.a_d, flux=scales.rate_scale(w))
        out.update(
            tau_s=tau, tau_h=tau / 3600.0, rate_scale_m_s=factor["flux"], a_d_m=scales.a_d, a_d_mm=scales.a_d * 1e3
        )
    out["rh0"] = rh_from_mu(scene.mu0, w)
    out["rh"] = rh_from_mu(scene.mu, w)
    items = list(result.items()) + [("fd_star", scene.fd_star)]
    for key, value in items:
        kind = "flux" if key == "fd_star" else _twin_kind(key)
        if kind is None or kind not in factor:
            continue
        for suffix, unit in LAB_UNITS[kind]:
            f = factor[kind] * unit if unit != 1.0 else factor[kind]  # SI twins: one multiplication
            conv = lambda x: None if x is None else x * f  # noqa: B023, E731
            out[key + suffix] = [conv(x) for x in value] if isinstance(value, (list, tuple)) else conv(value)
    return out
