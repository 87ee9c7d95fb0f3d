"""The tight reference: SciPy BDF (solver.schemes.solve_reference) on fine grids, extrapolated.

Per scene: rtol 1e-10 on three clustered grids (200, 400, 800 cells; finer where config.REF_LEVELS
says), Richardson-extrapolated with the observed order when that order is ~2 (else the finest
grid); max_s_theta and t_crossover from the skin grid where config.REF_SKIN says.  Cached in
docs/bench_reference.json under a key of the settings, the scene and a hash of the kernel sources
that define the model (config.REF_SOURCES); an entry is recomputed only when its key changes.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import time

from .config import (
    QUICK_REF_SETTINGS,
    REF_KEYS,
    REF_LEVELS,
    REF_PATH,
    REF_SCENES,
    REF_SETTINGS,
    REF_SKIN,
    REF_SOURCES,
    ROOT,
    make_scene,
)
from .runs import versions

DESCRIPTION = (
    "Tight references for the benchmark (bench/reference.py): SciPy BDF (kernels/reference.py) on three "
    "clustered grids, Richardson-extrapolated in the cell count where the observed order is ~2."
)


def source_hash() -> str:
    h = hashlib.sha256()
    for p in REF_SOURCES:
        h.update((ROOT / p).read_bytes())
    return h.hexdigest()[:16]


def observables(r: dict) -> dict:
    """The benchmarked observables of a result dict (config.REF_KEYS and a(t))."""
    return {**{k: r[k] for k in REF_KEYS}, "a_at": list(r["a_at"])}


def richardson(vals):
    """Extrapolate three levels (h, h/2, h/4) of one quantity.  Returns (value, uncertainty, p)."""
    if any(v is None for v in vals):
        return (vals[-1], None, None)
    l1, l2, l3 = vals
    d1, d2 = l2 - l1, l3 - l2
    if d2 == 0.0:
        return (l3, 0.0, None)
    p = math.log2(d1 / d2) if d1 * d2 > 0 else None
    if p is not None and 1.5 < p < 2.6:
        # second-order spatial error: correction d2/3; its own error is well below the correction
        return (l3 + d2 / 3.0, abs(d2) / 3.0, p)
    return (l3, abs(d2), p)


def _extrapolate_into(out: dict, levels: list, keys) -> None:
    for key in keys:
        out[key], out[key + "_unc"], out[key + "_order"] = richardson([lv[key] for lv in levels])


def _solve(sc, cells, settings, **grid):
    from solver.schemes import solve_reference

    return solve_reference(
        sc,
        cells=cells,
        rtol=settings["rtol"],
        atol=settings["rtol"] * settings["atol_over_rtol"],
        settle=settings["settle"],
        **grid,
    )


def compute_reference(name: str, settings: dict, log) -> dict:
    sc = make_scene(name)
    levels = []
    for cells in settings["levels"]:
        t0 = time.perf_counter()
        r = _solve(sc, cells, settings, grid=settings["grid"])
        log(
            f"  reference {name:12s} {cells:4d} cells: {time.perf_counter() - t0:6.1f} s, status {r['status']}, "
            f"max_s_theta {r['max_s_theta']:.7g}, t_c {r['t_crossover']}, t99 {r['t99']}"
        )
        if r["status"] != "ok":
            raise RuntimeError(f"reference for {name} at {cells} cells failed: {r['message']}")
        levels.append(
            dict(cells=cells, wall_s=r["wall_s"], steps=r["steps"], **observables(r), a0=r["a0"], a_eq=r["a_eq"])
        )
    out = {"levels": levels, "a0": levels[0]["a0"], "a_eq": levels[0]["a_eq"], "times": list(REF_SCENES[name][1])}
    _extrapolate_into(out, levels, REF_KEYS)
    if settings.get("skin_levels"):
        # the stress peak and t_c from the skin grid; the clustered values are kept for comparison
        from solver.policy import DEFAULT_POLICY as P
        from solver.resolution import skin_radius, solve_with, time_tolerance

        r_skin = skin_radius(solve_with(P), sc, time_tolerance(sc, P), P)[0]
        skin = []
        for cells in settings["skin_levels"]:
            t0 = time.perf_counter()
            r = _solve(sc, cells, settings, r_skin=r_skin)
            log(
                f"  reference {name:12s} {cells:4d} skin cells (r_skin {r_skin:.4f}): "
                f"{time.perf_counter() - t0:6.1f} s, "
                f"status {r['status']}, max_s_theta {r['max_s_theta']:.7g}, t_c {r['t_crossover']}"
            )
            if r["status"] != "ok":
                raise RuntimeError(f"skin reference for {name} at {cells} cells failed: {r['message']}")
            peak = ("max_s_theta", "t_max_s_theta", "t_crossover")
            skin.append(dict(cells=cells, wall_s=r["wall_s"], **{k: r[k] for k in peak}))
        out["skin"] = {
            "r_skin": r_skin,
            "levels": skin,
            "clustered": {k: (out[k], out[k + "_unc"], out[k + "_order"]) for k in peak},
        }
        _extrapolate_into(out, skin, peak)
    a_ext = [richardson([lv["a_at"][i] for lv in levels]) for i in range(len(out["times"]))]
    out["a_at"] = [x[0] for x in a_ext]
    out["a_at_unc"] = [x[1] for x in a_ext]
    return out


def scene_settings(name: str, base: dict) -> dict:
    """The settings of one scene's reference: the full settings get the per-scene levels and skin grid."""
    if base is not REF_SETTINGS:
        return base
    settings = dict(base, levels=tuple(REF_LEVELS.get(name, base["levels"])))
    if name in REF_SKIN:
        settings["skin_levels"] = tuple(REF_SKIN[name])
    return settings


