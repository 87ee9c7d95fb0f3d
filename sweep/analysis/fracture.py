"""Critical drying-rate curves of a fracture-map study: ``critical_fd_star(beta, fracture_stress)``.

For every point of the study's axes other than fd_star (beta, and any further axis) and every
fracture stress of its ``[fracture]`` section, ``sweep.analysis.critical.critical_rate`` finds the
largest evaporation limit F_d* at which the overall maximum azimuthal effective stress stays
below the fracture stress, by bracketed root finding on log F_d* with an error bar (not by
interpolating contours between grid rows).  The curves are therefore exactly what
``critical_rate`` returns point by point: the same Scene (the study's fixed parameters and that
row's axis values), the same rtol, the same fracture stress.

The grid's own solved scenes seed ``critical_rate``'s memo (keyed by the Scene, so a seed is
used only where the search asks for exactly that scene; run_scene is deterministic, so a seed
gives the number a fresh solve would).  With the root-finder's own bracket search the F_d* it
visits are rarely grid values: in practice the seed saves the free-drying solve of every row.

One task per row (all fracture stresses of that row share the row's memo: the free-drying solve
and the bracket points are reused across stresses); ``map_fn`` runs the tasks (``map``: here, in
order; ``client_map(client)`` to distribute them over dask workers).  Each task seeds the memo of
the process it runs in, so it needs nothing but its arguments.

Cost (measured on this machine's 2 shared cores, load ~4-5): the shipped fracture map's 75 points
(15 beta x 5 stresses, rtol 3e-3) solve ~430 scenes in 9-12 s in the client, against ~30 s for
its 570-scene grid on 2 workers; at rtol 1e-3 they took 28 s.  So build_dataset runs them in the
client (``map``); the hook takes ``info["map"]`` for an execution layer that keeps its workers.
"""

from __future__ import annotations

import itertools
import time

import numpy as np
import xarray as xr

from sweep import meta
from sweep.analysis import critical as _critical
from sweep.units import Scales, scales_from_mapping

# critical_rate keys copied into the dataset (None -> NaN); the verdict becomes a flag
FLOAT_KEYS = (
    "critical_fd_star",
    "critical_fd_star_err",
    "critical_rate_m_s",
    "critical_rate_m_s_err",
    "critical_rate_mm_h",
    "critical_rate_mm_h_err",
)
TIME_KEYS = ("critical_t99", "critical_t99_err")  # run_scene's t99 (+ _err) of the scene at the critical F_d*
VERDICT_CODES = {word: code for code, word in meta.CRITICAL["critical_verdict"].flags}
# what critical_rate reads from a seeded grid scene (seed_memo): the per-scene keys this analysis
# needs from the grid's records (kept by the checkpoint for it, sweep.pipeline.stages)
SEED_KEYS = ("max_s_theta", "max_s_theta_err", "t99", "t99_err")


def applies(study) -> bool:
    """Critical curves are computed for fracture-map studies with a [fracture] section (which needs
    [scales]) and an fd_star axis."""
    return study.kind == "fracture_map" and study.fracture is not None and "fd_star" in study.axes


def study_scales(study) -> Scales:
    """The study's [scales] (SI numbers) as a Scales: the same formulas as result.build_dataset's twins."""
    return scales_from_mapping(study.scales)


def rows(study):
    """[(row index tuple over the non-fd_star axes, row Scene, [(grid Scene, flat index), ...])].

    The row Scene is the grid's scene at the first fd_star value (critical_rate ignores fd_star
    and builds each F_d* it needs with scene.replace(fd_star=...), equal to the grid's scene)."""
    names = list(study.axes)
    k = names.index("fd_star")
    shape = study.shape
    other = [range(n) for i, n in enumerate(shape) if i != k]
    out = []
    for idx in itertools.product(*other):
        flat = []
        for j in range(shape[k]):
            full = idx[:k] + (j,) + idx[k:]
            flat.append(int(np.ravel_multi_index(full, shape)))
        out.append((idx, study.scenes[flat[0]], [(study.scenes[i], i) for i in flat]))
    return out


