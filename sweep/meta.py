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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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
# Free drying (F_d* = inf in a study) along an fd_star axis: a finite stand-in coordinate value
# (plain xarray plotting and CF tools refuse an infinite coordinate) flagged by `free_drying`.
FREE_DRYING_COMMENT = (
    "free drying (F_d* = inf in the study) is flagged by the coordinate free_drying; along an fd_star "
    "axis its fd_star value is a finite stand-in, the global attribute free_drying_fd_star (no F_d*: "
    "select with ds.isel(fd_star=ds.free_drying)); a fixed fd_star keeps the value inf"
)

# Scene parameters (coordinates when swept, scalar coordinates when fixed).
PARAMETERS: dict[str, Var] = {
    "mu0": Var("1", "initial ambient chemical potential mu*_0", "eq:mustar", scale=STRESS_SCALE),
    "mu": Var("1", "ambient chemical potential mu* from t = 0+", "eq:mustar", scale=STRESS_SCALE),
    "fd_star": Var(
        "1",
        "evaporation limit F_d* on the drying flux",
        "app:drying_constrained",
        scale="a_d/tau",
        comment=FREE_DRYING_COMMENT,
    ),
    "beta": Var("1", "permeability exponent beta in k = phi/(1-phi)**beta", "eq:permeability"),
    "omega_ratio": Var("1", "molecular volume ratio Omega_f/Omega_p", "eq:PiMix_nondim"),
    "alpha": Var("1", "Flory-Huggins polymer size parameter alpha", "eq:PiMix_nondim"),
    "chi": Var("1", "Flory-Huggins interaction parameter chi", "eq:PiMix_nondim"),
    "rtol": Var("1", "requested relative accuracy of max_s_theta, t_crossover and t99"),
    "cells": Var(
        "1", "number of grid cells requested", dtype="i8", comment="absent or -1: chosen by the grid ladder from rtol"
    ),
    "method": Var("", "time integration method requested", dtype="str"),
    "grid": Var("", "grid type requested", dtype="str"),
}

# Observables of run_scene, under their dataset names.
OBSERVABLES: dict[str, Var] = {
    "a0": Var("1", "initial radius a(0)", "Eqs. 29 (equilibrium with mu*_0)", twin="length"),
    "a_eq": Var("1", "equilibrium radius a_eq for mu*", "Eqs. 29 (equilibrium with mu*)", twin="length"),
    "a_final": Var("1", "radius a at the end of the run", "eq:J_to_u", twin="length"),
    "t_final": Var("1", "end time of the run", "eq:tau", twin="time"),
    "max_s_theta": Var(
        "1",
        "overall maximum over r and t of the azimuthal effective stress s_theta",
        "eq:sigprime; ss:fracture",
        twin="stress",
    ),
    "t_max_s_theta": Var("1", "time of the overall maximum of s_theta", "eq:sigprime; ss:fracture", twin="time"),
    "r_max_s_theta": Var(
        "1", "radius r where the overall maximum of s_theta occurs", "eq:sigprime; ss:fracture", twin="length"
    ),
    "t_crossover": Var(
        "1",
        "crossover time t_c at which drying stops being evaporation-limited",
        "app:drying_constrained",
        twin="time",
        comment="NaN: never evaporation-limited",
    ),
    "t50": Var("1", "time to complete 50% of the radius change a0 -> a_eq", "eq:tau", twin="time"),
    "t90": Var("1", "time to complete 90% of the radius change a0 -> a_eq", "eq:tau", twin="time"),
    "t99": Var("1", "time to complete 99% of the radius change a0 -> a_eq", "eq:tau", twin="time"),
    "a_at": Var("1", "radius a at the requested times", "eq:J_to_u", twin="length"),
    "a_at_err": Var(
        "1",
        "error bound of a_at",
        twin="length",
        comment="grid ladder (Richardson pair), time integration and, after the run settled, "
        "|a(t_final) - a_eq| (docs/numerics.md); on a single requested grid only where "
        "a_at = a_eq, else NaN",
    ),
    "max_at_surface": Var(
        "1",
        "whether the overall maximum of s_theta is at the surface r = a",
        "eq:sigprime; ss:fracture",
        dtype="i8",
        flags=((0, "interior"), (1, "surface")),
    ),
    "fd_initial": Var(
        "1",
        "drying flux F_d = -da/dt at the first step",
        "app:drying_constrained",
        twin="flux",
        comment="grid-dependent for free drying, where F_d ~ t**-0.5",
    ),
    "fd_max": Var("1", "maximum drying flux F_d over the run", "app:drying_constrained", twin="flux"),
    "max_s_theta_err": Var(
        "1",
        "error estimate of max_s_theta",
        twin="stress",
        comment='grid ladder (Richardson) plus the time-integration term (docs/numerics.md "Error estimates"); '
        "NaN without a ladder (cells given, grid = paper)",
    ),
    "t_crossover_err": Var(
        "1",
        "error estimate of t_crossover",
        twin="time",
        comment="grid ladder (Richardson) plus the time-integration term (docs/numerics.md); NaN without a ladder",
    ),
    "t99_err": Var(
        "1",
        "error estimate of t99",
        twin="time",
        comment="grid ladder (Richardson; the time-course ladder for fast drying) plus the time-integration "
        "term (docs/numerics.md); NaN without a ladder",
    ),
    "resolved": Var(
        "1",
        "whether the result meets the requested rtol",
        dtype="i8",
        flags=((-1, "no_error_estimate"), (0, "above_rtol_at_finest_grid"), (1, "met_rtol")),
        comment="-1: one grid as asked (cells given, grid = paper) or a failed scene; 0: the grid "
        "ladder stopped at its finest grid above rtol (values and *_err still given); "
        "the variable warnings says why per scene (docs/numerics.md)",
    ),
    "t_crossover_last": Var(
        "1",
        "last release of the evaporation limit",
        "app:drying_constrained",
        twin="time",
        comment="equals t_crossover unless the limit re-engaged",
    ),
    "recaps": Var(
        "1", "re-engagements of the evaporation limit after its first release", "app:drying_constrained", dtype="i8"
    ),
    "min_J": Var(
        "1", "smallest cell Jacobian J over every accepted state", "eq:J_to_phi", comment="> 1 by construction"
    ),
    "phi_s_crossover": Var(
        "1",
        "surface porosity phi_f at the crossover time t_c",
        "app:drying_constrained; eq:J_to_phi",
        comment="1 - 1/J_s of the surface state at the first release of the evaporation limit, "
        "on the finest grid (not extrapolated); the paper finds t_c where the surface "
        "porosity reaches its equilibrium value; NaN: never evaporation-limited",
    ),
}

