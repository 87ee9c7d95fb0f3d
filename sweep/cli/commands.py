"""Command line: ``gelsweep scene|run|plot|critical|fit|fields|cluster-script|studies|warm``.

Exit status, one policy for every command:
  0    everything ok;
  2    bad input: one line on stderr, ``gelsweep <command>: error: <what is wrong>;
       <what is allowed>``, before any work: nothing was run, written or overwritten;
  3    the work ran but some scene(s) failed or were lost: the results of the others are kept
       and written; for ``scene``: the scene's status is not ok (its result is still printed);
  130  interrupted (Ctrl-C; SIGTERM for ``run``);
  1    only an unexpected internal error (with its traceback).

Timing (``scene``): ``wall_s`` is the solve itself, as in ``run_scene``; ``startup_s`` is all
this process did before it: starting Python, imports, validation, loading numba's cached
kernels (compiling them on a first run) and one warm-up solve of a tiny scene.  The warm-up is
there because the first call of the solver in a process loads its cached machine code (numba
reads the cache index and has LLVM parse and link the library: 24-34 ms measured in
numba.core.caching.Cache.load_overload of kernels.solve.solve_scene, of a 27-37 ms first
call (wall_s) at F_d* = 1e3 whose solve takes 2.2 ms in the steady state; type resolution of
the arguments is negligible); after it the timed solve runs as in a warm process.

JSON output (``scene --json``): the run_scene dict plus ``startup_s``; ``null`` means "no
value" (e.g. t_crossover when the scene is never evaporation-limited); non-finite floats,
which JSON cannot hold, are the strings ``"inf"``, ``"-inf"`` and ``"nan"``.  Finite floats
are printed with full (repr) precision, so they read back bit for bit.
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import os
import shlex
import signal
import sys
import time
from pathlib import Path

from solver.policy import DEFAULT_POLICY
from sweep import scene as _scene
from sweep import warm
from sweep.cli import fit as fit_cli
from sweep.cli import lab as lab_cli
from sweep.cli.args import (  # noqa: F401  (re-exported: sweep.cli.commands is where users and tests look)
    PROG,
    SCENE_OPTIONS,
    VALUE_OPTIONS,
    InputError,
    allowed,
    fmt,
    from_jsonable,
    join_negative_values,
    jsonable,
    opt,
    parse_number,
    scene_from_args,
)
from sweep.scene import PARAMS
from sweep.units import dimensional_twins
from sweep.version import __version__

_fmt = fmt
_parse_number = parse_number
# A solve keeps at most max_steps (solver.policy) accepted steps, plus the row of t = 0: more rows
# never fill.
TRACE_ROWS_RANGE = (1, DEFAULT_POLICY.max_steps + 1)


TRACE_HEADER = "t,a,F_d,phi_surface,max_r_s_theta,mu_surface,capped"


def _trace_target(args):
    """The --trace path (None without it), checked with --trace-rows before any work."""
    lo, hi = TRACE_ROWS_RANGE
    allowed_rows = f"allowed: whole numbers in [{lo}, {hi}]"
    try:
        x = float(args.trace_rows)
    except ValueError:
        raise InputError(f"--trace-rows {args.trace_rows!r} is not a number; {allowed_rows}") from None
    if not math.isfinite(x) or x != int(x):
        raise InputError(f"--trace-rows {args.trace_rows!r} is not a whole number; {allowed_rows}")
    n = args.trace_rows = int(x)
    if not lo <= n <= hi:
        why = (
            "a trace needs at least one row"
            if n < lo
            else f"a solve keeps at most {DEFAULT_POLICY.max_steps} accepted steps, plus t = 0"
        )
        raise InputError(
            f"--trace-rows {n} is {'below' if n < lo else 'above'} {lo if n < lo else hi} ({why}); {allowed_rows}"
        )
    if args.trace is None:
        return None
    path = Path(args.trace)
    where = "allowed: a file path in an existing, writable directory"
    if path.is_dir():
        raise InputError(f"--trace {args.trace} is a directory; {where}")
    parent = path.parent
    if not parent.is_dir():
        raise InputError(f"--trace {args.trace}: directory {str(parent)!r} does not exist; {where}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"--trace {args.trace}: directory {str(parent)!r} is not writable; {where}")
    if path.exists() and not os.access(path, os.W_OK):
        raise InputError(f"--trace {args.trace}: the existing file is not writable; {where}")
    return path


def _write_trace(path: Path, trace) -> None:
    """The trace as CSV, atomically: a failed write leaves no partial file (nor clobbers an old one)."""
    import numpy as np

    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        # per accepted step of the (finest) grid: the time series of the paper's Figs. 4-6
        np.savetxt(tmp, trace, delimiter=",", header=TRACE_HEADER, comments="", fmt="%.17g")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _quasi_static_path(scene, trace_rows: int) -> bool:
    """run_scene takes the closed-form quasi-static model for this scene (its one rule)."""
    from solver.resolution import uses_quasi_static

    return uses_quasi_static(scene, trace_rows, DEFAULT_POLICY)


WARN_SECONDS = 30.0


def estimated_seconds(scene, trace_rows: int = 0):
    """(seconds, what): solver.cost.estimated_seconds with the words for the warning line."""
    from solver.cost import estimated_seconds as _estimate

    sec, grid, how = _estimate(scene, DEFAULT_POLICY, _quasi_static_path(scene, trace_rows))
    if grid is None:
        return sec, how
    return sec, f"{grid}, rtol {_scene.show(scene.rtol)}, {how}"


def _duration(sec: float) -> str:
    if sec < 120:
        return f"{sec:.0f} s"
    if sec < 7200:
        return f"{sec / 60:.0f} min"
    return f"{sec / 3600:.0f} h"


def _compiled(disp) -> bool:
    """The numba dispatcher has a build loaded in this process or in its on-disk cache
    (execute.compiled_kinds)."""
    from sweep.pipeline.execute import compiled_kinds

    return bool(compiled_kinds(disp))


def cold_solver(scene, trace_rows: int = 0):
    """What a first run must compile for this scene, in words, or None when the compiled
    solver is loaded or in numba's cache (or when that cannot be told: numba internals)."""
    try:
        if _quasi_static_path(scene, trace_rows):
            return None  # the closed form compiles in about a second
        if scene.grid == "paper":
            from kernels.eulerian import loop

            return None if _compiled(loop.solve_loop) else "the paper-grid scheme, ~10 s"
        from kernels import solve

        return None if _compiled(solve.solve_scene) else "the solver, ~20 s"
    except Exception:  # noqa: BLE001 -- numba's cache layout is internal: when unsure, say nothing
        return None


