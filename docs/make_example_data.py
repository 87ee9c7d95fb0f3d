"""Make the example data set of the tutorial: sweep/data/drying_bead.csv.

A synthetic drying experiment, computed by the engine and not measured: a bead of dry radius
0.80 mm, swollen in water (RH 100 %), dried in air at RH 40 % with its evaporation limited to
0.25 mm/h, the paper's material with omega_ratio = 1.09e-4 (the value the paper fits to its
beads) and its Sec. III.B scales; the radius read at 33 times from 0 to 24 h, plus Gaussian noise
of standard deviation 0.02 mm from a seeded generator.  The file's header says all of this.

    python docs/make_example_data.py            # rewrites sweep/data/drying_bead.csv
    python docs/make_example_data.py --check    # exit 1 if the shipped file differs

tests/sweep/test_example_data.py checks that the shipped file is what this script makes.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from sweep.scene import Scene, run_scene
from sweep.units import Scales, mu_from_rh

OUT = Path(__file__).resolve().parent.parent / "sweep" / "data" / "drying_bead.csv"

A_D_MM = 0.80  # dry radius
OMEGA_RATIO = 1.09e-4
RH0, RH = 1.0, 0.40  # from water into the room's air
RATE_MM_H = 0.25  # evaporation limit
TIMES_H = np.linspace(0.0, 24.0, 33)
NOISE_MM = 0.02  # standard deviation of the Gaussian noise on the radius
SEED = 20261219
RTOL = 1e-5  # scene accuracy: far below the noise (0.02 mm of ~1-5 mm)


def example_csv() -> str:
    """The text of the example CSV (deterministic: the engine's solution plus seeded noise)."""
    scales = Scales(a_d=A_D_MM * 1e-3)
    w = OMEGA_RATIO
    tau = scales.tau(w)
    fd_star = scales.fd_star(f"{RATE_MM_H} mm/h", w)
    scene = Scene(
        mu0=mu_from_rh(RH0, w) if RH0 < 1.0 else 0.0,
        mu=mu_from_rh(RH, w),
        omega_ratio=w,
        fd_star=fd_star,
        rtol=RTOL,
        times=tuple(float(t) * 3600.0 / tau for t in TIMES_H),
    )
    r = run_scene(scene)
    if r["status"] != "ok":
        raise RuntimeError(f"the example scene failed: {r.get('message')}")
    radius_mm = np.asarray(r["a_at"], dtype=float) * A_D_MM
    noisy = radius_mm + np.random.default_rng(SEED).normal(0.0, NOISE_MM, radius_mm.size)
    lines = [
        "# SYNTHETIC example data, not a measurement: made by gelsweep's engine (docs/make_example_data.py)",
        f"# drying of a bead of dry radius a_d = {A_D_MM:.2f} mm from water (RH {RH0 * 100:g} %) in air at "
        f"RH {RH * 100:g} %, evaporation-limited at {RATE_MM_H:g} mm/h (fd_star = {fd_star:.4g})",
        f"# material: omega_ratio = {w:g}, alpha = {scene.alpha:g}, chi = {scene.chi:g}, beta = {scene.beta:g}; "
        f"scales: k0 = {scales.k0:g} m^2, eta = {scales.eta:g} Pa s, T = {scales.T:g} K, "
        f"Omega_f = {scales.Omega_f:g} m^3 (tau = {tau:.4g} s)",
        f"# noise: Gaussian, standard deviation {NOISE_MM:g} mm on the radius, numpy default_rng(seed={SEED}); "
        f"model radius at rtol {RTOL:g}",
        "time [h], radius [mm]",
    ]
    lines += [f"{t:.2f}, {a:.4f}" for t, a in zip(TIMES_H, noisy)]
    assert all(math.isfinite(a) for a in noisy)
    return "\n".join(lines) + "\n"


def main(argv) -> int:
    text = example_csv()
    if "--check" in argv:
        same = OUT.exists() and OUT.read_text() == text
        print(f"{OUT}: {'as made by this script' if same else 'differs from what this script makes'}")
        return 0 if same else 1
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
