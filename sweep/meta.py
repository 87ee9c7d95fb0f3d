"""Metadata of every output variable and coordinate, declared once.

Each entry gives CF ``units`` ("1" for dimensionless numbers; none for strings), a ``long_name``
that says what the quantity is (never its units: a dimensionless value's scale is added as
", scaled by <scale>", and its dimensional twin drops it), the paper's equation label (Bertrand
et al. 2016, labels as in its LaTeX source; physical quantities only, not bookkeeping or
numerics), an optional ``comment`` (fill values, caveats), ``flags`` for flag variables (CF
``flag_values``/``flag_meanings``) and the kind of dimensional twin (``stress`` -> ``<name>_pa``
in Pa, ``time`` -> ``<name>_s`` in s, ``length`` -> ``<name>_m`` in m, ``flux`` -> ``<name>_m_s``
in m s-1) written when a study gives dimensional scales.  ``sweep.pipeline.result`` and ``sweep.plot``
read nothing about a variable from anywhere else.

The entries are data: ``sweep/variables.toml``, one TOML table per group (``parameters``,
``observables``, ``bookkeeping``, ``scales``, ``critical``, ``fields``, ``coords``), read once at
import into the dicts of :class:`Var` below (PARAMETERS, OBSERVABLES, ...), and the typed results'
own fields (``results``: :func:`result_fields`).  What is derived from
other tables stays here: the flags of ``status`` (kernels/status.py) and the ``<field>_err`` entries
of the space-time fields.
"""

from __future__ import annotations

import functools
import math
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from kernels import status as _status
from solver.fields import FIELD_NAMES


@dataclass(frozen=True)
class Var:
    units: str  # CF units of the stored values ("1": dimensionless); ignored for strings
    long_name: str  # what it is: no units, no scale (see attrs_of)
    equation: str = ""  # paper label(s); "" for bookkeeping and numerics
    twin: str | None = None  # "stress" | "time" | "length" | "flux" | None
    dtype: str = "f8"  # "f8" | "i8" | "bool" | "str"
    scale: str = ""  # the scale of a dimensionless value without a twin (twins: from TWIN_SCALE)
    comment: str = ""
    flags: tuple = ()  # ((value, meaning), ...) of a flag variable


PAPER = (
    "M. Bertrand, J. Peixinho, S. Mukhopadhyay and C. W. MacMinn, "
    "Dynamics of swelling and drying in a spherical gel, Phys. Rev. Applied 6, 064010 (2016)"
)
GONG = (
    "J. P. Gong, Y. Katsuyama, T. Kurokawa and Y. Osada, Double-network hydrogels with "
    "extremely high mechanical strength, Adv. Mater. 15, 1155 (2003), doi:10.1002/adma.200304907"
)

# The permeability exponent's literature range 1.5-1.85: the three references of the paper's eq:permeability.
BETA_REFERENCES = (
    "beta = 1.5: M. Tokita and T. Tanaka, Friction coefficient of polymer networks of gels, J. Chem. Phys. 95, "
    "4613 (1991), doi:10.1063/1.461729\n"
    "beta = 1.85: C. A. Grattoni, H. H. Al-Sharji, C. Yang, A. H. Muggeridge and R. W. Zimmerman, Rheology and "
    "permeability of crosslinked polyacrylamide gel, J. Colloid Interface Sci. 240, 601 (2001), "
    "doi:10.1006/jcis.2001.7633\n"
    "beta = 1.75: M. Engelsberg and W. Barros Jr., Free-evolution kinetics in a high-swelling polymeric hydrogel, "
    "Phys. Rev. E 88, 062602 (2013), doi:10.1103/PhysRevE.88.062602"
)

STRESS_SCALE = "the stress scale kB T/Omega_p"
VARIABLES_TOML = Path(__file__).with_name("variables.toml")
_TABLES = tomllib.loads(VARIABLES_TOML.read_text(encoding="utf-8"))


@functools.cache
def result_fields(*groups: str) -> dict[str, tuple[str | None, str]]:
    """{field: (units, long_name)} of the typed results' own fields (sweep.results): the groups
    ``results.<group>`` of variables.toml in turn (a later one wins), units None for text."""
    out = {}
    for group in groups:
        out |= {name: (e.get("units"), e["long_name"]) for name, e in _TABLES["results"][group].items()}
    return out


def _table(group: str) -> dict[str, Var]:
    """One group of variables.toml as {name: Var}, in the file's order (flags as ((value, meaning), ...))."""
    return {
        name: Var(**(entry | {"flags": tuple(tuple(f) for f in entry.get("flags", ()))}))
        for name, entry in _TABLES[group].items()
    }


# Scene parameters (coordinates when swept, scalar coordinates when fixed).
PARAMETERS: dict[str, Var] = _table("parameters")

# Observables of run_scene, under their dataset names.
OBSERVABLES = _table("observables")