def _warm_up(scene, trace_rows: int) -> None:
    """Load (or compile) the kernels this scene calls, with their argument types, so that the
    timed solve's first call is a steady-state one."""
    if _quasi_static_path(scene, trace_rows):
        from solver.driver import run_quasi_static

        run_quasi_static(scene, DEFAULT_POLICY)  # closed form: microseconds once loaded
        return
    from sweep.pipeline.execute import warm

    warm([scene])  # a 16-cell free-drying scene with the same method and grid


def _cache_where() -> str:
    """Numba's cache directory (kernels/__init__.py chooses it)."""
    import numba

    import kernels  # noqa: F401  (sets numba.config.CACHE_DIR)

    return numba.config.CACHE_DIR


def _note(text: str) -> None:
    print(f"{PROG} scene: {text}", file=sys.stderr, flush=True)


def cmd_scene(args) -> int:
    if getattr(args, "stages", None) is not None:  # a protocol in stages (sweep.cli.protocol)
        from sweep.cli.protocol import cmd_scene_stages

        return cmd_scene_stages(args)
    scene, scales = lab_cli.scene_from_lab_args(args)  # dimensionless options, or lab units (+ scales)
    trace_path = _trace_target(args)
    rows = args.trace_rows if trace_path is not None else 0
    est, what = estimated_seconds(scene, rows)
    if est >= WARN_SECONDS:
        _note(
            f"warning: this scene may take {'minutes' if est < 3600 else 'hours'} (~{_duration(est)} estimated: "
            f"{what}); Ctrl-C stops it"
        )
    cold = cold_solver(scene, rows)
    if cold is not None:
        _note(f"compiling kernels (first run only: {cold}; numba caches them in {_cache_where()})")
    _warm_up(scene, rows)
    t_solve = time.perf_counter()
    result = _scene.run_scene(scene, trace_rows=rows).to_dict()
    result["startup_s"] = t_solve - args.t_start
    if scales is not None:  # lab units given: fd_star, tau_s and every dimensional twin (SI and mm, h, kPa)
        result = dimensional_twins(result, scales, scene)
    for w in result.get("warnings", ()):  # the result does not meet rtol (also in the JSON: warnings)
        print(f"warning: {w}", file=sys.stderr)
    trace = result.pop("trace", None)
    if args.json:
        print(json.dumps(jsonable(result), allow_nan=False), flush=True)
    else:
        width = max(len(k) for k in result)
        for k, v in result.items():
            print(f"{k:<{width}}  {_fmt(v)}")
        sys.stdout.flush()
    if trace_path is not None:
        try:
            _write_trace(trace_path, trace)
        except OSError as e:  # checked before the solve: this is the disk, not the input
            _note(f"error: cannot write the trace {trace_path}: {e.strerror or e}")
            return 1
        print(f"wrote {trace_path} ({len(trace)} steps)", file=sys.stderr)
    return 0 if result.get("status_code", 0) == 0 else 3


