"""``scene --stages FILE.toml`` (a protocol: sweep.protocol) and the ``protocol`` command (the
stress-limited drying schedule: sweep.analysis.schedule).

Exit status as every command: 0 ok; 2 bad input (one line, nothing run or written); 3 the work
ran but failed (a stage did not finish; ``protocol``: verdict "failed").
"""

from __future__ import annotations

import json
import math
import sys
import time

from sweep.cli import args as _cli
from sweep.cli import lab as lab_cli
from sweep.units import Scales, UnitsError, dimensional_twins, rh_from_mu

# options of ``scene`` that a stage file sets per stage
STAGE_OWNED = {"mu": "--mu", "fd_star": "--fd-star", "rh": "--rh", "drying_rate": "--drying-rate"}


def add_stages_option(parser):
    """``--stages FILE.toml`` of ``scene`` (cmd_scene hands such a run to cmd_scene_stages)."""
    parser.add_argument(
        "--stages",
        metavar="FILE.toml",
        help="a protocol: the stages of a stage file (sweep.protocol), the gel's state carried from stage to stage",
    )


def protocol_from_args(args):
    """(Protocol, Scales or None) from --stages and the other scene options (which override the
    file's base scene; the lab scales of the command line are under the file's)."""
    from sweep.protocol import ProtocolError, read_stage_file

    for dest, name in STAGE_OWNED.items():
        if getattr(args, dest, None) is not None:
            raise _cli.InputError(f"{name} and --stages exclude each other: each stage sets its own ambient and limit")
    kw, scales = lab_cli.scene_and_scales_from_args(args, lab_cli.base_kwargs_from_args(args))
    try:
        return read_stage_file(args.stages, overrides=kw, scales=scales)
    except ProtocolError as e:
        raise _cli.InputError(str(e)) from None


def stage_twins(result: dict, scales: Scales, p) -> dict:
    """The protocol result with lab twins: the overall ones (sweep.units.dimensional_twins; not the
    first stage's fd_star and RH, which are per stage) and per stage its RH, rate, times, stress."""
    w = p.scene.omega_ratio
    out = dimensional_twins(result, scales, p.scene)
    for k in [k for k in out if k.startswith("fd_star") or k == "rh"]:
        del out[k]
    stress = scales.stress_scale(w)
    stages = []
    for s in result.get("stages", []):
        s = dict(s)
        s["rh"] = rh_from_mu(s["mu"], w)
        s["max_s_theta_kpa"] = s["max_s_theta"] * stress * 1e-3
        if scales.a_d is not None:
            tau_h = scales.tau(w) / 3600.0
            s["rate_mm_h"] = s["fd_star"] * scales.rate_scale(w) * 3.6e6
            for key in ("t_start", "t_end", "duration", "t_max_s_theta", "t_crossover"):
                s[key + "_h"] = None if s[key] is None else s[key] * tau_h
            s["a_end_mm"] = s["a_end"] * scales.a_d * 1e3
        stages.append(s)
    out["stages"] = stages
    return out


def cmd_scene_stages(args) -> int:
    """``scene --stages FILE.toml``: the protocol's result as ``scene`` prints a scene's."""
    from sweep.pipeline.execute import warm
    from sweep.protocol import run_protocol

    if getattr(args, "trace", None) is not None:
        raise _cli.InputError("--trace is not available with --stages; allowed: --json or the table")
    p, scales = protocol_from_args(args)
    warm([p.scene])  # load the compiled solver before the timed solve (as scene does)
    t0 = time.perf_counter()
    result = run_protocol(p)
    result["startup_s"] = t0 - args.t_start
    if scales is not None:
        result = stage_twins(result, scales, p)
    for w in result.get("warnings", ()):
        print(f"warning: {w}", file=sys.stderr)
    if args.json:
        print(json.dumps(_cli.jsonable(result), allow_nan=False), flush=True)
    else:
        stages = result.pop("stages")
        width = max(len(k) for k in result)
        for k, v in result.items():
            print(f"{k:<{width}}  {_cli.fmt(v)}")
        for s in stages:
            print(
                f"stage {s['stage']}: mu {_cli.fmt(s['mu'])}, F_d* {_cli.fmt(s['fd_star'])}, "
                f"t {_cli.fmt(s['t_start'])}..{_cli.fmt(s['t_end'])}, a {s['a_start']:.6g} -> {s['a_end']:.6g}, "
                f"max s_theta {s['max_s_theta']:.6g}" + (" at the surface" if s["max_at_surface"] else " inside")
            )
    return 0 if result.get("status_code", 0) == 0 else 3


def finite_or_none(x):
    return None if x is None or not math.isfinite(x) else x


PROTOCOL_TABLE = (
    "verdict",
    "drying_time_h",
    "drying_time",
    "max_s_theta_kpa",
    "max_s_theta",
    "constant_rate_mm_h",
    "constant_fd_star",
    "constant_drying_time_h",
    "constant_drying_time",
    "speedup",
    "solves",
    "wall_s",
)


