"""Command line: ``python -m sweep scene|run|plot``.

Exit status: 0 done; 1 finished with lost work (rerun with --resume); 2 bad input (nothing
was run); 130 interrupted (finished scenes are kept in the checkpoint).

JSON output (``scene --json``): the run_scene dict; ``null`` means "no value" (e.g.
t_crossover when the scene is never evaporation-limited); non-finite floats, which JSON
cannot hold, are the strings ``"inf"``, ``"-inf"`` and ``"nan"``.  Finite floats are printed
with full (repr) precision, so they read back bit for bit.
"""
from __future__ import annotations

import argparse
import json
import math
import shlex
import signal
import sys
from pathlib import Path

from . import scene as _scene
from .scene import Scene, SceneError

# Options that take a value; a following token such as "-5e3" is joined to them ("--mu=-5e3")
# because argparse would read it as an unknown option.
VALUE_OPTIONS = {
    "--mu0", "--mu", "--fd-star", "--beta", "--omega-ratio", "--alpha", "--chi", "--rtol", "--cells",
    "--times", "--method", "--grid", "--out", "--scheduler", "--workers", "--batch",
}
SCENE_OPTIONS = ("mu0", "mu", "fd_star", "beta", "omega_ratio", "alpha", "chi", "rtol", "cells", "times",
                 "method", "grid")


def allowed(name: str) -> str:
    """The allowed range of a Scene parameter, in words (quoted in CLI error messages)."""
    s = _scene
    r = {
        "mu0": f"[{s.MU_RANGE[0]:g}, {s.MU_RANGE[1]:g}]",
        "mu": f"[{s.MU_RANGE[0]:g}, {s.MU_RANGE[1]:g}], different from mu0",
        "fd_star": "(0, inf] (inf = free drying)",
        "beta": f"[{s.BETA_RANGE[0]:g}, {s.BETA_RANGE[1]:g}]",
        "omega_ratio": f"({s.OMEGA_RATIO_RANGE[0]:g}, {s.OMEGA_RATIO_RANGE[1]:g}]",
        "alpha": f"[{s.ALPHA_RANGE[0]:g}, {s.ALPHA_RANGE[1]:g}]",
        "chi": "[-10, (1 + alpha**-0.5)**2/2)",
        "rtol": f"[{s.RTOL_RANGE[0]:g}, {s.RTOL_RANGE[1]:g}]",
        "cells": f"whole numbers in [{s.CELLS_RANGE[0]}, {s.CELLS_RANGE[1]}]",
        "times": "comma-separated finite numbers >= 0",
        "method": " | ".join(s.METHODS),
        "grid": " | ".join(s.GRIDS),
    }
    return r[name]


def opt(name: str) -> str:
    return "--" + name.replace("_", "-")