def cmd_run(args) -> int:
    # the run and its exit statuses are in sweep/pipeline/runner.py (also the Python API, sweep.run_study)
    from sweep.cli import run

    return run.cmd_run(args)


def cmd_cluster_script(args) -> int:
    from sweep.cli import run

    return run.cmd_cluster_script(args)


STUDY_HELP = "a study TOML file, or the name of a shipped study (see the studies command); a file that exists wins"


def cmd_studies(args) -> int:
    """One line per shipped study: name, scenes, title (sweep.pipeline.study.shipped_studies)."""
    from sweep.pipeline.study import StudyError, load_study, shipped_studies

    rows = []
    for name, path in shipped_studies().items():
        try:
            study = load_study(path)
        except StudyError as e:  # a broken shipped file is a packaging error, said in its line
            rows.append((name, "?", f"cannot be loaded: {e}"))
            continue
        rows.append((name, f"{len(study.scenes):,} scenes", study.title))
    if not rows:
        print(f"{PROG} studies: no shipped studies found (the package data sweep/studies is missing)", file=sys.stderr)
        return 1
    wn, ws = (max(len(r[i]) for r in rows) for i in (0, 1))
    for name, n, title in rows:
        print(f"{name:<{wn}}  {n:>{ws}}  {title}")
    return 0


def cmd_warm(args) -> int:
    return warm.main(["--quiet"] if args.quiet else [])


def cmd_plot(args) -> int:
    """Exit status: 0 the figure is written; 2 bad input (a file that is not a plottable gelsweep
    result, an --out that cannot be written): one line naming the file, nothing written; 3 the
    figure is written but a result holds failed scenes (left out of the figure)."""
    from sweep.plot import PlotError, plot_result

    src = Path(args.result)
    out = Path(args.out) if args.out else src.with_suffix(".png")
    try:
        failed = plot_result(src, out, compare=[Path(c) for c in (args.compare or [])])
    except PlotError as e:
        raise InputError(str(e)) from None
    print(f"wrote {out}", file=sys.stderr)
    for path, n, m in failed:
        print(
            f"warning: {path}: {n} of {m} scenes failed and are left out of the figure (see variables status, message)",
            file=sys.stderr,
        )
    return 3 if failed else 0