def add_protocol_parser(subparsers, add_scene_options):
    """The ``protocol`` subcommand: the stress-limited drying schedule for a fracture stress."""
    c = subparsers.add_parser(
        "protocol",
        help="the fastest drying schedule that keeps the stress at a fracture stress",
        description="The stress-limited drying schedule (piecewise-constant drying rates, each stage's "
        "rate the largest that keeps the overall max azimuthal effective stress at the fracture stress; "
        "free drying once that is below it), beside the constant critical rate, and staged recipes of "
        "2, 3 and 5 constant rates (sweep.analysis.schedule).",
        epilog="exit status: 0 ok; 2 bad input (nothing run or written); 3 no schedule (verdict failed)",
    )
    c.add_argument("--fracture-stress", required=True, metavar="STRESS", help="fracture stress, e.g. 100kPa")
    c.add_argument("--json", action="store_true", help="print one JSON object (inf/nan as strings, None as null)")
    c.add_argument(
        "--out", metavar="SCHEDULE.toml", help="write the schedule as a stage file (scene --stages replays it)"
    )
    c.add_argument(
        "--no-recipes", action="store_true", help="skip the staged recipes of 2, 3 and 5 constant rates (faster)"
    )
    lab_cli.add_uncertainty_options(c)
    add_scene_options(c)
    lab_cli.add_scale_options(c)
    c.set_defaults(func=cmd_protocol)
    return c


def _check_out(path):
    import os
    from pathlib import Path

    p = Path(path)
    where = "allowed: a file path in an existing, writable directory"
    if p.is_dir():
        raise _cli.InputError(f"--out {path} is a directory; {where}")
    if not p.parent.is_dir():
        raise _cli.InputError(f"--out {path}: directory {str(p.parent)!r} does not exist; {where}")
    if not os.access(p.parent, os.W_OK | os.X_OK):
        raise _cli.InputError(f"--out {path}: directory {str(p.parent)!r} is not writable; {where}")
    return p


PAPER_A_D_M = 0.76e-3  # m: the dry radius of the paper's Fig. 1 bead (Sec. III), protocol's default


def cmd_protocol(args) -> int:
    import os

    from sweep.analysis.critical import CriticalError
    from sweep.analysis.schedule import stress_limited_schedule
    from sweep.protocol import stage_file_text

    if getattr(args, "fd_star", None) is not None or getattr(args, "drying_rate", None) is not None:
        raise _cli.InputError("protocol finds the drying rates: do not give --fd-star or --drying-rate")
    scene, scales = lab_cli.scene_from_lab_args(args)
    if not scene.drying:
        raise _cli.InputError(
            f"protocol needs a drying scene (mu < mu0), got mu0 = {scene.mu0:g}, mu = {scene.mu:g}; "
            "allowed: --mu (or --rh) below --mu0 (--rh0)"
        )
    s = scales or Scales()
    a_d_default = s.a_d is None
    if a_d_default:
        # a schedule is a lab recipe (mm/h over hours): without --a-d it is the paper's Fig. 1 bead's,
        # said on stderr and in the JSON (a_d_default); the dimensionless schedule does not depend on it
        s = Scales(**{**s.as_dict(), "a_d": PAPER_A_D_M})
    try:
        fs = s.stress_star(args.fracture_stress, scene.omega_ratio, "--fracture-stress")
    except UnitsError as e:
        raise _cli.InputError(str(e)) from None
    out_path = _check_out(args.out) if args.out else None
    fit, conf = lab_cli.fit_from_args(args)
    if a_d_default:  # said once the input is checked (bad input stays one line)
        print(
            f"{_cli.PROG} protocol: no --a-d given: rates and times for the paper's bead, a_d = 0.76 mm "
            "(give --a-d or --a-swollen for yours)",
            file=sys.stderr,
        )
    unc = None
    try:
        if fit is not None:  # the schedule at the fitted values; the constant rate's interval beside it
            from sweep.analysis.uncertainty import apply_fit, critical_with_uncertainty

            unc = critical_with_uncertainty(scene, args.fracture_stress, s, fit, conf)
            scene, s = apply_fit(scene, s, fit["values"])
            fs = s.stress_star(args.fracture_stress, scene.omega_ratio, "--fracture-stress")
        r = stress_limited_schedule(scene, fs, s, recipes=() if args.no_recipes else (2, 3, 5))
    except CriticalError as e:
        raise _cli.InputError(str(e)) from None
    if unc is not None:
        for k in lab_cli.UNCERTAINTY_TABLE + ("critical_fd_star_interval", "safe_fd_star", "params_used"):
            r[k] = unc.get(k)
        r["drying_time_interval"] = None  # not propagated: each point would be a whole schedule search
    p = r.pop("protocol")
    if out_path is not None and p is not None:
        text = stage_file_text(
            p,
            s,
            comment=f"stress-limited drying schedule for fracture stress {args.fracture_stress} (gelsweep protocol)",
        )
        tmp = out_path.with_name(f".{out_path.name}.{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, out_path)
        print(f"wrote {out_path} ({len(p.stages)} stages)", file=sys.stderr)
    for x in r["staged"]:
        x.pop("stage_file", None)
    r["scene"] = {k: getattr(scene, k) for k in ("mu0", "mu", "beta", "omega_ratio", "alpha", "chi", "rtol")}
    r["scales"] = s.as_dict()
    r["a_d_default"] = a_d_default
    if args.json:
        print(json.dumps(_cli.jsonable(r), allow_nan=False))
    else:
        width = max(len(k) for k in PROTOCOL_TABLE)
        for k in PROTOCOL_TABLE:
            print(f"{k:<{width}}  {_cli.fmt(r[k])}")
        for x in r["staged"]:
            print(f"{x['stages']} stages: drying time {_cli.fmt(x.get('drying_time_h') or x.get('drying_time'))}")
        print(r["message"])
    return 0 if r["verdict"] != "failed" else 3