# Bookkeeping, always written.  run_scene key -> dataset name where they differ.
BOOKKEEPING: dict[str, Var] = {
    "status": Var(
        "1",
        "scene status code",
        dtype="i8",
        comment="0 = ok; see flag_values/flag_meanings",
        flags=tuple((code, word) for code, word, _ in _status.ROWS),
    ),  # the one table, kernels/status.py
    "message": Var(
        "", "status message of the scene", dtype="str", comment="how the run ended, for every scene (ok ones too)"
    ),
    "warnings": Var(
        "", "accuracy warnings of the scene", dtype="str", comment="'; '-separated; empty exactly when resolved = 1"
    ),
    "wall_s": Var("s", "wall-clock time spent on the scene"),
    "steps": Var("1", "accepted time steps", dtype="i8"),
    "rhs_evals": Var("1", "right-hand-side evaluations", dtype="i8"),
    "rejected": Var("1", "rejected time steps", dtype="i8"),
    "grid_used": Var("", "grid type used", dtype="str"),
    "cells_used": Var("1", "number of grid cells used", dtype="i8"),
    "method_used": Var("", "time integration method used", dtype="str"),
}
RENAMED = {"status_code": "status", "cells": "cells_used", "method": "method_used", "grid": "grid_used"}
IGNORED_KEYS = ("status",)  # run_scene's status word: kept in flag_meanings of `status`

# Derived variables written with dimensional scales.
SCALES: dict[str, Var] = {
    "stress_scale": Var("Pa", "stress scale kB T/Omega_p", "eq:sigprime", comment="= kB T omega_ratio/Omega_f"),
    "tau": Var("s", "poroelastic time scale tau", "eq:tau", comment="= eta a_d**2 Omega_p/(k0 kB T)"),
}
TWIN = {"stress": ("_pa", "Pa"), "time": ("_s", "s"), "length": ("_m", "m"), "flux": ("_m_s", "m s-1")}
TWIN_SCALE = {
    "stress": STRESS_SCALE,
    "time": "the poroelastic time tau",
    "length": "the dry radius a_d",
    "flux": "a_d/tau",
}
TWIN_EQUATION = {"time": "eq:tau", "stress": "eq:sigprime", "length": "", "flux": "eq:tau"}