def join_negative_values(argv):
    """["--mu", "-5e3"] -> ["--mu=-5e3"] for value-taking options (argparse rejects the first form)."""
    out, i = [], 0
    while i < len(argv):
        tok = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else None
        if tok in VALUE_OPTIONS and nxt is not None and len(nxt) > 1 and nxt[0] == "-" and nxt[1] != "-":
            out.append(f"{tok}={nxt}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


class InputError(ValueError):
    """Bad command-line input: reported on stderr, exit status 2, before any work."""


def _parse_number(name, text, integer=False):
    t = text.strip()
    try:
        v = float(t)
    except ValueError:
        raise InputError(f"{opt(name)}: {text!r} is not a number; {name} must be in {allowed(name)}") from None
    if math.isnan(v):
        raise InputError(f"{opt(name)}: NaN is not allowed; {name} must be in {allowed(name)}")
    if integer:
        if math.isinf(v) or v != int(v):
            raise InputError(f"{opt(name)}: {text!r} is not a whole number; {name} must be {allowed(name)}")
        return int(v)
    return v


def scene_from_args(args) -> Scene:
    kw = {}
    for name in SCENE_OPTIONS:
        text = getattr(args, name)
        if text is None:
            continue
        if name in ("method", "grid"):
            kw[name] = text
        elif name == "times":
            parts = [p for p in text.split(",") if p.strip()]
            kw[name] = tuple(_parse_number("times", p) for p in parts)
        else:
            kw[name] = _parse_number(name, text, integer=(name == "cells"))
    try:
        return Scene(**kw)
    except SceneError as e:
        msg = str(e)
        first = msg.split(" ", 1)[0]
        if first in SCENE_OPTIONS:
            if "range" not in msg and "one of" not in msg:
                msg += f" (allowed: {allowed(first)})"
            raise InputError(f"{opt(first)}: {msg}") from None
        raise InputError(f"invalid scene: {msg}") from None


def jsonable(x):
    """inf/-inf/nan -> "inf"/"-inf"/"nan"; None stays null; numpy scalars -> Python."""
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if hasattr(x, "item") and not isinstance(x, (str, bytes)):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    return x


def from_jsonable(x):
    """Inverse of ``jsonable`` for floats: "inf"/"-inf"/"nan" -> float."""
    if isinstance(x, dict):
        return {k: from_jsonable(v) for k, v in x.items()}
    if isinstance(x, list):
        return [from_jsonable(v) for v in x]
    if x in ("inf", "-inf", "nan"):
        return float(x)
    return x


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return "-" if v is None else str(v)


TRACE_HEADER = "t,a,F_d,phi_surface,max_r_s_theta,mu_surface,capped"


def cmd_scene(args) -> int:
    scene = scene_from_args(args)
    trace_path = Path(args.trace) if args.trace else None
    if trace_path is not None and not trace_path.parent.exists():
        raise InputError(f"--trace {trace_path}: directory {trace_path.parent} does not exist")
    result = _scene.run_scene(scene, trace_rows=args.trace_rows if trace_path else 0)
    trace = result.pop("trace", None)
    if trace_path is not None:
        import numpy as np

        # per accepted step of the (finest) grid: the time series of the paper's Figs. 4-6
        np.savetxt(trace_path, trace, delimiter=",", header=TRACE_HEADER, comments="", fmt="%.17g")
        print(f"wrote {trace_path} ({len(trace)} steps)", file=sys.stderr)
    if args.json:
        print(json.dumps(jsonable(result), allow_nan=False))
    else:
        width = max(len(k) for k in result)
        for k, v in result.items():
            print(f"{k:<{width}}  {_fmt(v)}")
    return 0 if result.get("status_code", 0) == 0 else 1


def cmd_run(args) -> int:
    # the body, its exit statuses and the Python API (sweep.run_study) are in sweep/runner.py
    from .runner import cli_run

    return cli_run(args)


def cmd_plot(args) -> int:
    from .plot import PlotError, plot_result

    src = Path(args.result)
    if not src.exists():
        raise InputError(f"{src}: no such file")
    out = Path(args.out) if args.out else src.with_suffix(".png")
    compare = [Path(c) for c in (args.compare or [])]
    for c in compare:
        if not c.exists():
            raise InputError(f"--compare {c}: no such file")
    try:
        plot_result(src, out, compare=compare)
    except PlotError as e:
        raise InputError(f"{src}: {e}") from None
    print(f"wrote {out}", file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sweep", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True, metavar="{scene,run,plot}")

    s = sub.add_parser("scene", help="run one scene and print its observables")
    for name in SCENE_OPTIONS:
        meta_ = "X|inf" if name == "fd_star" else "T1,T2,..." if name == "times" else name.upper()
        s.add_argument(opt(name), dest=name, metavar=meta_, help=f"allowed: {allowed(name)}")
    s.add_argument("--json", action="store_true", help="print one JSON object (inf/nan as strings, None as null)")
    s.add_argument("--trace", metavar="FILE.csv",
                   help=f"also write the time series per accepted step as CSV ({TRACE_HEADER})")
    s.add_argument("--trace-rows", type=int, default=200000, metavar="N", help="at most N trace rows (default 200000)")
    s.set_defaults(func=cmd_scene)

    r = sub.add_parser("run", help="run a study file into a netCDF result")
    r.add_argument("study", metavar="STUDY.toml")
    r.add_argument("--out", required=True, metavar="RESULT.nc")
    r.add_argument("--scheduler", metavar="ADDRESS", help="use an existing dask scheduler, e.g. tcp://host:8786")
    r.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster worker processes (default 2); 0 = in-process, no dask")
    r.add_argument("--resume", action="store_true", help="reuse finished scenes from RESULT.nc.partial/")
    r.add_argument("--restart", action="store_true", help="discard an existing checkpoint and start over")
    r.add_argument("--batch", type=int, metavar="K", help="scenes per task (default: the study's, else 16)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)

    q = sub.add_parser("plot", help="plot a result (kind chosen from its attributes)")
    q.add_argument("result", metavar="RESULT.nc")
    q.add_argument("--out", metavar="PNG")
    q.add_argument("--compare", action="append", metavar="OTHER.nc",
                   help="overlay another max-stress-curve result (e.g. the paper's grid); repeatable")
    q.set_defaults(func=cmd_plot)
    return p


def _sigterm(signum, frame):
    raise KeyboardInterrupt


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(join_negative_values(argv))
    args.argv = argv
    prev = signal.signal(signal.SIGTERM, _sigterm) if args.command == "run" else None
    try:
        return args.func(args)
    except InputError as e:
        print(f"python -m sweep {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\ninterrupted", file=sys.stderr)
        return 130
    finally:
        if prev is not None:
            signal.signal(signal.SIGTERM, prev)
