"""What the benchmark measures, against what, and within which budgets.

Plain constants, each with its reason.  ``SCENES`` and the reference settings are part of the
cache key of docs/bench_reference.json (bench.reference): changing one of them, or its repr,
recomputes that scene's reference (~15 min for all ten).
"""

from __future__ import annotations

import math
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"
REF_PATH = DOCS / "bench_reference.json"
RUNS_PATH = DOCS / "bench_runs.json"
INF = math.inf

# name: (Scene keyword arguments, times for a(t)); times ~ (t50/5, t50, t90) of each scene.
# The repr of the tuple is the cache key's scene part: keep it a plain (dict, tuple).
SCENES = {
    "dry_1e1": (dict(fd_star=1e1), (0.05, 0.2, 0.4)),
    "dry_1e2": (dict(fd_star=1e2), (5e-3, 2e-2, 4e-2)),
    "dry_1e3": (dict(fd_star=1e3), (5e-4, 2e-3, 4e-3)),
    "dry_1e4": (dict(fd_star=1e4), (5e-5, 2e-4, 4e-4)),
    "dry_1e5": (dict(fd_star=1e5), (5e-6, 2e-5, 8e-5)),
    "dry_1e6": (dict(fd_star=1e6), (2e-6, 1e-5, 6e-5)),
    "dry_inf": (dict(fd_star=INF), (2e-6, 1e-5, 6e-5)),
    "swell": (dict(mu0=-5e3, mu=0.0), (4e-4, 2e-3, 1e-2)),
    "small_swell": (dict(mu0=-5e3, mu=-4.3e3), (1e-6, 6e-6, 4e-5)),
    "small_dry": (dict(mu0=-4.3e3, mu=-5e3), (1e-6, 6e-6, 3e-5)),
}
# The coverage set (bench.coverage): the benchmark scenes and these, each with a reference of its own,
# across material (beta, chi, alpha, omega_ratio), direction (drying, swelling, both small pairs) and
# F_d* 1e0..1e7; times for a(t) ~ (t50/5, t50, t90) of each scene (from a coarse run).
COVERAGE_EXTRA = {
    "dry_1e0": (dict(fd_star=1e0), (0.5, 2.0, 4.0)),
    "dry_5e1": (dict(fd_star=50.8), (0.01, 0.04, 0.08)),
    "dry_3e2": (dict(fd_star=3e2), (1.7e-3, 6.7e-3, 1.3e-2)),
    "dry_3e3": (dict(fd_star=3e3), (1.7e-4, 6.7e-4, 1.3e-3)),
    "dry_3e4": (dict(fd_star=3e4), (1.7e-5, 6.7e-5, 1.3e-4)),
    "dry_3e5": (dict(fd_star=3e5), (3e-6, 1.5e-5, 7e-5)),
    "dry_1e7": (dict(fd_star=1e7), (2e-6, 1e-5, 6e-5)),
    "beta1_1e2": (dict(fd_star=1e2, beta=1.0), (5e-3, 2e-2, 4e-2)),
    "beta1_1e4": (dict(fd_star=1e4, beta=1.0), (5e-5, 2e-4, 4e-4)),
    "beta2_1e3": (dict(fd_star=1e3, beta=2.0), (5e-4, 2e-3, 4e-3)),
    "beta25_1e4": (dict(fd_star=1e4, beta=2.5), (5e-5, 2e-4, 4e-4)),
    "beta185_3e5": (dict(fd_star=3e5, beta=1.85), (3e-6, 1.5e-5, 7e-5)),
    "chi0_3e5": (dict(fd_star=3e5, chi=0.0), (2e-6, 1e-5, 5e-5)),
    "beta2_2e5": (dict(fd_star=2e5, beta=2.0), (2.5e-6, 1.2e-5, 5e-5)),
    "chi0_1e1": (dict(fd_star=1e1, chi=0.0), (0.05, 0.2, 0.4)),
    "chi0_1e3": (dict(fd_star=1e3, chi=0.0), (5e-4, 2e-3, 4e-3)),
    "chi0_1e5": (dict(fd_star=1e5, chi=0.0), (5e-6, 2e-5, 8e-5)),
    "chi02_1e4": (dict(fd_star=1e4, chi=0.2), (5e-5, 2e-4, 4e-4)),
    "alpha100_1e4": (dict(fd_star=1e4, alpha=100.0), (5e-5, 2e-4, 4e-4)),
    "alpha1000_1e3": (dict(fd_star=1e3, alpha=1000.0), (5e-4, 2e-3, 4e-3)),
    "w5e-5_1e3": (dict(fd_star=1e3, omega_ratio=5e-5), (5e-4, 2e-3, 4e-3)),
    "w109_5e1": (dict(fd_star=50.8, omega_ratio=1.09e-4), (0.01, 0.04, 0.08)),
    "w5e-4_1e4": (dict(fd_star=1e4, omega_ratio=5e-4), (5e-5, 2e-4, 4e-4)),
    "dry_inf_b2": (dict(fd_star=INF, beta=2.0), (2e-6, 1e-5, 6e-5)),
    "dry_2e4_1e4": (dict(mu=-2e4, fd_star=1e4), (5e-5, 2e-4, 4e-4)),
    "part_dry_1e4": (dict(mu0=-1e3, fd_star=1e4), (5e-5, 2e-4, 4e-4)),
    "swell_b2": (dict(mu0=-5e3, mu=0.0, beta=2.0), (4e-4, 2e-3, 1e-2)),
    "swell_chi0": (dict(mu0=-5e3, mu=0.0, chi=0.0), (4e-4, 2e-3, 1e-2)),
    "swell_2e4": (dict(mu0=-2e4, mu=0.0), (4e-4, 2e-3, 1e-2)),
    "swell_a1000": (dict(mu0=-5e3, mu=0.0, alpha=1000.0), (4e-4, 2e-3, 1e-2)),
    "swell_w5e-4": (dict(mu0=-5e3, mu=0.0, omega_ratio=5e-4), (4e-4, 2e-3, 1e-2)),
    "small_swell_b2": (dict(mu0=-5e3, mu=-4.3e3, beta=2.0), (1e-6, 6e-6, 4e-5)),
    "small_swell_chi0": (dict(mu0=-5e3, mu=-4.3e3, chi=0.0), (1e-6, 6e-6, 4e-5)),
    "small_dry_1e3": (dict(mu0=-4.3e3, mu=-5e3, fd_star=1e3), (1e-6, 6e-6, 3e-5)),
}
# every scene with a reference: the benchmark's and the coverage set's
REF_SCENES = {**SCENES, **COVERAGE_EXTRA}
# The coverage cases (scene, cells, rtol): every reference scene on the default ladder at the three
# rtol, and fixed grids (cells given: only a(t) after t_final has an estimate there).
COVERAGE_RTOLS = (1e-2, 1e-3, 1e-4)
COVERAGE_FIXED = (("dry_1e3", 100, 1e-3), ("dry_1e4", 100, 1e-3), ("swell", 100, 1e-3), ("small_dry", 50, 1e-4))
COVERAGE_CASES = tuple((n, None, t) for n in REF_SCENES for t in COVERAGE_RTOLS) + COVERAGE_FIXED
# Calibration scenes: the constants of solver.policy's time term were set on these (the benchmark's
# ten), and scenes whose misses in an earlier pass shaped the model (swell_2e4, swell_a1000:
# free swelling's t99 at rtol 1e-2 -> the free regime's tighter tolerance; small_dry_1e3: a limit
# that releases before t50 -> that regime too; dry_3e5: max_s_theta at rtol 1e-2 on a
# pre-asymptotic pair -> solver.policy.order2_rtol's any-order grid term, with chi0_3e5 and
# beta2_2e5 added as held-out scenes of its regime); the others are held out (not used to set
# anything).
CALIBRATION_SCENES = (
    "dry_1e1",
    "dry_1e2",
    "dry_1e3",
    "dry_1e4",
    "dry_1e5",
    "dry_1e6",
    "dry_inf",
    "swell",
    "small_swell",
    "small_dry",
    "swell_2e4",
    "swell_a1000",
    "small_dry_1e3",
    "dry_3e5",
)
QUICK_SCENES = ("dry_1e3", "dry_1e4", "small_swell")
# The speed target (>= 10x the peer, aim 30x) is stated for F_d* 1e3..1e5.
HEADLINE_SCENES = ("dry_1e3", "dry_1e4", "dry_1e5")

