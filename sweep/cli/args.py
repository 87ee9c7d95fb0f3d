"""What every subcommand of ``python -m sweep`` shares: option names, number parsing, the Scene
built from options, JSON with non-finite floats as strings, and the bad-input error.

``sweep.cli.commands`` (the parser and the commands) and the command modules ``sweep.cli.lab`` and
``sweep.cli.fit`` import from here, so no command module imports ``sweep.cli.commands`` back.
"""

from __future__ import annotations

import math

from sweep.scene import PARAMS, Scene, SceneError

SCENE_OPTIONS = tuple(PARAMS)
# Options that take a value; a following token such as "-5e3" is joined to them ("--mu=-5e3")
# because argparse would read it as an unknown option.
VALUE_OPTIONS = {PARAMS[n].option for n in SCENE_OPTIONS} | {
    "--trace",
    "--trace-rows",
    "--out",
    "--scheduler",
    "--workers",
    "--batch",
    "--compare",
}


def allowed(name: str) -> str:
    """The allowed set of a Scene parameter, short (quoted in CLI error messages); from PARAMS."""
    return PARAMS[name].range_text()


def opt(name: str) -> str:
    return "--" + name.replace("_", "-")


def join_negative_values(argv, value_options=None):
    """["--mu", "-5e3"] -> ["--mu=-5e3"] for value-taking options (argparse rejects the first form),
    and for an unambiguous abbreviation of one, as argparse accepts it (["--fd", "-1e4"] ->
    ["--fd=-1e4"], which argparse then reads as --fd-star, or rejects by name)."""
    value_options = VALUE_OPTIONS if value_options is None else value_options
    out, i = [], 0
    while i < len(argv):
        tok = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else None
        takes = tok in value_options or (
            tok.startswith("--") and "=" not in tok and sum(o.startswith(tok) for o in value_options) == 1
        )
        if takes and nxt is not None and len(nxt) > 1 and nxt[0] == "-" and nxt[1] != "-":
            out.append(f"{tok}={nxt}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


class InputError(ValueError):
    """Bad command-line input: reported on stderr, exit status 2, before any work."""


def parse_number(name, text, integer=False):
    t = text.strip()
    try:
        v = float(t)
    except ValueError:
        raise InputError(f"{opt(name)}: {text!r} is not a number; allowed: {allowed(name)}") from None
    if math.isnan(v):
        raise InputError(f"{opt(name)}: NaN is not a number; allowed: {allowed(name)}")
    if integer:
        if math.isinf(v) or v != int(v):
            raise InputError(f"{opt(name)}: {text!r} is not a whole number; allowed: {allowed(name)}")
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
            kw[name] = tuple(parse_number("times", p) for p in parts)
        else:
            kw[name] = parse_number(name, text, integer=(name == "cells"))
    try:
        return Scene(**kw)
    except SceneError as e:
        msg = str(e)
        first = msg.split(" ", 1)[0]
        if first in SCENE_OPTIONS:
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


def fmt(v):
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    return "-" if v is None else str(v)
