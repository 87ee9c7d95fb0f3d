"""Study layer: scenes, studies, CLI, dask fan-out and labelled xarray output.  No physics here."""

from sweep.pipeline.runner import run_study  # noqa: F401
from sweep.scene import Scene, SceneError, run_scene  # noqa: F401

__version__ = "0.1.0"