def _field_times(args, scene):
    """The --times (scene.times, parsed and checked with the scene) or --log-times of ``fields``
    (exactly one), checked (sweep.analysis.fields.check_times)."""
    from sweep.analysis.fields import FieldsError, check_times, log_times

    if (args.times is None) == (args.log_times is None):
        raise InputError(
            "give exactly one of --times T1,T2,... and --log-times A,B,N; allowed: times >= 0, or "
            "0 < A < B and N in [2, 1999] (t = 0 and N log-spaced times)"
        )
    try:
        if args.times is not None:
            return check_times(scene.times)
        parts = [x for x in args.log_times.split(",")]
        if len(parts) != 3:
            raise InputError(f"--log-times {args.log_times}: give A,B,N; allowed: 0 < A < B and N in [2, 1999]")
        try:
            a, b, n = float(parts[0]), float(parts[1]), float(parts[2])
        except ValueError:
            raise InputError(
                f"--log-times {args.log_times}: A, B and N must be numbers; allowed: 0 < A < B and N in [2, 1999]"
            ) from None
        if not (math.isfinite(n) and n == int(n)):
            raise InputError(f"--log-times {args.log_times}: N is not a whole number; allowed: N in [2, 1999]")
        return check_times(log_times(a, b, int(n)))
    except FieldsError as e:
        raise InputError(str(e)) from None


def cmd_fields(args) -> int:
    """Exit status: 0 the fields file is written and the scene's status is ok; 2 bad input (scene
    options, times, --out): one line, nothing run or written; 3 the file is written but the
    scene's status is not ok (its fields hold the states the run reached, NaN after)."""
    from sweep.analysis.fields import FieldsError, check_out, scene_fields
    from sweep.pipeline.result import write_atomic

    scene, scales = lab_cli.scene_from_lab_args(args)
    times = _field_times(args, scene)
    try:
        if scene.grid == "paper":
            raise FieldsError(
                "--grid paper has no fields (the paper's Eulerian scheme keeps no snapshots); "
                "allowed: --grid clustered or uniform"
            )
        check_out(args.out)
    except FieldsError as e:
        raise InputError(str(e)) from None
    from sweep.pipeline.execute import fields_compiled

    if fields_compiled(scene.method) is False:  # None (cannot tell): say nothing
        print(
            f"{PROG} fields: compiling kernels (first run only: the solver and its snapshot kernel, ~20 s; "
            f"numba caches them in {_cache_where()})",
            file=sys.stderr,
            flush=True,
        )
    ds = scene_fields(scene, times, scales=scales)
    ds.attrs["history"] = shlex.join([PROG, *args.argv])
    for w in filter(None, ds.attrs.get("warnings", "").split("; ")):
        print(f"warning: {w}", file=sys.stderr)
    write_atomic(ds, args.out)
    print(
        f"wrote {args.out} ({ds.sizes['time']} times, {ds.sizes['R']} points, {ds.sizes['t_step']} steps)",
        file=sys.stderr,
    )
    return 0 if ds.attrs.get("status_code", 0) == 0 else 3


class ArgError(Exception):
    """An argparse error of the parser ``prog``: printed by main() as one line, exit status 2."""

    def __init__(self, prog: str, message: str):
        super().__init__(message)
        self.prog, self.message = prog, message


class _Parser(argparse.ArgumentParser):
    """argparse with its errors raised (main() prints one line) instead of usage + exit."""

    def error(self, message):
        raise ArgError(self.prog, message)


def _scene_help(p) -> str:
    # argparse expands %-formats in help strings
    return f"{p.meaning} [units: {p.units}]; default {p.default_words()}; allowed: {p.allowed()}".replace("%", "%%")


def add_scene_options(parser, skip=()) -> None:
    """The Scene parameters as options (meaning, units, default and range from sweep.scene.PARAMS)."""
    for name, prm in PARAMS.items():
        if name in skip:
            continue
        meta_ = "X|inf" if name == "fd_star" else "T1,T2,..." if name == "times" else name.upper()
        parser.add_argument(prm.option, dest=name, metavar=meta_, help=_scene_help(prm))


