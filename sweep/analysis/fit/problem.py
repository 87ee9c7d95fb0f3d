"""The fit as a residual problem: experiments resolved to conditions and labels, the parameter
vector x (ln p; chi and t_offset linear) to scenes and data times, the memoised solves, the residuals,
the forward-difference points, the bounds, and the grid chosen per file."""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from sweep.analysis.fit.data import Curve, Experiment, load_experiment
from sweep.analysis.fit.parameters import CONDITIONS, KINDS, PARAMS, FitError, FitInputError, parse_value
from sweep.scene import Scene, SceneError, chi_critical
from sweep.scene import run_scene as _run_scene
from sweep.units import UnitsError, mu_from_rh, relative_humidity

A_RTOL_RANGE = (1e-5, 1e-3)  # scene tolerance on a(t): 1e-5 needs ~400 cells in swelling (measured)
TIME_TOL_FACTOR = 0.25  # time-integration rtol = a_rtol / 4 (its error then adds little to the grid's)
FIRST_CELLS = 24
MAX_CELLS = 1600
MEMO_SIZE = 256  # solved scenes kept (a(t) at the times asked so far)


@dataclass
class ResolvedExperiment:
    """An experiment resolved for the fit: conditions as ('rh', x) or ('mu', x), fixed values SI."""

    curve: Curve
    label: str
    kind: str
    cond0: tuple
    cond: tuple
    fixed: dict
    cells: int = FIRST_CELLS
    source: Experiment | None = None


def _condition(value, rhname, muname, option):
    if value[0] == "rh":
        try:
            return ("rh", relative_humidity(value[1], option))
        except UnitsError as e:
            raise FitInputError(str(e)) from None
    v = value[1]
    try:
        v = float(v)
    except (TypeError, ValueError):
        raise FitInputError(
            f"{option}: {value[1]!r} is not a number; {muname} is the dimensionless chemical "
            f"potential (<= 0), or give {rhname} as a relative humidity"
        ) from None
    if not (math.isfinite(v) and v <= 0.0):
        raise FitInputError(f"{option}: {muname} = {v!r} must be finite and <= 0 (no wetter than pure water)")
    return ("mu", v)


def mu_of(cond, w):
    return mu_from_rh(cond[1], w) if cond[0] == "rh" else cond[1]


def _cond_words(c, which):
    return f"RH{which} {c[1] * 100:g} %" if c[0] == "rh" else f"mu{which} {c[1]:g}"


def resolve_experiments(experiments, conditions):
    """Experiments (or paths, Curves) -> ResolvedExperiment with conditions, kind and label; FitInputError."""
    out, labels = [], set()
    conditions = dict(conditions or {})
    for k in conditions:
        if k not in CONDITIONS:
            raise FitInputError(f"conditions: unknown key {k!r}; allowed: {', '.join(CONDITIONS)}")
    for i, e in enumerate(experiments):
        if isinstance(e, (str, Path)):
            e = load_experiment(e)
        elif isinstance(e, Curve):
            e = Experiment(e)
        where = e.spec or e.curve.path
        opt = (lambda k: f"{e.spec}: {k}") if e.spec else (lambda k: "--" + k.replace("_", "-"))  # noqa: B023 (called within this iteration)
        own = {k: getattr(e, k) for k in CONDITIONS if getattr(e, k) is not None}
        for a, b in (("rh0", "mu0"), ("rh", "mu")):
            if a in own and b in own:
                raise FitInputError(f"{where}: {a} and {b} exclude each other; give one of them")
        merged = dict(conditions)
        for a, b in (("rh0", "mu0"), ("rh", "mu")):  # a bead's own condition replaces the global one
            if a in own or b in own:
                merged.pop(a, None)
                merged.pop(b, None)
        merged.update(own)
        for a, b in (("rh0", "mu0"), ("rh", "mu")):
            if a in merged and b in merged:
                raise FitInputError(f"--{a} and --{b} exclude each other; give one of them")
        kind = merged.get("kind")
        if kind is not None and kind not in KINDS:
            raise FitInputError(f"{opt('kind') if 'kind' in own else '--kind'}: {kind!r}; allowed: swelling, drying")
        trend = e.curve.trend
        if kind is not None and kind != trend:
            raise FitInputError(
                f"{e.curve.path}: kind {kind} ({opt('kind') if 'kind' in own else '--kind'}), but "
                f"the radius {'grows' if trend == 'swelling' else 'shrinks'} from the first to the "
                "last points"
            )
        c0 = ("rh", merged["rh0"]) if "rh0" in merged else ("mu", merged["mu0"]) if "mu0" in merged else None
        c1 = ("rh", merged["rh"]) if "rh" in merged else ("mu", merged["mu"]) if "mu" in merged else None
        k_ = kind or trend
        if c0 is None:
            c0 = ("rh", 0.6) if k_ == "swelling" else ("rh", 1.0)
        if c1 is None:
            if k_ == "drying":
                raise FitInputError(
                    f"{e.curve.path}: a drying curve needs the room's humidity: give --rh (e.g. "
                    "--rh 40%) or --mu, or rh in the spec file beside the data"
                )
            c1 = ("rh", 1.0)
        c0 = _condition(c0, "rh0", "mu0", opt("rh0" if c0[0] == "rh" else "mu0"))
        c1 = _condition(c1, "rh", "mu", opt("rh" if c1[0] == "rh" else "mu"))
        # the direction of the change: an RH comparison holds for every omega_ratio; a mu with an RH
        # is compared at the default omega_ratio
        w = PARAMS["omega_ratio"].default
        m0, m1 = mu_of(c0, w), mu_of(c1, w)
        if m0 == m1:
            raise FitInputError(
                f"{where}: the initial and the ambient conditions are equal ({_cond_words(c0, '0')}, "
                f"{_cond_words(c1, '')}): nothing would happen; give different rh0 and rh"
            )
        cond_kind = "swelling" if m1 > m0 else "drying"
        if cond_kind != trend:  # (a given kind already agrees with the trend)
            raise FitInputError(
                f"{e.curve.path}: the radius {'grows' if trend == 'swelling' else 'shrinks'} from the "
                f"first to the last points, but the conditions ({_cond_words(c0, '0')} -> "
                f"{_cond_words(c1, '')}) give {cond_kind}; check --rh0/--rh (or the file)"
            )
        fx = {}
        for k, v in (e.fixed or {}).items():
            fx[k] = parse_value(k, v, opt(k) if e.spec else f"fixed {k}")
        base = e.label or Path(e.curve.path).stem or f"curve{i + 1}"
        label, k = base, 1
        while label in labels:  # two files of one name in different folders: b, b_2
            k += 1
            label = f"{base}_{k}"
        labels.add(label)
        out.append(ResolvedExperiment(e.curve, label, cond_kind, c0, c1, fx, source=e))
    return out