def seed_memo(pairs) -> list:
    """Put solved (Scene, run_scene result) pairs into critical_rate's memo (process-wide, keyed
    by the Scene, at most critical.MEMO_SIZE entries); failed scenes are left out, so the search
    solves them again and reports its own failure.  Returns the seeded pairs (for forget_seeds)."""
    memo = _critical._MEMO
    seeded = []
    for scene, record in pairs:
        if record is None or record.get("status_code") != 0 or scene in memo:
            continue
        memo[scene] = record
        seeded.append((scene, record))
    while len(memo) > _critical.MEMO_SIZE:
        memo.popitem(last=False)
    return seeded


def forget_seeds(seeded) -> None:
    """Drop seeded records from critical_rate's memo again where they are still there: a seed may
    hold only SEED_KEYS, and a later critical_rate call in this process may want a whole result."""
    memo = _critical._MEMO
    for scene, record in seeded:
        if memo.get(scene) is record:
            del memo[scene]


def curve_task(task) -> list:
    """One row: (row Scene, fracture stresses [Pa], Scales keywords, seed pairs) -> one dict per
    stress (critical_rate's answer, the FLOAT_KEYS, verdict, message, solves, wall_s,
    max_s_theta_qs).  Runs anywhere: it seeds the memo of the process it runs in."""
    scene, stresses_pa, scales_kw, seeds = task
    scales = Scales(**scales_kw)
    seeded = seed_memo(seeds)
    try:
        return _curve_points(scene, stresses_pa, scales)
    finally:
        forget_seeds(seeded)


def _curve_points(scene, stresses_pa, scales) -> list:
    out = []
    for pa in stresses_pa:
        t0 = time.perf_counter()
        try:
            r = _critical.critical_rate(scene, scales.stress_star(pa, scene.omega_ratio, "fracture stress"), scales)
        except Exception as e:  # noqa: BLE001 -- a solver error or refused input is this point's failure
            r = {
                "verdict": "failed",
                "message": f"{type(e).__name__}: {e}",
                "solves": 0,
                "wall_s": time.perf_counter() - t0,
            }
        row = {k: r.get(k) for k in FLOAT_KEYS + ("verdict", "message", "solves", "wall_s", "max_s_theta_qs")}
        if r["verdict"] == "critical":
            # the scene at the critical F_d* is in the memo (critical_rate solved it): its drying time
            # is the fastest drying that stays below the fracture stress, at no extra solve
            at = _critical._solve(scene.replace(fd_star=r["critical_fd_star"]), [0])
            row.update(critical_t99=at.get("t99"), critical_t99_err=at.get("t99_err"))
        out.append(row)
    return out