def build_parser() -> argparse.ArgumentParser:
    from sweep.cli import protocol as protocol_cli

    p = _Parser(
        prog=PROG,
        description=__doc__.split("\n")[0],
        epilog="exit status: 0 ok; 2 bad input (nothing run or written); 3 some scene(s) failed "
        "or were lost (the others kept); 130 interrupted; 1 internal error",
    )
    p.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = p.add_subparsers(
        dest="command",
        required=True,
        metavar="{scene,run,plot,critical,protocol,fit,fields,cluster-script,studies,warm}",
    )

    s = sub.add_parser(
        "scene",
        help="run one scene and print its observables",
        description="Run one scene and print its observables (the run_scene dict, plus "
        "startup_s).  Parameters: dimensionless, in the paper's scales.",
        epilog="together: " + "; ".join(_scene.JOINT_RULES).replace("%", "%%") + ".  exit status: 0 "
        "the scene's status is ok; 2 bad input (nothing run or written); 3 the scene's status "
        "is not ok (its result is printed); 130 interrupted",
    )
    add_scene_options(s)
    lab_cli.add_scale_options(s)
    s.add_argument("--json", action="store_true", help="print one JSON object (inf/nan as strings, None as null)")
    s.add_argument(
        "--trace", metavar="FILE.csv", help=f"also write the time series per accepted step as CSV ({TRACE_HEADER})"
    )
    s.add_argument(
        "--trace-rows",
        default="200000",
        metavar="N",
        help=f"at most N trace rows (default 200000; allowed: whole numbers in "
        f"[{TRACE_ROWS_RANGE[0]}, {TRACE_ROWS_RANGE[1]}])",
    )
    protocol_cli.add_stages_option(s)
    s.set_defaults(func=cmd_scene)

    r = sub.add_parser("run", help="run a study (a file, or a shipped study by name) into a netCDF result")
    r.add_argument("study", metavar="STUDY", help=STUDY_HELP)
    r.add_argument("--out", required=True, metavar="RESULT.nc")
    r.add_argument("--scheduler", metavar="ADDRESS", help="use an existing dask scheduler, e.g. tcp://host:8786")
    r.add_argument(
        "--workers", type=int, metavar="N", help="LocalCluster worker processes (default 2); 0 = in-process, no dask"
    )
    r.add_argument("--resume", action="store_true", help="reuse finished scenes from RESULT.nc.partial/")
    r.add_argument("--restart", action="store_true", help="discard an existing checkpoint and start over")
    r.add_argument(
        "--batch",
        type=int,
        metavar="K",
        help="scenes per task (default: the study's, else sized from the scenes' estimated cost)",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument(
        "--cluster",
        metavar="FILE.toml",
        help="run on an HPC job queue: a [cluster] table (docs/cluster.md); overrides the study's",
    )
    r.set_defaults(func=cmd_run)

    q = sub.add_parser("plot", help="plot a result (kind chosen from its attributes)")
    q.add_argument("result", metavar="RESULT.nc")
    q.add_argument("--out", metavar="PNG")
    q.add_argument(
        "--compare",
        action="append",
        metavar="OTHER.nc",
        help="overlay another max-stress-curve result (e.g. the paper's grid); repeatable",
    )
    q.set_defaults(func=cmd_plot)
    c = lab_cli.add_critical_parser(sub, add_scene_options)
    pr = protocol_cli.add_protocol_parser(sub, add_scene_options)
    f = fit_cli.add_fit_parser(sub)
    d = sub.add_parser(
        "fields",
        help="space-time fields of one scene into a netCDF file",
        description="Solve one scene and write its fields (phi_f, J, u_s, s_r, s_theta, p, mu_f, "
        "total stresses) at exactly the given times, and its time series per accepted "
        "step, as netCDF (sweep.analysis.fields: the layout).  Plot with gelsweep plot.",
        epilog="exit status: 0 written, the scene's status is ok; 2 bad input (nothing run or "
        "written); 3 written, the scene's status is not ok; 130 interrupted",
    )
    add_scene_options(d)  # its --times are the field times (and the times of a_at)
    lab_cli.add_scale_options(d)
    d.add_argument("--log-times", metavar="A,B,N", help="t = 0 and N times log-spaced from A to B")
    d.add_argument("--out", required=True, metavar="SCENE.nc")
    d.set_defaults(func=cmd_fields)
    k = sub.add_parser("cluster-script", help="print the HPC job script `run` would submit (docs/cluster.md)")
    k.add_argument("study", metavar="STUDY", help=STUDY_HELP)
    k.add_argument("--cluster", metavar="FILE.toml", help="a [cluster] table; overrides the study's")
    k.set_defaults(func=cmd_cluster_script)
    t = sub.add_parser(
        "studies",
        help="list the shipped studies (run one by name: run NAME --out RESULT.nc)",
        description="List the example studies shipped with the package, one line each: name, number of "
        "scenes, title.  Run one by name with run NAME --out RESULT.nc.",
    )
    t.set_defaults(func=cmd_studies)
    w = sub.add_parser(
        "warm",
        help="compile the kernels into numba's cache ahead of the first run",
        description="Compile every kernel a study can need (the default solver, every stepper, the "
        "paper's grid, the quasi-static model, the fields build) into numba's cache, so that the first "
        "scene or run starts solving at once; prints one line (where the cache is, how long it took).  "
        "Once per install and kernel change; ~1 min cold, ~2 s when already compiled.",
    )
    w.add_argument("--quiet", action="store_true", help="print nothing unless it compiled")
    w.set_defaults(func=cmd_warm)
    p.subcommands = {
        "scene": s,
        "run": r,
        "plot": q,
        "critical": c,
        "protocol": pr,
        "fit": f,
        "fields": d,
        "cluster-script": k,
        "studies": t,
        "warm": w,
    }
    return p


def _unrecognised(parser, command: str, extra) -> ArgError:
    """The first token the subcommand does not know, named, with the options it does know."""
    sp = parser.subcommands[command]
    known = [o for a in sp._actions for o in a.option_strings if o.startswith("--")]
    tok = extra[0]
    if tok.startswith("-"):
        flag = tok.split("=", 1)[0]
        near = difflib.get_close_matches(flag, known, n=1)
        hint = f" (did you mean {near[0]}?)" if near else ""
        return ArgError(sp.prog, f"unknown option {flag}{hint}; allowed: {', '.join(known)}")
    return ArgError(sp.prog, f"unexpected argument {tok!r}; see {sp.prog} --help")


# every option that takes a value, of every subcommand (for join_negative_values)
ALL_VALUE_OPTIONS = VALUE_OPTIONS | lab_cli.LAB_VALUE_OPTIONS | {"--free", "--fix", "--plot"}


def _sigterm(signum, frame):
    raise KeyboardInterrupt


def _process_age():
    """Seconds since this process started (Linux /proc, 10 ms resolution), or None."""
    try:
        with open("/proc/self/stat") as f:
            fields_ = f.read().rsplit(")", 1)[1].split()
        start = int(fields_[19]) / os.sysconf("SC_CLK_TCK")  # field 22: start time after boot
        age = time.clock_gettime(time.CLOCK_BOOTTIME) - start
    except (OSError, ValueError, IndexError, AttributeError):
        return None
    return age if 0.0 <= age < 3600.0 else None


def main(argv=None) -> int:
    # startup_s counts from the process start when run as the command, else from this call
    t_start = time.perf_counter() - ((_process_age() or 0.0) if argv is None else 0.0)
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args, extra = parser.parse_known_args(join_negative_values(argv, ALL_VALUE_OPTIONS))
        if extra:
            raise _unrecognised(parser, args.command, extra)
    except ArgError as e:
        msg = e.message if "; " in e.message else f"{e.message}; see {e.prog} --help"
        print(f"{e.prog}: error: {msg}", file=sys.stderr)
        return 2
    args.argv = argv
    args.t_start = t_start
    prev = signal.signal(signal.SIGTERM, _sigterm) if args.command == "run" else None
    try:
        return args.func(args)
    except InputError as e:
        print(f"{PROG} {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("\ninterrupted", file=sys.stderr)
        return 130
    finally:
        if prev is not None:
            signal.signal(signal.SIGTERM, prev)
