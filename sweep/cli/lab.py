"""Lab-unit command-line options (of ``scene`` and ``critical``) and the ``critical`` command.

Scale options (``add_scale_options``), each a quantity with its unit ("0.76mm" or "0.76 mm"):
  --a-d LENGTH | --a-swollen LENGTH   dry radius, or the radius in pure water (a_d = a_swollen/a_eq(mu*=0))
  --drying-rate SPEED                 evaporation limit, e.g. 0.284mm/h (instead of --fd-star)
  --rh0 RH, --rh RH                   relative humidity before / from t = 0+ ("40 %", "40%", "0.4";
                                      instead of --mu0 / --mu): mu* = ln(RH) / omega_ratio
  --k0 AREA, --temperature TEMP, --eta VISCOSITY, --omega-f VOLUME   override the paper's Sec. III values
Without any of them the scene is dimensionless exactly as before.

``python -m sweep critical --fracture-stress 100kPa [--json] [scene options] [scale options]``
prints the critical drying rate (sweep.analysis.critical.critical_rate) as one JSON object or a table.

Exit status (the CLI's policy): 0 everything ok (a verdict critical / cracks-at-any-rate /
never-cracks; for ``scene``, the scene's status is ok); 2 bad input, one line on stderr, nothing
run; 3 the work ran but failed (``critical``: verdict "failed", e.g. a scene failed or no bracket
was found; ``scene``: the scene's status is not ok); 130 interrupted; 1 an unexpected internal error.
"""

from __future__ import annotations

import argparse
import copy
import json
from dataclasses import fields

from sweep.cli import args as _cli
from sweep.units import Scales, UnitsError, a_d_from_swollen, mu_from_rh, quantity, relative_humidity

# option -> (dest, kind, metavar, help)
SCALE_OPTIONS = {
    "--a-d": ("a_d", "length", "LENGTH", "dry radius a_d, e.g. 0.76mm"),
    "--a-swollen": (
        "a_swollen",
        "length",
        "LENGTH",
        "radius in pure water (RH 100 %%); a_d = a_swollen / a_eq(mu*=0) (instead of --a-d)",
    ),
    "--drying-rate": ("drying_rate", "speed", "SPEED", "evaporation limit, e.g. 0.284mm/h (instead of --fd-star)"),
    "--rh0": ("rh0", "fraction", "RH", "relative humidity of the initial state, e.g. '100 %%' (instead of --mu0)"),
    "--rh": ("rh", "fraction", "RH", "relative humidity from t = 0+, e.g. 40%% or 0.4 (instead of --mu)"),
    "--k0": ("k0", "area", "AREA", "permeability scale (default 8.0e-20 m^2, paper Sec. III)"),
    "--temperature": ("temperature", "temperature", "TEMP", "temperature (default 295 K, paper Sec. III)"),
    "--eta": ("eta", "viscosity", "VISCOSITY", "fluid viscosity (default 1e-3 Pa s, paper Sec. III)"),
    "--omega-f": ("omega_f", "volume", "VOLUME", "volume per fluid molecule (default 2.99e-29 m^3, paper Sec. III)"),
}
# dest -> the Scales field it sets
SCALE_FIELDS = {"k0": "k0", "temperature": "T", "eta": "eta", "omega_f": "Omega_f"}
# options whose value may start with "-" ("-5 degC", or a wrong "-1mm" we want to report, not misparse)
LAB_VALUE_OPTIONS = set(SCALE_OPTIONS) | {"--fracture-stress"}


def add_scale_options(parser: argparse.ArgumentParser) -> None:
    """Add the lab-unit options (values are strings, parsed by scene_and_scales_from_args)."""
    g = parser.add_argument_group("lab units (quantities with units, e.g. 0.76mm, 0.284mm/h, 40%, 295K)")
    length = g.add_mutually_exclusive_group()
    for name, (dest, _, metavar, help_) in SCALE_OPTIONS.items():
        (length if name in ("--a-d", "--a-swollen") else g).add_argument(name, dest=dest, metavar=metavar, help=help_)


def _default(name):
    from sweep.scene import Scene

    return {f.name: f.default for f in fields(Scene)}[name]


def scene_and_scales_from_args(args, base_kwargs: dict):
    """(Scene keywords, Scales or None) from the lab options on ``args`` and the Scene keywords
    already parsed from the dimensionless options (``base_kwargs``; absent = Scene default).

    Computes mu0 from --rh0, mu from --rh, a_d from --a-swollen, fd_star from --drying-rate.
    Scales is None when no scale option (--a-d, --a-swollen, --drying-rate, --k0, --temperature,
    --eta, --omega-f) was given.  Raises sweep.cli.commands.InputError (one line naming the option).
    """
    kw = dict(base_kwargs)
    given = {dest: getattr(args, dest, None) for dest, *_ in SCALE_OPTIONS.values()}
    try:
        for lab, dim, opt in (("rh0", "mu0", "--mu0"), ("rh", "mu", "--mu"), ("drying_rate", "fd_star", "--fd-star")):
            if given[lab] is not None and dim in kw:
                raise UnitsError(f"{_opt(lab)} and {opt} exclude each other; give one of them")
        w = float(kw.get("omega_ratio", _default("omega_ratio")))
        for lab, dim in (("rh0", "mu0"), ("rh", "mu")):
            if given[lab] is not None:
                kw[dim] = mu_from_rh(relative_humidity(given[lab], _opt(lab)), w)
        scale_dests = ("a_d", "a_swollen", "drying_rate", *SCALE_FIELDS)
        if all(given[d] is None for d in scale_dests):
            return kw, None
        over = {
            SCALE_FIELDS[d]: quantity(given[d], SCALE_OPTIONS[_opt(d)][1], _opt(d))
            for d in SCALE_FIELDS
            if given[d] is not None
        }
        if given["a_d"] is not None:
            over["a_d"] = quantity(given["a_d"], "length", "--a-d")
        elif given["a_swollen"] is not None:
            a_sw = quantity(given["a_swollen"], "length", "--a-swollen")
            al = float(kw.get("alpha", _default("alpha")))
            ch = float(kw.get("chi", _default("chi")))
            over["a_d"] = a_d_from_swollen(a_sw, w, al, ch)
        scales = Scales(**over)
        if given["drying_rate"] is not None:
            if scales.a_d is None:
                raise UnitsError(
                    "--drying-rate needs the dry radius to turn a rate into F_d*; give --a-d (e.g. "
                    "0.76mm) or --a-swollen"
                )
            kw["fd_star"] = scales.fd_star(given["drying_rate"], w, "--drying-rate")
    except UnitsError as e:
        raise _cli.InputError(str(e)) from None
    return kw, scales