# ----------------------------------------------------------------------------- reference
# The scalar observables a reference records (and a(t) at the scene's times); t50/t90/t_max for
# the coverage of every reported error (bench.coverage).
REF_KEYS = ("max_s_theta", "t_max_s_theta", "t_crossover", "t50", "t90", "t99")
REF_SETTINGS = dict(
    levels=(200, 400, 800),
    rtol=1e-10,
    atol_over_rtol=1e-3,
    grid="clustered",
    settle=1e-5,
    keys=REF_KEYS,
)
# Scenes whose three reference levels must be finer (the observed order at 200/400/800 was 1.3-1.7:
# not yet asymptotic; the default ladder itself goes to 1408 cells there).
REF_LEVELS = {
    "dry_1e6": (400, 800, 1600),
    "dry_3e5": (300, 600, 1200),
    "beta185_3e5": (300, 600, 1200),
    "chi0_3e5": (300, 600, 1200),
    "beta2_2e5": (300, 600, 1200),
}
# Scenes whose max_s_theta and t_crossover come from the skin grid (kernels.grid.skin_faces, r_skin
# of solver.resolution.skin_radius): on the clustered grid they converge at order ~1.3 up to 3200 cells
# at F_d* = 1e6 (the last session's check: reference uncertain to ~7e-4), on the skin grid at ~2.
REF_SKIN = {
    "dry_1e6": (400, 800, 1600),
    "dry_1e7": (200, 400, 800),  # coarser than dry_1e6 (400..1600: ~1 h); its uncertainty u_ref says how far
    "dry_3e5": (300, 600, 1200),
    "beta185_3e5": (300, 600, 1200),
    "chi0_3e5": (300, 600, 1200),
    "beta2_2e5": (300, 600, 1200),
}
# --quick without a cached full reference: cheap enough for a few minutes, not a yardstick for 1e-3.
QUICK_REF_SETTINGS = dict(
    levels=(100, 200, 400), rtol=1e-9, atol_over_rtol=1e-3, grid="clustered", settle=1e-5, keys=REF_KEYS
)
# The kernel sources that define the model: their hash is the cache key's code part.
REF_SOURCES = (
    "kernels/fv.py",
    "kernels/laws.py",
    "kernels/grid.py",
    "kernels/observe.py",
    "kernels/reference.py",
    "kernels/vecmath.py",
    "kernels/state.py",
    "solver/schemes.py",
)

