"""Protocols: a scene whose ambient and evaporation limit change in stages, the gel's state carried
from each stage to the next (swelling and drying alike, cycles included).

``Protocol`` is a frozen, hashable scene with ``stages`` (``Stage``: ambient ``mu``, limit
``fd_star`` (inf: free), ``duration`` in tau (inf: to equilibrium; the last stage only)); its
base ``scene`` carries the initial state (mu0), the material, rtol, grid and the a(t) report
times.  ``run_protocol`` solves it on the grid ladder (solver.stages): the overall observables on
the protocol's clock, their error estimates, and ``stages``, one summary per stage.

A stage file (``gelsweep scene --stages FILE.toml``) is TOML::

    rh0 = "100 %"          # the base scene: any scene parameter (mu0 = 0, beta = 1.5, times = [...]),
    a_d = "0.76 mm"        # and the lab scales (a_d or a_swollen, k0, temperature, eta, omega_f)

    [[stages]]
    rh = "40 %"            # or mu = -5e3
    drying_rate = "2 mm/h" # or fd_star = 1e4; "inf" or absent: free
    duration = "0.5 h"     # or a number in tau; "inf" or absent (last stage only): to equilibrium

Lab values need the scales (a_d for rates and times).  Every error names the key, the stage and
what is allowed (``ProtocolError``, a SceneError).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path

from solver.policy import DEFAULT_POLICY, Policy
from sweep.scene import PARAMS, Scene, SceneError, show
from sweep.units import Scales, UnitsError, a_d_from_swollen, mu_from_rh, quantity, relative_humidity, rh_from_mu


class ProtocolError(SceneError):
    """An invalid protocol or stage file; the message names the stage and key."""


@dataclass(frozen=True)
class Stage:
    """One stage: ambient chemical potential mu, evaporation limit fd_star (inf: free drying), and
    its duration in tau (inf: until the gel settles; only the last stage)."""

    mu: float
    fd_star: float = math.inf
    duration: float = math.inf


SCENE_KEYS = tuple(f.name for f in fields(Scene) if f.name not in ("mu", "fd_star"))


@dataclass(frozen=True)
class Protocol:
    """A scene in stages: ``scene`` (mu0, material, rtol, cells, times, method, grid; its mu and
    fd_star are the first stage's) and ``stages`` (a tuple of Stage)."""

    scene: Scene
    stages: tuple

    def __post_init__(self):
        stages = tuple(self.stages)
        object.__setattr__(self, "stages", stages)
        if not stages:
            raise ProtocolError("a protocol needs at least one stage; allowed: one or more [[stages]]")
        if self.scene.grid == "paper":
            raise ProtocolError(
                "grid = paper cannot run a protocol (the paper's scheme starts from a uniform state); "
                "allowed: grid clustered or uniform"
            )
        prev = self.scene.mu0
        for k, s in enumerate(stages):
            where = f"stage {k + 1}"
            PARAMS["mu"].check(PARAMS["mu"].number(s.mu), where=f" ({where})")
            fd = PARAMS["fd_star"].number(s.fd_star)
            PARAMS["fd_star"].check(fd, where=f" ({where})")
            d = s.duration
            if not (isinstance(d, (int, float)) and not isinstance(d, bool)) or not d > 0:
                raise ProtocolError(
                    f"{where}: duration = {show(d)} must be > 0; allowed: a time > 0 (or inf for the last stage)"
                )
            if math.isinf(d) and k != len(stages) - 1:
                raise ProtocolError(
                    f"{where}: duration = inf (to equilibrium) is allowed only for the last stage; give a duration"
                )
            if math.isfinite(d) and d > DEFAULT_POLICY.t_max:
                raise ProtocolError(
                    f"{where}: duration = {show(float(d))} is above {DEFAULT_POLICY.t_max:g} (the solver's t_max); "
                    "allowed: (0, 1e6] or inf"
                )
            if s.mu != prev:  # the equilibrium at the stage's ambient (Scene's joint rules)
                try:
                    self.scene.replace(mu0=prev, mu=s.mu, fd_star=fd)
                except SceneError as e:
                    raise ProtocolError(f"{where}: {e}") from None
            prev = s.mu

    def __getattr__(self, name):  # the scene's attributes (mu0, omega_ratio, ..., times, grid)
        if name in SCENE_KEYS:
            return getattr(self.scene, name)
        raise AttributeError(name)

    @property
    def drying(self) -> bool:
        return self.stages[-1].mu < self.scene.mu0

    @property
    def mu(self) -> float:
        """The last stage's ambient: where the protocol ends (swelling overall when above mu0)."""
        return self.stages[-1].mu

    @property
    def fd_star(self) -> float:
        """The most limiting stage's evaporation limit (inf when every stage dries freely): what
        the numerics policy reads of a scene's limit (drying Peclet number, time-error regime)."""
        return min(s.fd_star for s in self.stages)

    def replace(self, **changes) -> Protocol:
        stages = changes.pop("stages", self.stages)
        return Protocol(self.scene.replace(**changes) if changes else self.scene, stages)


def protocol(stages, **scene_kw) -> Protocol:
    """A Protocol from stages (Stage, or (mu, fd_star, duration) tuples) and the base scene's keywords."""
    st = tuple(s if isinstance(s, Stage) else Stage(*s) for s in stages)
    if not st:
        raise ProtocolError("a protocol needs at least one stage; allowed: one or more stages")
    try:
        base = Scene(**{**scene_kw, "mu": st[0].mu, "fd_star": st[0].fd_star})
    except ProtocolError:
        raise
    except SceneError as e:  # the first stage's ambient and limit are the base scene's mu and fd_star
        msg = str(e)
        raise ProtocolError(f"stage 1: {msg}" if msg.startswith(("mu ", "fd_star ")) else msg) from None
    return Protocol(base, st)


def single(scene: Scene) -> Protocol:
    """The scene as a one-stage protocol (to equilibrium)."""
    return Protocol(scene, (Stage(scene.mu, scene.fd_star, math.inf),))


def run_protocol(p: Protocol, trace_rows: int = 0, policy: Policy = DEFAULT_POLICY) -> dict:
    """Solve a protocol (solver.stages.run_stages: the grid ladder as for one scene); the result has
    run_scene's keys for the whole protocol and ``stages``."""
    from solver.stages import run_stages

    return run_stages(p, trace_rows, policy)


# -- stage files ------------------------------------------------------------------------------------

STAGE_KEYS = ("mu", "rh", "fd_star", "drying_rate", "duration")
SCALE_KEYS = {"a_d": "length", "a_swollen": "length", "k0": "area", "temperature": "temperature", "eta": "viscosity"}
SCALE_KEYS["omega_f"] = "volume"
SCALE_FIELD = {"temperature": "T", "omega_f": "Omega_f"}
TOP_KEYS = SCENE_KEYS + ("rh0",) + tuple(SCALE_KEYS) + ("stages",)


def _number_or_inf(x, what):
    if isinstance(x, str) and x.strip().lower() in ("inf", "infinity", "free"):
        return math.inf
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ProtocolError(f'{what} = {x!r} is not a number; allowed: a number or "inf"')
    return float(x)


def scales_of(doc: dict, base: Scales | None = None, omega_ratio=None, alpha=None, chi=None):
    """The Scales of a stage file's top-level scale keys over ``base`` (None when neither gives any)."""
    over = {}
    for key, kind in SCALE_KEYS.items():
        if key in doc and key != "a_swollen":
            over[SCALE_FIELD.get(key, key)] = quantity(doc[key], kind, key)
    if "a_swollen" in doc:
        if "a_d" in doc:
            raise ProtocolError("a_d and a_swollen exclude each other; give one of them")
        over["a_d"] = a_d_from_swollen(quantity(doc["a_swollen"], "length", "a_swollen"), omega_ratio, alpha, chi)
    if not over:
        return base
    from dataclasses import replace

    return replace(base or Scales(), **over)


def protocol_from_mapping(doc: dict, overrides: dict | None = None, scales: Scales | None = None):
    """(Protocol, Scales or None) from a stage file's parsed TOML; ``overrides``: scene keywords that
    replace the file's (the command line's); ``scales``: the command line's lab scales, under the file's."""
    unknown = [k for k in doc if k not in TOP_KEYS]
    if unknown:
        raise ProtocolError(f"unknown key {unknown[0]!r}; allowed: {', '.join(TOP_KEYS)}")
    raw = doc.get("stages")
    if not isinstance(raw, list) or not raw or not all(isinstance(s, dict) for s in raw):
        raise ProtocolError("no [[stages]] tables; allowed: one or more [[stages]] with mu or rh, and a duration")
    kw = {k: doc[k] for k in SCENE_KEYS if k in doc}
    if "times" in kw:
        if not isinstance(kw["times"], list):
            raise ProtocolError("times must be a list of numbers, e.g. times = [0.0, 1e-4]")
        kw["times"] = tuple(kw["times"])
    kw.update(overrides or {})
    w = float(kw.get("omega_ratio", PARAMS["omega_ratio"].default))
    al = float(kw.get("alpha", PARAMS["alpha"].default))
    ch = float(kw.get("chi", PARAMS["chi"].default))
    try:
        if "rh0" in doc:
            if "mu0" in kw:
                raise ProtocolError("rh0 and mu0 exclude each other; give one of them")
            kw["mu0"] = mu_from_rh(relative_humidity(doc["rh0"], "rh0"), w)
        sc = scales_of(doc, scales, w, al, ch)
        stages = []
        for k, s in enumerate(raw):
            where = f"stage {k + 1}"
            bad = [x for x in s if x not in STAGE_KEYS]
            if bad:
                raise ProtocolError(f"{where}: unknown key {bad[0]!r}; allowed: {', '.join(STAGE_KEYS)}")
            if ("mu" in s) == ("rh" in s):
                raise ProtocolError(f"{where}: give exactly one of mu and rh (the ambient)")
            if "fd_star" in s and "drying_rate" in s:
                raise ProtocolError(f"{where}: fd_star and drying_rate exclude each other; give one of them")
            mu = (
                mu_from_rh(relative_humidity(s["rh"], f"{where}: rh"), w)
                if "rh" in s
                else _number_or_inf(s["mu"], f"{where}: mu")
            )
            if "drying_rate" in s and not (isinstance(s["drying_rate"], str) and s["drying_rate"].strip() == "inf"):
                if sc is None or sc.a_d is None:
                    raise ProtocolError(f'{where}: drying_rate needs the dry radius; give a_d (e.g. a_d = "0.76 mm")')
                fd = sc.fd_star(s["drying_rate"], w, f"{where}: drying_rate")
            else:
                fd = _number_or_inf(s.get("fd_star", s.get("drying_rate", math.inf)), f"{where}: fd_star")
            d = s.get("duration", math.inf)
            if isinstance(d, str) and d.strip().lower() not in ("inf", "infinity"):
                if sc is None or sc.a_d is None:
                    raise ProtocolError(f"{where}: a duration with a unit needs the dry radius; give a_d")
                dur = sc.time_star(d, w, f"{where}: duration")
            else:
                dur = _number_or_inf(d, f"{where}: duration")
            stages.append(Stage(mu, fd, dur))
        return protocol(stages, **kw), sc
    except UnitsError as e:
        raise ProtocolError(str(e)) from None


def read_stage_file(path, overrides: dict | None = None, scales: Scales | None = None):
    """(Protocol, Scales or None) from a stage file (TOML); ProtocolError naming the file on any error."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ProtocolError(f"stage file {path} does not exist; allowed: a TOML file with [[stages]]") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ProtocolError(f"stage file {path} cannot be read ({e}); allowed: a readable TOML file") from None
    except tomllib.TOMLDecodeError as e:
        raise ProtocolError(f"stage file {path} is not valid TOML ({e})") from None
    try:
        return protocol_from_mapping(doc, overrides, scales)
    except SceneError as e:
        raise ProtocolError(f"stage file {path}: {e}") from None


def _toml_value(x) -> str:
    if isinstance(x, str):
        return '"' + x.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(x, float):
        return '"inf"' if math.isinf(x) else repr(x)
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in x) + "]"
    return repr(x)


def stage_file_text(p: Protocol, scales: Scales | None = None, comment: str = "") -> str:
    """A stage file that read_stage_file reads back to the same protocol (dimensionless values,
    exact reprs; the scales as SI numbers), so ``scene --stages`` replays it bit for bit."""
    lines = [f"# {c}" for c in comment.splitlines()] if comment else []
    default = Scene()
    for k in SCENE_KEYS:
        v = getattr(p.scene, k)
        if v != getattr(default, k) and v is not None:
            lines.append(f"{k} = {_toml_value(v)}")
    if scales is not None:
        ref = Scales()
        for key, field in (("a_d", "a_d"), ("k0", "k0"), ("temperature", "T"), ("eta", "eta"), ("omega_f", "Omega_f")):
            v = getattr(scales, field)
            if v is not None and v != getattr(ref, field):
                lines.append(f"{key} = {_toml_value(float(v))}")
    for s in p.stages:
        rh = rh_from_mu(s.mu, p.scene.omega_ratio)
        lines += [
            "",
            "[[stages]]",
            f"mu = {_toml_value(float(s.mu))}  # RH {100 * rh:.4g} %",
            f"fd_star = {_toml_value(float(s.fd_star))}",
            f"duration = {_toml_value(float(s.duration))}",
        ]
    return "\n".join(lines) + "\n"
