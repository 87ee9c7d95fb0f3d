"""Metadata of every output variable and coordinate, declared once.

Each entry gives CF ``units`` ("1" for dimensionless), a ``long_name``, the paper's equation
label (Bertrand et al. 2016, labels as in its LaTeX source) and the kind of dimensional twin
(``stress`` -> ``<name>_pa`` in Pa, ``time`` -> ``<name>_s`` in s, ``length`` -> ``<name>_m`` in m)
written when a study gives dimensional scales.  ``sweep.result`` and ``sweep.plot`` read
nothing about a variable from anywhere else.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Var:
    units: str
    long_name: str
    equation: str
    twin: str | None = None      # "stress" | "time" | "length" | None
    dtype: str = "f8"            # "f8" | "i8" | "str"


PAPER = (
    "M. Bertrand, J. Peixinho, S. Mukhopadhyay and C. W. MacMinn, "
    "Dynamics of swelling and drying in a spherical gel, Phys. Rev. Applied 6, 064010 (2016)"
)
GONG = (
    "J. P. Gong, Y. Katsuyama, T. Kurokawa and Y. Osada, Double-network hydrogels with "
    "extremely high mechanical strength, Adv. Mater. 15, 1155 (2003), doi:10.1002/adma.200304907"
)

# Scene parameters (coordinates when swept, scalar coordinates when fixed).
PARAMETERS: dict[str, Var] = {
    "mu0": Var("1", "initial ambient chemical potential mu*_0 (stress scale kB T/Omega_p)", "eq:mustar"),
    "mu": Var("1", "ambient chemical potential mu* from t = 0+ (stress scale kB T/Omega_p)", "eq:mustar"),
    "fd_star": Var("1", "evaporation limit on the drying flux F_d* (inf = free drying)",
                   "app:drying_constrained"),
    "beta": Var("1", "permeability exponent beta in k = phi/(1-phi)**beta", "eq:permeability"),
    "omega_ratio": Var("1", "molecular volume ratio Omega_f/Omega_p", "eq:PiMix_nondim"),
    "alpha": Var("1", "Flory-Huggins polymer size parameter alpha", "eq:PiMix_nondim"),
    "chi": Var("1", "Flory-Huggins interaction parameter chi", "eq:PiMix_nondim"),
    "rtol": Var("1", "requested relative accuracy of max_s_theta and t_crossover", "app:Numerics"),
    "cells": Var("1", "number of grid cells requested", "app:Numerics", dtype="i8"),
    "method": Var("1", "time integration method requested", "app:Numerics", dtype="str"),
    "grid": Var("1", "grid type requested", "app:Numerics", dtype="str"),
}

# Observables of run_scene, under their dataset names.
OBSERVABLES: dict[str, Var] = {
    "a0": Var("1", "initial radius a(0)/a_d", "Eqs. 29 (equilibrium with mu*_0)", twin="length"),
    "a_eq": Var("1", "equilibrium radius a_eq/a_d for mu*", "Eqs. 29 (equilibrium with mu*)", twin="length"),
    "a_final": Var("1", "radius a/a_d at the end of the run", "eq:J_to_u", twin="length"),
    "t_final": Var("1", "end time of the run (units of tau)", "eq:tau", twin="time"),
    "max_s_theta": Var("1", "overall maximum over r and t of the azimuthal effective stress s_theta",
                       "eq:sigprime; ss:fracture", twin="stress"),
    "t_max_s_theta": Var("1", "time of the overall maximum of s_theta (units of tau)",
                         "eq:sigprime; ss:fracture", twin="time"),
    "r_max_s_theta": Var("1", "radius r/a_d where the overall maximum of s_theta occurs",
                         "eq:sigprime; ss:fracture", twin="length"),
    "t_crossover": Var("1", "crossover time t_c at which drying stops being evaporation-limited "
                       "(NaN: never limited; units of tau)", "app:drying_constrained", twin="time"),
    "t50": Var("1", "time to complete 50% of the radius change a0 -> a_eq (units of tau)", "eq:tau", twin="time"),
    "t90": Var("1", "time to complete 90% of the radius change a0 -> a_eq (units of tau)", "eq:tau", twin="time"),
    "t99": Var("1", "time to complete 99% of the radius change a0 -> a_eq (units of tau)", "eq:tau", twin="time"),
    "a_at": Var("1", "radius a/a_d at the requested times", "eq:J_to_u", twin="length"),
    "a_at_err": Var("1", "error bound of a_at (grid ladder, time integration and, after the run settled, "
                    "|a(t_final) - a_eq|; on a single requested grid only where a_at = a_eq, else NaN)",
                    "eq:J_to_u; docs/numerics.md", twin="length"),
    "max_at_surface": Var("1", "1 if the overall maximum of s_theta is at the surface r = a, else 0",
                          "eq:sigprime; ss:fracture", dtype="i8"),
    "fd_initial": Var("1", "drying flux F_d = -da/dt at the first step (units of a_d/tau; grid-dependent "
                      "for free drying, where F_d ~ t**-0.5)", "app:drying_constrained", twin="flux"),
    "fd_max": Var("1", "maximum drying flux F_d over the run (units of a_d/tau)", "app:drying_constrained",
                  twin="flux"),
    "max_s_theta_err": Var("1", "error estimate of max_s_theta from the grid ladder (Richardson; NaN on a "
                           "single requested grid)", "eq:sigprime; docs/numerics.md", twin="stress"),
    "t_crossover_err": Var("1", "error estimate of t_crossover from the grid ladder (units of tau)",
                           "app:drying_constrained; docs/numerics.md", twin="time"),
    "t99_err": Var("1", "error estimate of t99 from the grid ladder (Richardson; the time-course ladder "
                   "for fast drying; units of tau)", "eq:tau; docs/numerics.md", twin="time"),
    "resolved": Var("1", "1: the grid ladder met rtol; 0: it stopped at its finest grid above rtol "
                    "(see the *_err estimates); -1: single requested grid, no estimate", "docs/numerics.md",
                    dtype="i8"),
    "t_crossover_last": Var("1", "last release of the evaporation limit (equals t_crossover unless it re-engaged; "
                            "units of tau)", "app:drying_constrained", twin="time"),
    "recaps": Var("1", "re-engagements of the evaporation limit after its first release", "app:drying_constrained",
                  dtype="i8"),
    "min_J": Var("1", "smallest cell Jacobian J over every accepted state (> 1 by construction)", "eq:J_to_phi"),
}

# Bookkeeping, always written.  run_scene key -> dataset name where they differ.
BOOKKEEPING: dict[str, Var] = {
    "status": Var("1", "scene status code (0 = ok; see flag_values/flag_meanings)", "", dtype="i8"),
    "message": Var("1", "scene status message (empty when ok)", "", dtype="str"),
    "wall_s": Var("s", "wall-clock time spent on the scene", ""),
    "steps": Var("1", "accepted time steps", "app:Numerics", dtype="i8"),
    "rhs_evals": Var("1", "right-hand-side evaluations", "app:Numerics", dtype="i8"),
    "rejected": Var("1", "rejected time steps", "app:Numerics", dtype="i8"),
    "grid_used": Var("1", "grid type used", "app:Numerics", dtype="str"),
    "cells_used": Var("1", "number of grid cells used", "app:Numerics", dtype="i8"),
    "method_used": Var("1", "time integration method used", "app:Numerics", dtype="str"),
}
RENAMED = {"status_code": "status", "cells": "cells_used", "method": "method_used", "grid": "grid_used"}
IGNORED_KEYS = ("status",)  # run_scene's status word: kept in flag_meanings of `status`

# Derived variables written with dimensional scales.
SCALES: dict[str, Var] = {
    "stress_scale": Var("Pa", "stress scale kB T/Omega_p = kB T omega_ratio/Omega_f", "eq:sigprime"),
    "tau": Var("s", "poroelastic time scale tau = eta a_d**2 Omega_p/(k0 kB T)", "eq:tau"),
}
TWIN = {"stress": ("_pa", "Pa"), "time": ("_s", "s"), "length": ("_m", "m"), "flux": ("_m_s", "m s-1")}

COORDS: dict[str, Var] = {
    "time": Var("1", "requested output time (units of tau)", "eq:tau"),
}

# Status codes the sweep layer itself assigns (run_scene's own codes are >= 0).
STATUS_EXCEPTION = -1
STATUS_WORDS = {0: "ok", STATUS_EXCEPTION: "exception"}

# Fields that differ between two otherwise identical runs (tests and comparisons drop them).
VOLATILE_VARS = ("wall_s",)
VOLATILE_ATTRS = ("history", "creation_time", "date_created", "study_file", "executor")

QUASI_STATIC_MAX = 2.0 / (3.0 * math.sqrt(3.0))   # app:QSmodel: max of (a**2-1)/a**3 at a = sqrt 3
BOLTZMANN = 1.380649e-23   # J/K, exact (SI 2019); studies may override kB (the paper uses 1.38e-23)


def attrs_of(name: str) -> dict:
    """CF attributes of a variable or coordinate, including dimensional twins (``*_pa``, ``*_s``, ``*_m``)."""
    for table in (PARAMETERS, OBSERVABLES, BOOKKEEPING, SCALES, COORDS):
        if name in table:
            v = table[name]
            break
    else:
        for kind, (suffix, units) in TWIN.items():
            base = name[: -len(suffix)]
            if name.endswith(suffix) and base in OBSERVABLES and OBSERVABLES[base].twin == kind:
                v = OBSERVABLES[base]
                ln = v.long_name.replace(" (units of tau)", "").replace(" (units of a_d/tau)", "")
                out = {"units": units, "long_name": f"{ln} [{units}]"}
                scale = {"time": "eq:tau", "stress": "eq:sigprime", "length": "", "flux": "eq:tau"}[kind]
                eq = v.equation if (not scale or scale in v.equation) else f"{v.equation}; {scale}"
                out["paper_equation"] = eq
                return out
        raise KeyError(f"no metadata declared for variable {name!r} (add it to sweep/meta.py)")
    out = {"units": v.units, "long_name": v.long_name}
    if v.equation:
        out["paper_equation"] = v.equation
    return out