# ----------------------------------------------------------------------------- ladders
CELLS = (50, 100, 200, 400)
AUTO_RTOLS = (1e-2, 1e-3, 1e-4)
LADDERS = {  # methods of sweep.scene.METHODS without a ladder here get DEFAULT_LADDER
    "rosenbrock": [(c, t) for c in CELLS for t in (1e-2, 1e-3, 1e-4, 1e-5)],
    # RKC2 costs ~N^2 (stages ~ sqrt(rho) ~ N): at 400 cells one run takes 1-50 s (measured: dry_1e1 50 s,
    # dry_1e6 20 s, dry_inf 19 s at rtol 1e-2) against 0.01-0.5 s for rosenbrock on the same grid with the
    # same spatial error, and rtol 1e-5 adds 3x more; those entries are dominated and not run.
    # rtol 1e-4 only shrinks a time error already below the grid error at these cells: dominated, not run.
    "rkc": [(c, t) for c in (50, 100, 200) for t in (1e-2, 1e-3)],
    # the DEFAULT Scene(rtol=R): cells=None (grid ladder + Richardson), method auto, solver's own step budget
    "auto": [(None, t) for t in AUTO_RTOLS],
    "ros2": [(c, t) for c in CELLS for t in (1e-2, 1e-3, 1e-4)],
    "explicit": [(c, 1e-3) for c in (25, 50, 100)],
    "scipy-bdf": [(c, t) for c in CELLS for t in (1e-3, 1e-4, 1e-5, 1e-6)],
}
DEFAULT_LADDER = [(c, t) for c in CELLS for t in (1e-2, 1e-3, 1e-4, 1e-5)]
QUICK_DEFAULT_LADDER = [(c, t) for c in (50, 100) for t in (1e-2, 1e-3, 1e-4)]
QUICK_LADDERS = {
    "rosenbrock": [(c, t) for c in (50, 100) for t in (1e-2, 1e-3, 1e-4)],
    "rkc": [(c, t) for c in (50, 100) for t in (1e-2, 1e-3)],
    "auto": [(None, t) for t in (1e-2, 1e-3)],
    "explicit": [(50, 1e-3)],
    "scipy-bdf": [(c, t) for c in (50, 100) for t in (1e-4, 1e-5)],
}

# ----------------------------------------------------------------------------- budgets and target
# Per-run budgets: fixed-grid compiled runs get a step budget (bench.runs.run_budgeted; the default
# runs keep the solver's own), the SciPy peer a wall-time budget; a run that exhausts it is recorded
# with status "budget", never timed as a success.  In the 2026-12-14 20:21 run only the explicit
# baseline exhausted the 60,000 steps (26 of its 30 runs); the most steps any other compiled run took
# was 14,087 (ros2, dry_inf, 400 cells).
STEP_BUDGET = 60_000
PEER_WALL_BUDGET = 30.0
TARGET = 1e-3  # the accuracy the issue asks for on max_s_theta and t_crossover

# ----------------------------------------------------------------------------- cold compile A/B
# The cold compile of the default build (python -m sweep.warm, an empty cache each) is measured for
# COMPILE_BASE (A, checked out into a temporary git worktree) and the working tree (B), alternating,
# COMPILE_REPEATS times each (bench.runs.cold_build); --compile-base overrides the commit.  The base
# is the last commit before the kernels took their arguments as named bundles.
COMPILE_BASE = "346eae7"
COMPILE_REPEATS = 3