# The critical drying rate of a fracture map (sweep.analysis.fracture, by sweep.analysis.critical.critical_rate) over
# the study's axes other than fd_star and the coordinate fracture_stress.
CRITICAL_COMMENT = (
    "the largest solved F_d* whose max_s_theta is below the fracture stress, by bracketed root "
    "finding on log F_d* (sweep.analysis.critical.critical_rate at the study's rtol), not interpolated "
    "between grid points; NaN unless critical_verdict is critical"
)
CRITICAL_ERR_COMMENT = (
    "the scene's max_s_theta error estimate through the local slope d max_s_theta/d ln F_d*, "
    "plus the final bracket width; NaN without an error estimate (cells given) or unless "
    "critical_verdict is critical"
)
CRITICAL: dict[str, Var] = {
    "fracture_stress": Var(
        "Pa",
        "fracture stress of the gel",
        "ss:fracture",
        comment="the study's [fracture] stresses_pa (source: global attribute fracture_source)",
    ),
    "critical_fd_star": Var(
        "1",
        "critical evaporation limit F_d*, below which the overall maximum of s_theta stays below the fracture stress",
        "ss:fracture; app:drying_constrained",
        scale=TWIN_SCALE["flux"],
        comment=CRITICAL_COMMENT,
    ),
    "critical_fd_star_err": Var(
        "1", "error estimate of critical_fd_star", scale=TWIN_SCALE["flux"], comment=CRITICAL_ERR_COMMENT
    ),
    "critical_rate_m_s": Var(
        "m s-1",
        "critical drying rate, below which the overall maximum of s_theta stays below the fracture stress",
        "ss:fracture; eq:tau",
        comment="critical_fd_star a_d/tau; " + CRITICAL_COMMENT,
    ),
    "critical_rate_m_s_err": Var("m s-1", "error estimate of critical_rate_m_s", comment=CRITICAL_ERR_COMMENT),
    "critical_rate_mm_h": Var(
        "mm h-1",
        "critical drying rate, below which the overall maximum of s_theta stays below the fracture stress",
        "ss:fracture; eq:tau",
        comment="critical_rate_m_s in lab units (x 3.6e6)",
    ),
    "critical_rate_mm_h_err": Var("mm h-1", "error estimate of critical_rate_mm_h", comment=CRITICAL_ERR_COMMENT),
    "critical_verdict": Var(
        "1",
        "verdict of the critical drying-rate search",
        "ss:fracture",
        dtype="i8",
        flags=((0, "critical"), (1, "cracks-at-any-rate"), (2, "never-cracks"), (3, "failed")),
        comment="critical: a critical rate exists; cracks-at-any-rate: the fracture stress is at "
        "or below the quasi-static maximum; never-cracks: at or above the free-drying "
        "maximum; failed: a scene failed or no bracket (critical_message says which)",
    ),
    "critical_t99": Var(
        "1",
        "time to complete 99% of the radius change when drying at the critical evaporation limit",
        "eq:tau; ss:fracture",
        scale=TWIN_SCALE["time"],
        comment="t99 of the scene at critical_fd_star: the shortest drying that stays below the "
        "fracture stress; NaN unless critical_verdict is critical",
    ),
    "critical_t99_err": Var(
        "1",
        "error estimate of critical_t99",
        scale=TWIN_SCALE["time"],
        comment="Richardson, from the grid ladder of that scene; NaN without a ladder",
    ),
    "critical_t99_s": Var(
        "s",
        "time to complete 99% of the radius change when drying at the critical evaporation limit",
        "eq:tau; ss:fracture",
        comment="critical_t99 tau",
    ),
    "critical_t99_h": Var(
        "h",
        "time to complete 99% of the radius change when drying at the critical evaporation limit",
        "eq:tau; ss:fracture",
        comment="critical_t99_s in hours",
    ),
    "critical_message": Var("", "message of the critical drying-rate search", dtype="str"),
    "critical_solves": Var(
        "1",
        "scene solves of the critical drying-rate search beyond the memo",
        dtype="i8",
        comment="the grid's scenes seed the memo; 0 when every scene asked for was already solved",
    ),
    "critical_wall_s": Var("s", "wall-clock time spent on the critical drying-rate search"),
    "quasi_static_max_s_theta": Var(
        "1",
        "quasi-static limit (F_d* -> 0) of the overall maximum of s_theta",
        "app:QSmodel; ss:fracture",
        scale=STRESS_SCALE,
        comment="closed form; fracture stresses at or below it crack at any drying rate",
    ),
    "quasi_static_max_s_theta_pa": Var(
        "Pa",
        "quasi-static limit (F_d* -> 0) of the overall maximum of s_theta",
        "app:QSmodel; ss:fracture; eq:sigprime",
    ),
}