def critical_curves(study, records=None, map_fn=map) -> xr.Dataset:
    """The critical curves of ``study`` as a Dataset over (the non-fd_star axes, fracture_stress).

    records: flat index -> run_scene dict of the grid (seeds for the memo; None: no seeds).
    map_fn(func, tasks) -> results in order (``map``; or a dask client's, gathered).
    Variables (metadata in sweep.meta.CRITICAL): critical_fd_star, critical_rate_m_s,
    critical_rate_mm_h, their _err, critical_verdict (flag), critical_message, critical_solves,
    critical_wall_s; critical_t99 (+ _err, _s, _h): the drying time at the critical F_d*;
    quasi_static_max_s_theta (+ _pa).
    """
    if not applies(study):
        raise ValueError("critical curves need a fracture_map study with [fracture] and an fd_star axis")
    records = records or {}
    scales = study_scales(study)
    kw = {k: v for k, v in scales.as_dict().items()}
    stresses = [float(s) for s in study.fracture["stresses_pa"]]
    rs = rows(study)
    tasks = [(scene, stresses, kw, [(s, records.get(i)) for s, i in grid]) for _, scene, grid in rs]
    answers = list(map_fn(curve_task, tasks))

    dims = [d for d in study.axes if d != "fd_star"]
    shape = tuple(len(study.axes[d]) for d in dims) + (len(stresses),)
    floats = {k: np.full(shape, np.nan) for k in FLOAT_KEYS + TIME_KEYS + ("critical_wall_s",)}
    verdict = np.full(shape, VERDICT_CODES["failed"], dtype="i8")
    message = np.empty(shape, dtype=object)
    solves = np.zeros(shape, dtype="i8")
    qs = np.full(shape[:-1], np.nan)
    for (idx, _, _), answer in zip(rs, answers):
        for j, r in enumerate(answer):
            at = idx + (j,)
            for k in FLOAT_KEYS + TIME_KEYS:
                if r.get(k) is not None:
                    floats[k][at] = r[k]
            floats["critical_wall_s"][at] = r["wall_s"]
            verdict[at] = VERDICT_CODES.get(r["verdict"], VERDICT_CODES["failed"])
            message[at] = str(r.get("message") or "")
            solves[at] = int(r.get("solves") or 0)
            if r.get("max_s_theta_qs") is not None:
                qs[idx] = r["max_s_theta_qs"]
    cdims = dims + ["fracture_stress"]
    coords = {d: (d, np.array(study.axes[d], dtype=meta.PARAMETERS[d].dtype), meta.attrs_of(d)) for d in dims}
    coords["fracture_stress"] = ("fracture_stress", np.array(stresses), meta.attrs_of("fracture_stress"))
    data = {k: (cdims, v, meta.attrs_of(k)) for k, v in floats.items()}
    data["critical_verdict"] = (cdims, verdict, meta.attrs_of("critical_verdict"))
    data["critical_message"] = (cdims, message, meta.attrs_of("critical_message"))
    data["critical_solves"] = (cdims, solves, meta.attrs_of("critical_solves"))
    data["quasi_static_max_s_theta"] = (dims, qs, meta.attrs_of("quasi_static_max_s_theta"))
    omega = np.array([s.omega_ratio for _, s, _ in rs]).reshape(shape[:-1])
    data["quasi_static_max_s_theta_pa"] = (
        dims,
        qs * scales.stress_scale(omega),
        meta.attrs_of("quasi_static_max_s_theta_pa"),
    )
    t99_s = floats["critical_t99"] * scales.tau(omega)[..., None]
    data["critical_t99_s"] = (cdims, t99_s, meta.attrs_of("critical_t99_s"))
    data["critical_t99_h"] = (cdims, t99_s / 3600.0, meta.attrs_of("critical_t99_h"))
    return xr.Dataset(data, coords=coords)


def client_map(client):
    """A ``map_fn`` for critical_curves that runs the row tasks on a dask client's workers (one task
    per row, results gathered in order).  Each worker seeds its own memo from the task's seeds."""

    def map_fn(func, tasks):
        return client.gather(client.map(func, list(tasks), pure=False))

    return map_fn


def with_critical_curves(ds: xr.Dataset, study, records, map_fn=map) -> xr.Dataset:
    """``ds`` (result.build_dataset's) plus the critical curves when ``applies(study)``, with the
    method and the beta references in its attributes; else ``ds`` unchanged."""
    if not applies(study):
        return ds
    t0 = time.perf_counter()
    curves = critical_curves(study, records, map_fn)
    out = ds.merge(curves, combine_attrs="override")
    out.attrs = dict(ds.attrs)
    v = curves["critical_verdict"].values
    out.attrs["critical_method"] = (
        "sweep.analysis.critical.critical_rate per (row, fracture stress): "
        "bracketed root finding (brentq) on log10 F_d* "
        "at the study's rtol, error bar from the scene error estimate through the local slope plus the bracket "
        "width; the grid's solved scenes seed its memo"
    )
    out.attrs["critical_points"] = int(v.size)
    out.attrs["failed_critical_points"] = int((v == VERDICT_CODES["failed"]).sum())
    out.attrs["critical_wall_s"] = time.perf_counter() - t0
    if "beta" in study.axes:
        out.attrs["references"] = out.attrs.get("references", meta.PAPER) + "\n" + meta.BETA_REFERENCES
    return out
