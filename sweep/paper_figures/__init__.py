"""Paper figures drawn from per-step traces: ``python -m sweep.paper_figures KIND OUT``.

KIND:
  family       evaporation-limited drying (paper Fig. 6): free drying and nine F_d* 1e5..1e3,
               panels a(t), F_d(t), phi_s(t), max_r s_theta(t), crossover times dashed, inset F_d(0)
  powerlaw     early-time free swelling, a/a_0 - 1 against t on log-log axes with the fitted exponent
  quasistatic  the closed-form quasi-static model against the full model at F_d* = 1
  max_stress   OUT the converged max-stress result (its _paper twin beside it): prints the
               numbers of the max-stress figure (the Makefile runs both studies and draws it)
  drysize      dry-size appendix: equilibrium contributions against mu*, a_air against Omega_f/Omega_p
               for several RH with its Omega_f/Omega_p -> 0 limit, and their relative error
  mirror       normalised progress (a - a_0)/(a_eq - a_0) of swelling and drying, small pair
               mu* -5e3 <-> -4.3e3 against the large pair -5e3 <-> 0
  swelling_experiment     the paper's swelling-experiment model curve in lab units: a (mm) against
                          t (h) for a_d = 0.76 mm, inset a/a_d - 1 on log-log axes with its exponent
  drying_experiment       the paper's three evaporation-limited drying beads (F_d* = 50.8, 38.6,
                          48.2): a (mm) and F_d (mm/h) against t (h), crossover times marked
  free_drying_experiment  the same bead dried freely (app:freedrying): a/a_d against t (min), F_d
                          (mm/h) against t (s)
  swelling_maps  OUT a directory: stress_map_swelling.png (app:stressmap: sigma_mean and
               sigma_shear over log t and r, symlog colours, zero of sigma_mean dashed) and
               porosity_isolines.png (app:coreshell: r_phi(t), a(t), inset early times), both
               from one fields run of free swelling (scene_fields(scene, MAP_TIMES))
  schedule     our own figure: the stress-limited drying schedule at 100 kPa against the constant
               critical rate (drying rate, max_r s_theta, a over t in lab units; 0.76 mm bead)
  speedup      our own figure: its speedup and both drying times over the fracture stress

Each scene is solved once (run_scene with trace_rows: every accepted step of the finest grid;
swelling_maps: scene_fields).
Prints the numbers docs/figures.md records.

Modules: common (trace columns, one solve per scene), drying (family, quasistatic), swelling
(powerlaw), equilibrium (drysize, mirror), experiments (the three lab-unit figures), maps
(swelling_maps).  The names of every module are re-exported here.
"""

from __future__ import annotations

import sys

# every module's names, as sweep.paper_figures had them before the split (tests and docs use them)
from .common import *  # noqa: F403
from .drying import *  # noqa: F403
from .drying import family, max_stress_summary, quasistatic
from .equilibrium import *  # noqa: F403
from .equilibrium import drysize, mirror
from .experiments import *  # noqa: F403
from .experiments import drying_experiment, free_drying_experiment, swelling_experiment
from .maps import *  # noqa: F403
from .maps import swelling_maps
from .schedule import *  # noqa: F403
from .schedule import schedule, speedup
from .swelling import *  # noqa: F403
from .swelling import powerlaw

KINDS = {
    "family": family,
    "powerlaw": powerlaw,
    "quasistatic": quasistatic,
    "max_stress": max_stress_summary,
    "drysize": drysize,
    "mirror": mirror,
    "swelling_experiment": swelling_experiment,
    "drying_experiment": drying_experiment,
    "free_drying_experiment": free_drying_experiment,
    "schedule": schedule,
    "speedup": speedup,
    "swelling_maps": swelling_maps,
}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2 or argv[0] not in KINDS:
        print(
            f"python -m sweep.paper_figures: error: expected KIND OUT; KIND one of {', '.join(KINDS)}",
            file=sys.stderr,
        )
        return 2
    KINDS[argv[0]](argv[1])
    return 0