def _opt(dest):
    for name, (d, *_) in SCALE_OPTIONS.items():
        if d == dest:
            return name
    raise KeyError(dest)


def base_kwargs_from_args(args) -> dict:
    """The Scene keywords typed as dimensionless options, parsed as sweep.cli.commands parses them."""
    kw = {}
    for name in _cli.SCENE_OPTIONS:
        text = getattr(args, name, None)
        if text is None:
            continue
        if name in ("method", "grid"):
            kw[name] = text
        elif name == "times":
            kw[name] = tuple(_cli.parse_number("times", p) for p in text.split(",") if p.strip())
        else:
            kw[name] = _cli.parse_number(name, text, integer=(name == "cells"))
    return kw


def scene_from_lab_args(args):
    """(Scene, Scales or None) from the dimensionless and the lab options; the Scene is built by
    sweep.cli.commands.scene_from_args (its range messages), with the lab-derived values as exact reprs."""
    kw, scales = scene_and_scales_from_args(args, base_kwargs_from_args(args))
    ns = copy.copy(args)
    derived = {"mu0": "rh0", "mu": "rh", "fd_star": "drying_rate"}
    for name, value in kw.items():
        if name == "times":
            setattr(ns, name, ",".join(repr(t) for t in value))
        elif name not in ("method", "grid"):
            setattr(ns, name, repr(value))
    try:
        return _cli.scene_from_args(ns), scales
    except _cli.InputError as e:
        msg = str(e)
        for name, lab in derived.items():
            if getattr(args, lab, None) is not None and (msg.startswith(_cli.opt(name)) or msg.startswith(name)):
                raise _cli.InputError(
                    f"{_opt(lab)} {getattr(args, lab)}: gives {name} = {kw[name]:.6g}: {msg}"
                ) from None
        raise


def add_scene_options(parser: argparse.ArgumentParser, skip=()) -> None:
    """sweep.cli.commands's scene options (as its build_parser adds them)."""
    for name in _cli.SCENE_OPTIONS:
        if name in skip:
            continue
        meta_ = "X|inf" if name == "fd_star" else "T1,T2,..." if name == "times" else name.upper()
        parser.add_argument(_cli.opt(name), dest=name, metavar=meta_, help=f"allowed: {_cli.allowed(name)}")


def add_critical_parser(subparsers, add_scene_options=add_scene_options):
    """The ``critical`` subcommand: add_scene_options(parser) adds the usual scene options."""
    c = subparsers.add_parser(
        "critical",
        help="the critical drying rate for a fracture stress",
        description="The largest evaporation limit F_d* (and drying rate in mm/h with a dry "
        "radius) at which the overall max azimuthal effective stress stays below "
        "the fracture stress.",
    )
    c.add_argument("--fracture-stress", required=True, metavar="STRESS", help="fracture stress, e.g. 100kPa")
    c.add_argument("--json", action="store_true", help="print one JSON object (inf/nan as strings, None as null)")
    add_scene_options(c)
    add_scale_options(c)
    c.set_defaults(func=cmd_critical)
    return c


CRITICAL_TABLE = (
    "verdict",
    "critical_fd_star",
    "critical_fd_star_err",
    "critical_rate_mm_h",
    "critical_rate_mm_h_err",
    "fracture_stress",
    "fracture_stress_pa",
    "stress_scale_pa",
    "max_s_theta_qs",
    "max_s_theta_free",
    "tau_s",
    "solves",
    "wall_s",
)


def cmd_critical(args) -> int:
    from sweep.analysis.critical import CriticalError, critical_rate

    if getattr(args, "fd_star", None) is not None or getattr(args, "drying_rate", None) is not None:
        raise _cli.InputError("critical searches the evaporation limit: do not give --fd-star or --drying-rate")
    scene, scales = scene_from_lab_args(args)
    s = scales or Scales()
    try:
        fs = s.stress_star(args.fracture_stress, scene.omega_ratio, "--fracture-stress")
    except UnitsError as e:
        raise _cli.InputError(str(e)) from None
    try:
        r = critical_rate(scene, fs, s)
    except CriticalError as e:
        raise _cli.InputError(str(e)) from None
    r["scene"] = {f.name: getattr(scene, f.name) for f in fields(scene) if f.name != "fd_star"}
    r["scales"] = s.as_dict()
    if args.json:
        print(json.dumps(_cli.jsonable(r), allow_nan=False))
    else:
        width = max(len(k) for k in CRITICAL_TABLE)
        for k in CRITICAL_TABLE:
            print(f"{k:<{width}}  {_cli.fmt(r[k])}")
        print(r["message"])
    return 0 if r["verdict"] != "failed" else 3