class Problem:
    """The fit as residuals of x (the free slots in their fitting coordinates)."""

    def __init__(self, exps, free, fixed, scales, a_rtol, cells):
        self.exps = exps
        self.free = free
        self.fixed = fixed
        self.scales = scales
        self.slots = []  # (name, experiment index or None)
        for name, each in free:
            if each and len(exps) > 1:
                self.slots += [(name, i) for i in range(len(exps))]
            else:
                self.slots.append((name, None))
        self.names = [n if i is None else f"{n}@{exps[i].label}" for n, i in self.slots]
        self.a_rtol = a_rtol
        self.time_rtol = a_rtol * TIME_TOL_FACTOR
        self.diff_step = math.sqrt(self.time_rtol)
        self.cells_given = cells
        self.memo = OrderedDict()
        self.solves = 0
        self.failures = []
        self.weighted = all(e.curve.sigma is not None for e in exps)
        self.scale = float(np.median(np.concatenate([e.curve.a for e in exps])))
        t_all = np.concatenate([e.curve.t for e in exps])
        self.t_span = float(t_all.max() - t_all.min())
        self.rate_name = next(
            (
                n
                for n in ("drying_rate", "fd_star")
                if n in fixed or any(n in e.fixed for e in exps) or any(n == f for f, _ in free)
            ),
            None,
        )

    # -- values ------------------------------------------------------------------------------------
    def to_value(self, k, xk):
        return math.exp(xk) if PARAMS[self.slots[k][0]].log else float(xk)

    def to_x(self, k, v):
        return math.log(v) if PARAMS[self.slots[k][0]].log else v

    def values(self, x, i):
        """All parameter values (SI) of experiment i at x."""
        v = {n: p.default for n, p in PARAMS.items()}
        v.update(self.fixed)
        v.update(self.exps[i].fixed)
        for k, (n, j) in enumerate(self.slots):
            if j is None or j == i:
                v[n] = self.to_value(k, x[k])
        return v

    def scene_and_times(self, x, i):
        """(Scene without times, dimensionless data times, a_d) of experiment i at x."""
        e = self.exps[i]
        v = self.values(x, i)
        w = v["omega_ratio"]
        sc = replace(self.scales, a_d=v["a_d"], k0=v["k0"])
        tau = sc.tau(w)
        if self.rate_name == "drying_rate" and v["drying_rate"] is not None:
            fd = v["drying_rate"] / sc.rate_scale(w)
        else:
            fd = v["fd_star"]
        if e.kind == "swelling":
            fd = math.inf  # the limit caps outflow only: a swelling scene is the same for every F_d*
        scene = Scene(
            mu0=mu_of(e.cond0, w),
            mu=mu_of(e.cond, w),
            fd_star=fd,
            beta=v["beta"],
            omega_ratio=w,
            alpha=v["alpha"],
            chi=v["chi"],
            rtol=self.time_rtol,
            cells=e.cells,
            method="rosenbrock",
        )
        tt = np.maximum((e.curve.t - v["t_offset"]) / tau, 0.0)  # before the change: the initial radius
        return scene, tt, v["a_d"]

    # -- solves ------------------------------------------------------------------------------------
    def solve(self, scene, times):
        times = np.unique(np.asarray(times, dtype=float))
        self.solves += 1
        r = _run_scene(scene.replace(times=tuple(float(t) for t in times)))
        if r["status_code"] != 0 or any(a is None for a in r["a_at"]):
            raise FitError(
                f"the scene failed ({r['status']}: {r['message']}) at omega_ratio = "
                f"{scene.omega_ratio:.6g}, mu0 = {scene.mu0:.6g}, mu = {scene.mu:.6g}, fd_star = "
                f"{scene.fd_star:.6g}, chi = {scene.chi:.6g}, alpha = {scene.alpha:.6g}, beta = "
                f"{scene.beta:.6g}, {scene.cells} cells"
            )
        return times, np.array(r["a_at"], dtype=float), r

    def evaluate(self, xs):
        """Model radii [m] at the data times of every experiment, for each x in xs: a list (one entry
        per x) of lists (one array per experiment), or None for an x whose scene is invalid or fails.
        Requests of the same scene are answered by one solve (the union of their times)."""
        reqs = []
        need = OrderedDict()
        for x in xs:
            row = []
            try:
                for i in range(len(self.exps)):
                    sc, tt, ad = self.scene_and_times(x, i)
                    row.append((sc, tt, ad))
                    have = self.memo.get(sc)
                    if have is None or not np.all(np.isin(tt, have[0])):
                        need.setdefault(sc, []).append(tt)
            except SceneError as e:
                self.failures.append(str(e))
                row = None
            reqs.append(row)
        bad = set()
        for sc, tts in need.items():
            have = self.memo.get(sc)
            allt = np.concatenate(tts + ([have[0]] if have is not None else []))
            try:
                self.memo[sc] = self.solve(sc, allt)[:2]
            except FitError as e:
                self.failures.append(str(e))
                bad.add(sc)
                continue
            self.memo.move_to_end(sc)
            while len(self.memo) > MEMO_SIZE:
                self.memo.popitem(last=False)
        out = []
        for row in reqs:
            if row is None or any(sc in bad for sc, _, _ in row):
                out.append(None)
                continue
            vals = []
            for sc, tt, ad in row:
                ts, av = self.memo[sc]
                vals.append(ad * av[np.searchsorted(ts, tt)])
            out.append(vals)
        return out

    def residual_of(self, model):
        parts = []
        for e, m in zip(self.exps, model):
            d = m - e.curve.a
            parts.append(d / e.curve.sigma if self.weighted else d / self.scale)
        return np.concatenate(parts)

    def steps(self, x, lb, ub):
        """Forward-difference points: x + h_k e_k (backward at an upper bound)."""
        pts, hs = [], []
        for k, (n, _) in enumerate(self.slots):
            h = self.diff_step if PARAMS[n].log else self.diff_step * (1.0 if n == "chi" else self.t_span)
            if x[k] + h > ub[k]:
                h = -h
            xp = np.array(x, dtype=float)
            xp[k] += h
            pts.append(xp)
            hs.append(h)
        return pts, hs


