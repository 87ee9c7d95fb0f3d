"""Analysis stages of a study: what runs on the finished grid before the result is written.

A stage says when it applies to a study, which per-scene keys it reads from the grid (the
checkpoint keeps them besides the study's observables) and how it extends the assembled result.
The storage modules (``checkpoint``, ``result``) know nothing of them: the runner asks this module
for the keys to record and applies the stages to the assembled dataset.

One stage today: a fracture map's critical drying-rate curves (``sweep.analysis.fracture``:
``critical_fd_star(beta, fracture_stress)`` by root finding, the grid's scenes seeding its memo).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import xarray as xr

from sweep.analysis import fracture


@dataclass(frozen=True)
class Stage:
    """An analysis of a study's grid: ``applies(study)``; ``record_keys``, the float keys it reads of
    each grid scene; ``apply(ds, study, records, map_fn)``, the result extended (records: flat index
    -> dict of those keys and ``status_code``, with ``.get``; map_fn runs its tasks, ``map`` by
    default)."""

    name: str
    applies: Callable
    record_keys: tuple
    apply: Callable


STAGES = (Stage("critical_curves", fracture.applies, fracture.SEED_KEYS, fracture.with_critical_curves),)


def active(study) -> list:
    """The stages that apply to ``study``, in order."""
    return [s for s in STAGES if s.applies(study)]


def record_keys(study) -> tuple:
    """The per-scene keys the study's stages read from the grid (for checkpoint.record_schema)."""
    keys = []
    for s in active(study):
        keys += [k for k in s.record_keys if k not in keys]
    return tuple(keys)


def apply(ds: xr.Dataset, study, records, map_fn=map) -> xr.Dataset:
    """``ds`` extended by every stage that applies to ``study``."""
    for s in active(study):
        ds = s.apply(ds, study, records, map_fn)
    return ds


def assemble(study, records: dict, info: dict, map_fn=map) -> xr.Dataset:
    """The whole result from one run_scene dict per scene (small studies, tests): the dataset
    (result.build_dataset) and the study's stages, as run_study writes it."""
    from sweep.pipeline.result import build_dataset

    return apply(build_dataset(study, records, info), study, records, map_fn)


def schema(study):
    """What the checkpoint keeps of each scene of ``study``: the observables, the bookkeeping and
    the keys its stages read (checkpoint.record_schema)."""
    from sweep.pipeline.checkpoint import record_schema

    return record_schema(study, record_keys(study))


def from_reader(study, reader, info: dict) -> xr.Dataset:
    """The whole result from the checkpoint's columns (``checkpoint.Reader``): the streamed dataset
    (result.dataset_from_reader) and the study's stages, their grid records read from the same log."""
    from sweep.pipeline.result import RecordView, dataset_from_reader

    ds = dataset_from_reader(study, reader, info)
    if active(study):
        ds = apply(ds, study, RecordView(reader, int(len(study.scenes)), record_keys(study)))
    return ds