# Space-time fields of one scene (sweep.analysis.fields: gelsweep fields), on (time, R) unless said.
# R: the dry (Lagrangian) radius, cell centres then the surface R = 1.
FIELD_ERR_COMMENT = (
    "|fine - coarse| r/(r**2 - 1) of the ladder's two finest grids (r their cell ratio; the coarse "
    "field linearly interpolated in R), as solver.driver.a_at_ladder bounds a(t); near a sharp front "
    "the interpolation dominates and overstates it; absent on one grid (cells given)"
)
FIELDS: dict[str, Var] = {
    "R": Var("1", "dry (Lagrangian) radius of the cell centres and the surface", "app:Lagrangian", twin="length"),
    "R_face": Var("1", "dry (Lagrangian) radius of the cell faces", "app:Lagrangian", twin="length"),
    "t_step": Var("1", "time of an accepted time step", "eq:tau", twin="time"),
    "level": Var("1", "porosity level of an isoline", "eq:J_to_phi"),
    "r": Var("1", "current radius r of the material point R", "eq:J_to_u", twin="length"),
    "r_face": Var("1", "current radius of the cell faces", "eq:J_to_u", twin="length"),
    "J": Var("1", "local volume ratio J = lam_r lam_theta**2", "eq:J_to_u"),
    "phi_f": Var("1", "porosity phi_f = 1 - 1/J", "eq:J_to_phi"),
    "u_s": Var("1", "solid displacement u_s = r - R", "eq:J_to_u", twin="length"),
    "s_r": Var("1", "radial effective stress s_r", "eq:sigprime", twin="stress"),
    "s_theta": Var("1", "azimuthal effective stress s_theta", "eq:sigprime", twin="stress"),
    "p": Var("1", "pore pressure p", "eq:pdef", twin="stress"),
    "mu_f": Var("1", "chemical potential of the fluid mu_f = p - Pi", "eq:pdef", twin="stress"),
    "Pi": Var("1", "osmotic pressure Pi(J)", "eq:PiMix_nondim", twin="stress"),
    "sigma_r": Var(
        "1",
        "radial total stress sigma_r = s_r - p",
        "eq:sigdef; eq:equilibrium",
        twin="stress",
        comment="from sigma_r(a) = 0 by the scheme's trapezoid of 2 (s_r - s_theta)/r in ln r",
    ),
    "sigma_theta": Var("1", "azimuthal total stress sigma_theta = s_theta - p", "eq:sigdef", twin="stress"),
    "sigma_mean": Var("1", "mean total stress (sigma_r + sigma_theta)/2", "app:stressmap", twin="stress"),
    "sigma_shear": Var("1", "shear stress |sigma_r - sigma_theta|/2", "app:stressmap", twin="stress"),
    "F_d_at": Var(
        "1", "drying flux F_d = -da/dt at the field times (finest grid)", "app:drying_constrained", twin="flux"
    ),
    "capped_at": Var(
        "1",
        "whether the evaporation limit binds at the field times",
        "app:drying_constrained",
        dtype="i8",
        flags=((0, "free"), (1, "evaporation_limited")),
    ),
    # along t_step: every accepted step of the finest grid
    "a": Var("1", "outer radius a", "eq:J_to_u", twin="length"),
    "F_d": Var("1", "drying flux F_d = -da/dt", "app:drying_constrained", twin="flux"),
    "phi_s": Var("1", "porosity at the surface phi_f(a, t)", "eq:J_to_phi"),
    "max_r_s_theta": Var(
        "1",
        "maximum over r of the azimuthal effective stress (the surface counts)",
        "eq:sigprime; ss:fracture",
        twin="stress",
    ),
    "mu_s": Var(
        "1",
        "chemical potential at the surface (mu* or mu_d > mu* while evaporation-limited)",
        "eq:mustar; app:drying_constrained",
        twin="stress",
    ),
    "capped": Var(
        "1",
        "whether the evaporation limit binds at the step",
        "app:drying_constrained",
        dtype="i8",
        flags=((0, "free"), (1, "evaporation_limited")),
    ),
    # derived views
    "r_phi": Var(
        "1",
        "current radius of the porosity isoline phi_f = level",
        "eq:J_to_phi; app:coreshell",
        twin="length",
        comment="outermost crossing, linear in R between points; NaN where the level is not crossed",
    ),
    "a_core": Var(
        "1",
        "radius of the core-shell interface (or drying front)",
        "app:coreshell",
        twin="length",
        comment="the porosity isoline (phi_0 + phi_eq)/2, outermost crossing; NaN where "
        "not crossed; the paper thresholds a shadowgraph (app:coreshell)",
    ),
}
for _name in (n for n in FIELD_NAMES if n != "r"):  # r is the coordinate: no _err
    _v = FIELDS[_name]
    FIELDS[_name + "_err"] = Var(_v.units, "error estimate of " + _name, twin=_v.twin, comment=FIELD_ERR_COMMENT)

COORDS: dict[str, Var] = {
    "time": Var("1", "requested output time", "eq:tau", scale=TWIN_SCALE["time"]),
    "free_drying": Var(
        "1",
        "free drying (no evaporation limit, F_d* = inf)",
        "app:freedrying",
        dtype="bool",
        flags=((0, "evaporation_limited"), (1, "free_drying")),
    ),
}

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