# Bookkeeping, always written.  run_scene key -> dataset name where they differ.
BOOKKEEPING = _table("bookkeeping")
BOOKKEEPING["status"] = replace(BOOKKEEPING["status"], flags=tuple((code, word) for code, word, _ in _status.ROWS))
RENAMED = {"status_code": "status", "cells": "cells_used", "method": "method_used", "grid": "grid_used"}
IGNORED_KEYS = ("status",)  # run_scene's status word: kept in flag_meanings of `status`

# Derived variables written with dimensional scales.
SCALES = _table("scales")
TWIN = {"stress": ("_pa", "Pa"), "time": ("_s", "s"), "length": ("_m", "m"), "flux": ("_m_s", "m s-1")}
TWIN_SCALE = {
    "stress": STRESS_SCALE,
    "time": "the poroelastic time tau",
    "length": "the dry radius a_d",
    "flux": "a_d/tau",
}
TWIN_EQUATION = {"time": "eq:tau", "stress": "eq:sigprime", "length": "", "flux": "eq:tau"}

# The critical drying rate of a fracture map (sweep.analysis.fracture).
CRITICAL = _table("critical")

# Space-time fields of one scene (sweep.analysis.fields), each but r with its error estimate.
FIELD_ERR_COMMENT = (
    "|fine - coarse| r/(r**2 - 1) of the ladder's two finest grids (r their cell ratio; the coarse "
    "field linearly interpolated in R), as solver.driver.a_at_ladder bounds a(t); near a sharp front "
    "the interpolation dominates and overstates it; absent on one grid (cells given)"
)
FIELDS = _table("fields")
for _name in (n for n in FIELD_NAMES if n != "r"):  # r is the coordinate: no _err
    _v = FIELDS[_name]
    FIELDS[_name + "_err"] = Var(_v.units, "error estimate of " + _name, twin=_v.twin, comment=FIELD_ERR_COMMENT)

COORDS = _table("coords")

# Status codes: one table for every solver and the sweep layer (kernels/status.py); the sweep layer
# itself assigns only STATUS_EXCEPTION (a scene that raised).
STATUS_EXCEPTION = _status.S_EXCEPTION
STATUS_WORDS = dict(_status.WORDS)

# Fields that differ between two otherwise identical runs (tests and comparisons drop them).
# critical_solves: the memo is process-wide, so a second in-process run of a study solves nothing
VOLATILE_VARS = ("wall_s", "critical_wall_s", "critical_solves")
VOLATILE_ATTRS = ("history", "creation_time", "date_created", "study_file", "executor", "critical_wall_s")

QUASI_STATIC_MAX = 2.0 / (3.0 * math.sqrt(3.0))  # app:QSmodel: max of (a**2-1)/a**3 at a = sqrt 3
BOLTZMANN = 1.380649e-23  # J/K, exact (SI 2019); studies may override kB (the paper uses 1.38e-23)


def _cf(v: Var, units: str, long_name: str, equation: str) -> dict:
    out = {} if v.dtype == "str" else {"units": units}
    out["long_name"] = long_name
    if equation:
        out["paper_equation"] = equation
    if v.comment:
        out["comment"] = v.comment
    if v.flags:
        # CF: flag_values of the variable's own type (a bool is stored as int8)
        out["flag_values"] = np.array([value for value, _ in v.flags], dtype="i1" if v.dtype == "bool" else "i8")
        out["flag_meanings"] = " ".join(word for _, word in v.flags)
    return out


def twin_base(name: str):
    """(base observable, twin kind) of a dimensional twin name such as ``t99_s``, else (None, None)."""
    for kind, (suffix, _) in TWIN.items():
        base = name[: -len(suffix)]
        if name.endswith(suffix) and base in OBSERVABLES and OBSERVABLES[base].twin == kind:
            return base, kind
        if name.endswith(suffix) and base in FIELDS and FIELDS[base].twin == kind:
            return base, kind
    return None, None


def attrs_of(name: str) -> dict:
    """CF attributes of a variable or coordinate, including dimensional twins (``*_pa``, ``*_s``, ``*_m``)."""
    for table in (PARAMETERS, OBSERVABLES, BOOKKEEPING, SCALES, COORDS, CRITICAL, FIELDS):
        if name in table:
            v = table[name]
            scale = TWIN_SCALE[v.twin] if v.twin else v.scale
            return _cf(v, v.units, v.long_name + (f", scaled by {scale}" if scale else ""), v.equation)
    base, kind = twin_base(name)
    if base is None:
        raise KeyError(f"no metadata declared for variable {name!r} (add it to sweep/meta.py)")
    v = OBSERVABLES[base] if base in OBSERVABLES else FIELDS[base]
    scale_eq = TWIN_EQUATION[kind]
    eq = v.equation
    if eq and scale_eq and scale_eq not in eq:
        eq = f"{eq}; {scale_eq}"
    return _cf(v, TWIN[kind][1], v.long_name, eq)
