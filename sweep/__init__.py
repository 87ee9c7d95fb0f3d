"""gelsweep: the poromechanics of a swelling or drying hydrogel sphere, scene by scene and in sweeps.

The Python API (every name below is importable from ``sweep``)::

    from sweep import Scene, run_scene, scene_fields, critical_rate, Scales

    r = run_scene(Scene(fd_star=1e4))          # one scene: a SceneResult
    r.max_s_theta, r.max_s_theta_err, r.units("max_s_theta")
    ds = scene_fields(Scene(mu0=-5e3, mu=0.0), [0.0, 1e-4, 1e-3])   # fields: xarray.Dataset
    c = critical_rate(Scene(), "100 kPa", Scales(a_d="0.8 mm"))     # a CriticalResult

- one scene: :class:`Scene`, :func:`run_scene` (-> :class:`SceneResult`), :func:`scene_fields`;
- studies (grids of scenes, labelled netCDF output): :class:`Study`, :func:`load_study`,
  :func:`run_study`;
- analyses: :func:`critical_rate` (-> :class:`CriticalResult`), :func:`at_rate`
  (-> :class:`AtRateResult`), :func:`fit` (-> :class:`FitResult`), :func:`load_experiment`;
- units: :class:`Scales` (the dimensional scales; quantities from any pint registry);
- figures: :mod:`sweep.plot` (functions that return a ``matplotlib.figure.Figure``).

Importing ``sweep`` is cheap: each name loads its module (and numba, xarray, dask) when first used.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from sweep.version import __version__  # noqa: F401  (cheap: importlib.metadata)

# public name -> the module that defines it (loaded on first use: PEP 562)
_EXPORTS = {
    "Scene": "sweep.scene",
    "SceneError": "sweep.scene",
    "run_scene": "sweep.scene",
    "SceneResult": "sweep.results",
    "CriticalResult": "sweep.results",
    "AtRateResult": "sweep.results",
    "scene_fields": "sweep.analysis.fields",
    "Study": "sweep.pipeline.study",
    "StudyError": "sweep.pipeline.study",
    "load_study": "sweep.pipeline.study",
    "run_study": "sweep.pipeline.runner",
    "critical_rate": "sweep.analysis.critical",
    "at_rate": "sweep.analysis.critical",
    "CriticalError": "sweep.analysis.critical",
    "fit": "sweep.analysis.fit",
    "FitResult": "sweep.analysis.fit",
    "load_experiment": "sweep.analysis.fit",
    "Scales": "sweep.units",
}

__all__ = [
    "AtRateResult",
    "CriticalError",
    "CriticalResult",
    "FitResult",
    "Scales",
    "Scene",
    "SceneError",
    "SceneResult",
    "Study",
    "StudyError",
    "at_rate",
    "critical_rate",
    "fit",
    "load_experiment",
    "load_study",
    "run_scene",
    "run_study",
    "scene_fields",
]


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'sweep' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later look-ups are plain attribute reads
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # for type checkers and editors; at run time the names load lazily
    from sweep.analysis.critical import CriticalError, at_rate, critical_rate
    from sweep.analysis.fields import scene_fields
    from sweep.analysis.fit import FitResult, fit, load_experiment
    from sweep.pipeline.runner import run_study
    from sweep.pipeline.study import Study, StudyError, load_study
    from sweep.results import AtRateResult, CriticalResult, SceneResult
    from sweep.scene import Scene, SceneError, run_scene
    from sweep.units import Scales
