"""``python -m sweep fit DATA.csv [DATA2.csv ...] --free NAMES [--fix NAME=VALUE ...] [--json] [--plot FIT.png]``.

Fits the model to measured a(t) curves (sweep.analysis.fit): see ``python -m sweep fit --help`` and the
README section "Fitting a measured bead".  ``sweep.cli.commands`` adds it as ``python -m sweep fit``.

Exit status (the CLI's policy): 0 the fit converged (warnings, e.g. about identifiability, are
part of a good result); 2 bad input (parameters, conditions, units, files, data): one line on
stderr, nothing run, nothing written; 3 the fit ran but did not succeed (status "failed": a scene
failed where no other step was possible; "not_converged": the solve budget ran out; the JSON
and the plot of the last point are still given for not_converged); 130 interrupted; 1 an
unexpected internal error.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from sweep.analysis.fit import (
    ALLOWED_WORDS,
    EXAMPLES,
    MAX_SOLVES,
    PARAMS,
    FitInputError,
    fit,
    load_experiment,
    parse_value,
)
from sweep.cli import args as _cli
from sweep.units import Scales, UnitsError, quantity

# the value options of the rest of the CLI that set a fit parameter: the same as --fix NAME=VALUE
PARAM_OPTIONS = {
    "--a-d": "a_d",
    "--k0": "k0",
    "--drying-rate": "drying_rate",
    "--omega-ratio": "omega_ratio",
    "--alpha": "alpha",
    "--chi": "chi",
    "--beta": "beta",
    "--fd-star": "fd_star",
}
# scale constants (fixed only): option -> (Scales field, units kind)
SCALE_OPTIONS = {
    "--temperature": ("T", "temperature"),
    "--eta": ("eta", "viscosity"),
    "--omega-f": ("Omega_f", "volume"),
}
CONDITION_OPTIONS = {"--rh0": "rh0", "--rh": "rh", "--mu0": "mu0", "--mu": "mu"}
PLOT_SUFFIXES = (".png", ".pdf", ".svg")

HELP_FREE = (
    "free parameters, comma-separated: " + ALLOWED_WORDS + "; with several files a name is shared by all "
    "of them (one k0 for all beads) and NAME@each gives one value per file, e.g. omega_ratio@each,k0"
)


def _dest(option):
    return "opt_" + option.lstrip("-").replace("-", "_")


def add_fit_parser(subparsers):
    """The ``fit`` subcommand."""
    p = subparsers.add_parser(
        "fit",
        help="fit the model to measured a(t) curves (values with standard errors)",
        description="Fit material parameters (and evaporation rate, dry radius, time offset) to measured bead radii "
        "against time, by bounded least squares on the model's a(t) at the data times. Data: CSV with a "
        "header naming each column and its unit, e.g. 'time [min], radius [mm]' (or diameter; optional "
        "sigma [mm]); conditions and per-bead values may also sit in DATA.toml beside DATA.csv.",
    )
    p.add_argument("data", nargs="+", metavar="DATA.csv")
    p.add_argument("--free", required=True, metavar="NAMES", help=HELP_FREE)
    p.add_argument(
        "--fix",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a fixed value for all files, with its unit where it has one, e.g. a_d=0.80mm, k0=8e-20m^2, "
        "drying_rate=0.28mm/h, chi=0.45 (repeatable)",
    )
    p.add_argument(
        "--start",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="starting value of a free parameter instead of the paper's procedure (repeatable)",
    )
    p.add_argument(
        "--kind",
        metavar="swelling|drying",
        help="the kind of every curve (default: from the conditions, else the trend of the data)",
    )
    g = p.add_argument_group("conditions (for every file; DATA.toml beside a file overrides them for that file)")
    g.add_argument(
        "--rh0",
        dest=_dest("--rh0"),
        metavar="RH",
        help="relative humidity of the initial state, e.g. 60%% (default: 60%% for swelling, the paper's "
        "assumption; 100%% for drying)",
    )
    g.add_argument(
        "--rh",
        dest=_dest("--rh"),
        metavar="RH",
        help="relative humidity from t = 0+, e.g. 40%% (default 100%% for swelling; drying needs it)",
    )
    g.add_argument(
        "--mu0", dest=_dest("--mu0"), metavar="MU0", help="dimensionless initial chemical potential (instead of --rh0)"
    )
    g.add_argument(
        "--mu", dest=_dest("--mu"), metavar="MU", help="dimensionless ambient chemical potential (instead of --rh)"
    )
    v = p.add_argument_group("fixed values (each the same as --fix NAME=VALUE)")
    for opt, name in PARAM_OPTIONS.items():
        v.add_argument(opt, dest=_dest(opt), metavar="VALUE", help=f"{name}, e.g. {EXAMPLES[name]}")
    for opt, (fieldname, _kind) in SCALE_OPTIONS.items():
        v.add_argument(
            opt,
            dest=_dest(opt),
            metavar="VALUE",
            help=f"{fieldname} (default {getattr(Scales(), fieldname):g} SI, paper Sec. III)",
        )
    n = p.add_argument_group("numerics")
    n.add_argument(
        "--rtol", metavar="X", help="scene tolerance on a(t) (default: noise/(10 sqrt(points)), in [1e-5, 1e-3])"
    )
    n.add_argument("--cells", metavar="N", help="one fixed grid (default: chosen from the tolerance)")
    n.add_argument(
        "--max-solves",
        metavar="N",
        default=str(MAX_SOLVES),
        help=f"budget of scene solves, all included (default {MAX_SOLVES})",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object (SI values; null = no value)")
    p.add_argument(
        "--plot", metavar="FIT.png", help="data with the fitted curve and a residual panel, in the data's units"
    )
    p.set_defaults(func=cmd_fit)
    return p


def _pairs(items, option):
    out = {}
    for it in items:
        name, eq, value = it.partition("=")
        name = name.strip()
        if not eq or not name:
            raise FitInputError(
                f"{option} {it!r}: give NAME=VALUE, e.g. {option} a_d=0.80mm; names: {', '.join(PARAMS)}"
            )
        if name not in PARAMS:
            raise FitInputError(f"{option} {it!r}: {name!r} is not a parameter; allowed: {', '.join(PARAMS)}")
        if name in out:
            raise FitInputError(f"{option} {name} is given twice; give each parameter once")
        out[name] = value.strip()
    return out


def _int(text, option, lo, hi):
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise FitInputError(f"{option}: {text!r} is not a number; give a whole number in [{lo}, {hi}]") from None
    if v != int(v) or not lo <= v <= hi:
        raise FitInputError(f"{option}: {text!r}; give a whole number in [{lo}, {hi}]")
    return int(v)


def fit_inputs(args):
    """(experiments, free, fixed, conditions, start, options) from the parsed arguments; FitInputError
    for bad input (before any scene is solved)."""
    fixed = _pairs(args.fix, "--fix")
    for opt, name in PARAM_OPTIONS.items():
        val = getattr(args, _dest(opt), None)
        if val is None:
            continue
        if name in fixed:
            raise FitInputError(f"{opt} and --fix {name} give {name} twice; give it once")
        fixed[name] = parse_value(name, val, opt)  # SI from here on; messages name the option
    start = _pairs(args.start, "--start")
    conditions = {}
    if args.kind is not None:
        if args.kind not in ("swelling", "drying"):
            raise FitInputError(f"--kind {args.kind!r}; allowed: swelling, drying")
        conditions["kind"] = args.kind
    for opt, key in CONDITION_OPTIONS.items():
        val = getattr(args, _dest(opt), None)
        if val is not None:
            conditions[key] = val
    for a, b in (("rh0", "mu0"), ("rh", "mu")):
        if a in conditions and b in conditions:
            raise FitInputError(f"--{a} and --{b} exclude each other; give one of them")
    scale_kw = {}
    for opt, (fieldname, kind) in SCALE_OPTIONS.items():
        val = getattr(args, _dest(opt), None)
        if val is not None:
            try:
                scale_kw[fieldname] = quantity(val, kind, opt)
            except UnitsError as e:
                raise FitInputError(str(e)) from None
    opts = {"scales": Scales(**scale_kw), "max_solves": _int(args.max_solves, "--max-solves", 1, 10**6)}
    if args.rtol is not None:
        try:
            opts["rtol"] = float(args.rtol)
        except ValueError:
            raise FitInputError(
                f"--rtol: {args.rtol!r} is not a number; give the scene tolerance on a(t) in [1e-8, 1e-2]"
            ) from None
    if args.cells is not None:
        opts["cells"] = _int(args.cells, "--cells", 8, 20000)
    if args.plot is not None:
        out = Path(args.plot)
        if out.suffix.lower() not in PLOT_SUFFIXES:
            raise FitInputError(f"--plot {out}: give a file name ending in {', '.join(PLOT_SUFFIXES)}")
        if out.is_dir():
            raise FitInputError(f"--plot {out}: is a directory; give a file name, e.g. {out / 'fit.png'}")
        if not out.parent.is_dir():
            raise FitInputError(f"--plot {out}: directory {out.parent} does not exist")
    experiments = [load_experiment(path) for path in args.data]
    return experiments, args.free, fixed, conditions, start, opts


def cmd_fit(args) -> int:
    try:
        experiments, free, fixed, conditions, start, opts = fit_inputs(args)
        result = fit(experiments, free, fixed, conditions=conditions, start=start, **opts)
    except FitInputError as e:
        raise _cli.InputError(str(e)) from None
    d = result.as_dict()
    if args.json:
        print(json.dumps(_cli.jsonable(d), allow_nan=False))
    else:
        print(format_result(result))
    if result.status == "failed":
        print(f"python -m sweep fit: the fit failed: {result.message}", file=sys.stderr)
        return 3
    if args.plot:
        plot_fit(result, Path(args.plot))
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0 if result.status == "ok" else 3


# -- text output --------------------------------------------------------------------------------
LAB_SHOW = {"k0": ("m^2", 1.0), "drying_rate": ("mm/h", 3.6e6), "a_d": ("mm", 1e3), "t_offset": ("s", 1.0)}


def format_result(result) -> str:
    """A table of values and standard errors (lab units), the correlation matrix, RMS per file in
    its unit, solves, wall time and the warnings."""
    lines = [f"status       {result.status}: {result.message}"]
    if result.values:
        w = max(12, *(len(n) for n in result.names))
        lines.append(f"{'parameter':<{w}}  {'value':>13}  {'stderr':>11}  unit")
        for n in result.names:
            unit, f = LAB_SHOW.get(n.split("@")[0], (result.units[n], 1.0))
            se = result.stderr[n]
            shown = "-" if se is None else f"{se * f:.3g}"
            lines.append(f"{n:<{w}}  {result.values[n] * f:>13.6g}  {shown:>11}  {unit}")
        lines.append("correlation")
        lines.append(" " * w + "  " + "  ".join(f"{n[:9]:>9}" for n in result.names))
        for a in result.names:
            row = "  ".join(
                "        -" if result.correlation[a][b] is None else f"{result.correlation[a][b]:>9.4f}"
                for b in result.names
            )
            lines.append(f"{a:<{w}}  {row}")
        for e in result.experiments:
            lines.append(
                f"rms          {e['rms_data_unit']:.4g} {e['data_unit']} ({e['measured']}, {e['file']}: "
                f"{e['points']} points, {e['kind']}, {e['cells']} cells)"
            )
        if result.chi2 is not None:
            lines.append(
                f"chi2         {result.chi2:.4g} for {result.dof} degrees of freedom (standard errors from sigma)"
            )
    lines.append(f"solves       {result.solves} scene solves, {result.wall_s:.2f} s")
    for wmsg in result.warnings:
        lines.append(f"warning: {wmsg}")
    return "\n".join(lines)


# -- plot ---------------------------------------------------------------------------------------
def plot_fit(result, out: Path) -> None:
    """One column per file: data (with sigma bars) and the fitted curve above, data - model below,
    both in the data's own units (time unit and radius or diameter as measured)."""
    from sweep.plot import pyplot

    plt = pyplot()
    n = len(result.curves)
    fig, axes = plt.subplots(
        2, n, figsize=(5.0 * n, 5.5), sharex="col", squeeze=False, gridspec_kw={"height_ratios": [3, 1]}
    )
    for j, c in enumerate(result.curves):
        cv = c["curve"]
        ft, fl = cv.time_factor, cv.length_factor
        t = c["t"] / ft
        top, bot = axes[0, j], axes[1, j]
        if c["sigma"] is not None:
            top.errorbar(t, c["a"] / fl, yerr=c["sigma"] / fl, fmt="o", ms=3, label="data")
        else:
            top.plot(t, c["a"] / fl, "o", ms=3, label="data")
        top.plot(c["t_dense"] / ft, c["model_dense"] / fl, "-", label="fit")
        top.set_ylabel(f"{cv.measured} [{cv.length_unit}]")
        top.set_title(f"{c['label']} ({result.status})", fontsize=10)
        top.legend(fontsize=8)
        res = (c["a"] - c["model"]) / fl
        bot.axhline(0.0, color="0.5", lw=0.8)
        bot.plot(t, res, "o", ms=3)
        bot.set_ylabel(f"data - fit [{cv.length_unit}]")
        bot.set_xlabel(f"time [{cv.time_unit}]")
    lines = []
    for k in result.names:
        unit, f = LAB_SHOW.get(k.split("@")[0], (result.units[k], 1.0))
        se = result.stderr[k]
        lines.append(
            f"{k} = {result.values[k] * f:.4g}"
            + ("" if se is None else f" ± {se * f:.2g}")
            + ("" if unit == "1" else f" {unit}")
        )
    axes[0, 0].text(
        0.98,
        0.5,
        "\n".join(lines),
        transform=axes[0, 0].transAxes,
        ha="right",
        va="center",
        fontsize=8,
        bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.8"},
    )
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