def bounds(pb: Problem):
    lb, ub = [], []
    t0 = min(float(e.curve.t[0]) for e in pb.exps)
    for k, (n, _i) in enumerate(pb.slots):
        p = PARAMS[n]
        if n == "t_offset":
            lo, hi = min(t0, 0.0) - pb.t_span, t0 + 0.5 * pb.t_span
        elif n == "chi":
            # below the Flory-Huggins critical chi of the largest alpha the fit may reach
            alphas = [pb.values(np.zeros(len(pb.slots)), j)["alpha"] for j in range(len(pb.exps))]
            a_max = PARAMS["alpha"].bounds[1] if "alpha" in {m for m, _ in pb.slots} else max(alphas)
            lo, hi = p.bounds[0], chi_critical(a_max) - 1e-3
        else:
            lo, hi = p.bounds
        lb.append(pb.to_x(k, lo))
        ub.append(pb.to_x(k, hi))
    return np.array(lb), np.array(ub)


def grid_error(pb: Problem, x, i, cells):
    """Relative a(t) difference at the data times between cells and cells/2, divided by 3 (order 2)."""
    e = pb.exps[i]
    out = []
    for c in (cells // 2, cells):
        e.cells = c
        sc, tt, ad = pb.scene_and_times(x, i)
        ts, av = pb.memo[sc] if sc in pb.memo and np.all(np.isin(tt, pb.memo[sc][0])) else pb.solve(sc, tt)[:2]
        pb.memo[sc] = (ts, av)
        out.append(ad * av[np.searchsorted(ts, tt)])
    e.cells = cells
    return float(np.max(np.abs(out[1] - out[0]) / e.curve.a) / 3.0)


def choose_grid(pb: Problem, x, i):
    """The smallest of 48, 96, ... cells whose grid error estimate at the data times is <= a_rtol."""
    cells = 2 * FIRST_CELLS
    while True:
        err = grid_error(pb, x, i, cells)
        if err <= pb.a_rtol or 2 * cells > MAX_CELLS:
            return cells, err
        cells *= 2
