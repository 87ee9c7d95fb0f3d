"""Input checks that need the constitutive laws (compiled in kernels.laws)."""
import math
from functools import lru_cache

from kernels.laws import count_equilibria


@lru_cache(maxsize=65536)
def _n_equilibria(mu, w, alpha, chi):
    # a study validates every grid point up front: thousands of scenes share these four numbers
    return int(count_equilibria(mu, w, alpha, chi))


def check_unique_equilibrium(scene):
    from .scene import SceneError

    for name in ("mu0", "mu"):
        m = getattr(scene, name)
        n = _n_equilibria(m, scene.omega_ratio, scene.alpha, scene.chi)
        if n == 0:
            raise SceneError(
                f"{name} = {m:g} with omega_ratio = {scene.omega_ratio:g} puts the equilibrium at J - 1 < 1e-12 "
                f"(numerically dry, RH = exp(omega_ratio*{name}) = {math.exp(scene.omega_ratio * m):.3g}); "
                f"raise {name} or lower omega_ratio"
            )
        if n != 1:
            raise SceneError(
                f"material parameters omega_ratio = {scene.omega_ratio:g}, alpha = {scene.alpha:g}, "
                f"chi = {scene.chi:g} give {n} equilibria at {name} = {m:g}; a unique equilibrium is "
                "required (lower chi or omega_ratio)"
            )