# ----------------------------------------------------------------------------- fracture-map throughput
FM_FD = dict(start=1e2, stop=1e6, per_decade=6)  # the throughput workload
FM_BETA = (1.5, 1.75, 1.85)
FM_WORKLOAD = (
    f"fd_star {FM_FD['start']:.0e}..{FM_FD['stop']:.0e}, {FM_FD['per_decade']} per decade, x beta "
    "{" + ", ".join(map(str, FM_BETA)) + "}"
).replace("e+0", "e")  # "fd_star 1e2..1e6, ..."
FM_WORKERS = 2  # the measure is on two cores
FM_REPEATS = 3  # two-worker passes (median): one pass is ~1.5 s and varies by ~10 %
FM_BATCH = 4  # scenes per task, as `python -m sweep run` batches them
STUDY = ROOT / "studies" / "fracture_map.toml"
STUDY_TIMEOUT = 900.0  # the 114-scene study took 10-30 s; a hang must not stop the benchmark

# ----------------------------------------------------------------------------- report
# Display names of the methods of sweep.scene.METHODS in the README headline.
METHOD_LABELS = {
    "rosenbrock": "ROS34PW2",
    "ros2": "ROS2",
    "rkc": "RKC2 (stabilised explicit)",
    "explicit": "the explicit baseline",
}
HISTORY_SHOWN = 3  # earlier runs quoted in the README headline (all are kept in docs/bench_runs.json)


def ladder(method: str, quick: bool):
    """The (cells, rtol) entries run for ``method``."""
    if quick:
        return QUICK_LADDERS.get(method, QUICK_DEFAULT_LADDER)
    return LADDERS.get(method, DEFAULT_LADDER)


# ----------------------------------------------------------------------------- fields cost
# The fields line: a scene with fields at 50 times against the same scene without, whole
# run_scene calls in one process, alternated pair by pair (plain, fields, plain, ...), medians.
# Times: t = 0 and 49 log-spaced over [t_final 1e-6, t_final] of the plain run (what a user asks
# for a profile figure).  Scenes: cheap to expensive, swelling and drying, limited and free.
FIELDS_SCENES = ("swell", "small_swell", "dry_1e3", "dry_1e4", "dry_inf")
FIELDS_QUICK_SCENES = ("swell", "dry_1e4")
FIELDS_TIMES = 50
FIELDS_PAIRS, FIELDS_QUICK_PAIRS = 15, 5
FIELDS_TARGET = 1.5  # the target: "at most 1.5x the same scene without"


# ----------------------------------------------------------------------------- critical queries
# `python -m sweep critical` answers: the paper's drying scene (mu* 0 -> -5e3, default material,
# rtol 1e-3), fracture stresses in units of kB T/Omega_p across the curve's range (0.3849 .. 28.74),
# each query timed from an empty memo (sweep.analysis.critical.clear_memo), median of repeats; and a repeat
# with the memo warm.
CRITICAL_STRESSES = (0.5, 2.0, 5.0, 10.0, 20.0)
CRITICAL_QUICK_STRESSES = (2.0, 10.0)
CRITICAL_REPEATS, CRITICAL_QUICK_REPEATS = 3, 1

# ----------------------------------------------------------------------------- protocol queries
# `gelsweep protocol --fracture-stress S --a-d 0.76mm`: the stress-limited schedule with its staged
# recipes on the paper's drying scene, one query per fracture stress from an empty memo, CPU seconds
# (the query's target: under 30 s on 2 cores) and wall.
PROTOCOL_STRESSES = ("30 kPa", "100 kPa", "300 kPa")
PROTOCOL_QUICK_STRESSES = ("100 kPa",)
PROTOCOL_A_D = "0.76 mm"


def make_scene(name: str, **over):
    """The benchmark scene ``name`` as a sweep.scene.Scene, with keyword overrides."""
    from sweep.scene import Scene

    kw, times = REF_SCENES[name]
    return Scene(**kw, times=times, **over)


def run_config() -> dict:
    """The settings a report needs to describe a run (saved with the run, so an old run renders as measured)."""
    return {
        "target": TARGET,
        "step_budget": STEP_BUDGET,
        "peer_wall_budget_s": PEER_WALL_BUDGET,
        "ref_levels": {k: list(v) for k, v in REF_LEVELS.items()},
        "ref_skin": {k: list(v) for k, v in REF_SKIN.items()},
        "study_timeout_s": STUDY_TIMEOUT,
        "fracture_map": FM_WORKLOAD,
        "fields_times": FIELDS_TIMES,
        "fields_target": FIELDS_TARGET,
    }