def cache_key(name: str, settings: dict, code: str | None = None) -> str:
    """The cache key of a scene's reference: its settings (as JSON) and the model's source hash."""
    return json.dumps(scene_settings(name, settings), sort_keys=True) + "|" + (code or source_hash())


def read_cache() -> dict:
    try:
        return json.loads(REF_PATH.read_text()).get("entries", {})
    except (OSError, json.JSONDecodeError):
        return {}


def stale(names, settings: dict, entries: dict | None = None, code: str | None = None) -> list:
    """The scenes whose cached reference does not match ``settings``, the scene and ``code`` (a source hash)."""
    entries = read_cache() if entries is None else entries
    code = code or source_hash()
    return [
        n
        for n in names
        if not (
            entries.get(n)
            and entries[n].get("key") == cache_key(n, settings, code)
            and entries[n].get("scene") == repr(REF_SCENES[n])
        )
    ]


def settings_for(names, quick: bool) -> dict:
    """The full settings, or for --quick the cheaper ones unless the full reference is cached."""
    if quick and stale(names, REF_SETTINGS):
        return QUICK_REF_SETTINGS
    return REF_SETTINGS


def load_references(names, settings: dict, log, recompute: bool = False) -> dict:
    """name -> reference dict, from the cache where its key matches, else computed (and cached);
    ``recompute``: computed for every scene in ``names`` (the other scenes' entries are kept)."""
    from sweep.pipeline.checkpoint import atomic_write_bytes

    entries = read_cache()
    code = source_hash()
    todo = set(names if recompute else stale(names, settings, entries, code))
    for name in names:
        if name not in todo:
            continue
        s = scene_settings(name, settings)
        t0 = time.perf_counter()
        ref = compute_reference(name, s, log)
        entries[name] = {
            "key": cache_key(name, settings, code),
            "scene": repr(REF_SCENES[name]),
            "settings": s,
            "source_hash": code,
            "computed": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "compute_s": time.perf_counter() - t0,
            "versions": versions(),
            "reference": ref,
        }
        # written after every scene: an interrupted computation resumes where it stopped
        fresh = read_cache()
        fresh[name] = entries[name]
        REF_PATH.parent.mkdir(exist_ok=True)
        blob = json.dumps({"description": DESCRIPTION, "entries": fresh}, indent=1, default=float) + "\n"
        atomic_write_bytes(REF_PATH, blob.encode())
    if todo:
        log(f"reference computed for {', '.join(sorted(todo))}; cached in {REF_PATH.relative_to(ROOT)}")
        entries = read_cache()
    else:
        log(f"reference: all {len(names)} scenes from the cache ({REF_PATH.relative_to(ROOT)})")
    return {name: entries[name]["reference"] for name in names}


def main(argv=None) -> None:
    """Compute (or resume) the references of the given scenes, default every one of
    config.REF_SCENES, cheapest first; each is cached as soon as it is done."""
    import sys

    names = list(argv if argv is not None else sys.argv[1:]) or list(REF_SCENES)
    unknown = [n for n in names if n not in REF_SCENES]
    if unknown:
        print(f"python -m bench.reference: error: unknown scene {unknown[0]!r}; allowed: {', '.join(REF_SCENES)}")
        raise SystemExit(2)
    for name in names:
        load_references([name], REF_SETTINGS, lambda s: print(s, flush=True))


if __name__ == "__main__":
    main()
