"""Work-precision benchmark in the style of the SciML benchmarks.

For each scene and each method at a ladder of (cells, tolerance): the error of max_s_theta,
t_crossover, t99 and a(t) against a tight reference (bench.reference), against wall time (median
of repeated in-process runs, compile excluded; bench.runs); compile time of a cold start and the
warm-cache load apart; the fracture-map throughput.  Settings in bench.config, documents in
bench.report, rendered from the saved data of the run.

    python -m bench.run            # full run (~15 min on the 2-core machine, reference cached)
    python -m bench.run --quick    # subset: docs/benchmarks_quick.md, *_quick.png, bench_runs_quick.json
    python -m bench.run --only-coverage   # the error estimates' coverage alone: docs/benchmarks_coverage.md

A full run writes docs/bench_runs.json (the run's data, with the headline of every earlier full
run in ``history``), docs/benchmarks.md, docs/work_precision.png and the README's Speed headline.
A full run restricted by --scenes or a --no-* option writes the same files with the suffix
``_partial`` and leaves the README alone.  Exit status: 0 done (a run that fails or exhausts its
budget is a result, listed with its status, so 3 is not used); 2 bad arguments (nothing run,
nothing written); 130 interrupted; 1 an unexpected internal error.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import subprocess
import sys
import time

from . import config, reference, report, runs
from .config import DOCS, README, ROOT, RUNS_PATH, SCENES


def commit() -> str:
    """Short HEAD (sweep.pipeline.result.git_commit), plus the solver and benchmark files that differ from it:
    the benchmark runs the working tree."""
    from sweep.pipeline.result import git_commit

    head = git_commit()
    if head == "unknown":
        return head
    try:
        st = subprocess.run(
            ["git", "status", "--porcelain", "--", "kernels", "sweep", "bench"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.splitlines()
    except (OSError, subprocess.SubprocessError):
        st = []
    dirty = [ln[3:] for ln in st if ln.strip()]
    return head.removesuffix("-dirty")[:7] + (f" + uncommitted changes in {', '.join(dirty)}" if dirty else "")


def fail(what: str, allowed: str):
    """Bad input: one line on stderr, exit status 2, before any work (nothing run, nothing written)."""
    print(f"python -m bench.run: error: {what}; {allowed}", file=sys.stderr)
    sys.exit(2)


# --no-NAME skips a part of the run (and makes it partial): {NAME: the part}
SKIPS = {
    "coverage": "the coverage of the error estimates",
    "compile": "the cold/warm compile measurements",
    "throughput": "the fracture-map throughput runs",
    "fields": "the fields-cost pairs",
    "critical": "the critical-rate queries",
    "protocol": "the stress-limited schedule queries",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        opts = ", ".join(a.option_strings[-1] for a in self._actions if a.option_strings)
        fail(message, f"options: {opts}")


def parse(argv):
    ap = _Parser(prog="python -m bench.run", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a fast subset (3 scenes, short ladders)")
    ap.add_argument("--recompute-reference", action="store_true", help="ignore the cached reference")
    ap.add_argument(
        "--only-coverage",
        action="store_true",
        help="only the coverage of the error estimates (bench.coverage): docs/benchmarks_coverage.md",
    )
    ap.add_argument("--scenes", nargs="+", metavar="NAME", help="restrict to these scenes (of bench.config.SCENES)")
    ap.add_argument(
        "--compile-base",
        default=config.COMPILE_BASE,
        metavar="COMMIT",
        help=f"the A side of the cold-compile A/B (default {config.COMPILE_BASE})",
    )
    for name, what in SKIPS.items():
        ap.add_argument(f"--no-{name}", action="store_true", help=f"skip {what}")
    ap.add_argument(
        "--no-study",
        dest="study",
        action="store_false",
        help="skip `python -m sweep run studies/fracture_map.toml` on 2 workers",
    )
    args = ap.parse_args(argv)
    unknown = [s for s in args.scenes or () if s not in SCENES]
    if unknown:
        fail(f"unknown scene {', '.join(map(repr, unknown))}", f"allowed: {', '.join(SCENES)}")
    return args


def suffix(args) -> str:
    """'' for the complete full run (the one the README quotes), else '_quick' or '_partial'."""
    if args.quick:
        return "_quick"
    if args.only_coverage:
        return "_coverage"
    if args.scenes or any(getattr(args, "no_" + name) for name in SKIPS) or not args.study:
        return "_partial"
    return ""


def save(run: dict, sfx: str, log) -> None:
    """The run's data (keeping the earlier runs' headlines), its report and png; the README for a full run."""
    from sweep.pipeline.checkpoint import atomic_write_bytes

    data = DOCS / f"bench_runs{sfx}.json"
    md, png = DOCS / f"benchmarks{sfx}.md", DOCS / f"work_precision{sfx}.png"
    try:
        previous = report.load_run(data)
    except (OSError, json.JSONDecodeError):
        previous = None
    run = report.with_history(run, previous)
    DOCS.mkdir(exist_ok=True)
    atomic_write_bytes(data, report.dump_run(run).encode())
    report.plot(run, png)
    atomic_write_bytes(md, report.render_report(run, png.name).encode())
    written = [data, md, png]
    if data == RUNS_PATH:
        atomic_write_bytes(README, report.with_headline(README.read_text(), report.render_headline(run)).encode())
        written.append(README)
    log(f"wrote {', '.join(str(p.relative_to(ROOT)) for p in written)} in {run['meta']['total_s']:.0f} s")


def main(argv=None):
    args = parse(argv)
    sfx = suffix(args)
    if sfx == "":  # the README must have its headline block before 15 minutes of work are spent
        try:
            report.headline_block(README.read_text())
        except (OSError, ValueError) as exc:
            fail(f"{README.relative_to(ROOT)}: {exc}", "a full run rewrites the text between them")
    T0 = time.perf_counter()
    log = lambda s: print(s, flush=True)  # noqa: E731
    if args.only_coverage:
        return save_coverage(coverage_run(args, log), T0, log)

    scenes = list(args.scenes or (config.QUICK_SCENES if args.quick else SCENES))
    methods = runs.available_methods()
    log(f"methods: {', '.join(methods)}; scenes: {', '.join(scenes)}")
    settings = reference.settings_for(scenes, args.quick)
    log(f"reference settings: {settings}")
    refs = reference.load_references(scenes, settings, log, recompute=args.recompute_reference)

    comp = {} if args.no_compile else runs.compile_times(methods)
    if comp:
        log(f"compile: {json.dumps(comp)[:400]}")
        comp["cold_build"] = runs.cold_build(args.compile_base, 1 if args.quick else config.COMPILE_REPEATS, log)
    runs.warm_up(methods)
    rows = runs.work_precision(scenes, methods, refs, args.quick, log)
    measure = {  # the parts of the run after the work-precision rows, each skipped by its --no-NAME
        "throughput": lambda: runs.throughput(log, args.quick, args.study),
        "fields": lambda: runs.fields_cost(log, args.quick),
        "critical": lambda: runs.critical_cost(log, args.quick),
        "protocol": lambda: runs.protocol_cost(log, args.quick),
    }
    parts = {name: {} if getattr(args, "no_" + name) else m() for name, m in measure.items()}
    meta = dict(
        quick=args.quick,
        date=_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        commit=commit(),
        machine=runs.machine(),
        versions=runs.versions(),
        ref_settings=settings,
        config=config.run_config(),
        total_s=time.perf_counter() - T0,
    )
    run = dict(meta=meta, scenes=scenes, methods=methods, rows=rows, **parts, compile=comp, references=refs)
    if not (args.quick or args.no_coverage or args.scenes):
        run["coverage"] = coverage_run(args, log)
    run["headline"] = report.headline(run)
    save(run, sfx, log)


def coverage_run(args, log, cached_only: bool = False) -> dict:
    """The coverage of the error estimates (bench.coverage) on every reference scene;
    ``cached_only``: on the scenes whose reference is cached (the others listed as missing)."""
    from . import coverage

    names = list(config.REF_SCENES)
    if cached_only:
        missing = reference.stale(names, config.REF_SETTINGS)
        names = [n for n in names if n not in missing]
        refs = reference.load_references(names, config.REF_SETTINGS, log)
    else:
        missing = []
        refs = reference.load_references(names, config.REF_SETTINGS, log, recompute=args.recompute_reference)
    rows = coverage.run_cases(refs, log)
    return dict(rows=rows, summary=coverage.summary(rows), missing=missing)


def save_coverage(cov: dict, T0: float, log) -> None:
    """--only-coverage: docs/bench_runs_coverage.json and docs/benchmarks_coverage.md."""
    from sweep.pipeline.checkpoint import atomic_write_bytes

    from . import coverage

    meta = dict(
        date=_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        commit=commit(),
        total_s=time.perf_counter() - T0,
    )
    data, md = DOCS / "bench_runs_coverage.json", DOCS / "benchmarks_coverage.md"
    atomic_write_bytes(data, (json.dumps(dict(meta=meta, coverage=cov), indent=1, default=float) + "\n").encode())
    head = [
        "# Coverage of the error estimates\n",
        f"`python -m bench.run --only-coverage`, {meta['date']}, commit {meta['commit']}, {meta['total_s']:.0f} s.\n",
    ]
    atomic_write_bytes(md, "\n".join(head + coverage.render(cov)).encode())
    log(f"wrote {data.relative_to(ROOT)}, {md.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
