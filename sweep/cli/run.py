"""``run`` and ``cluster-script``: a study file on the command line -> sweep.pipeline.runner.

The exit statuses of ``run`` (0 done, 2 bad input before any work, 3 a failed or lost scene,
130 interrupted) and what it does with an existing result or checkpoint are documented with the
run itself, in sweep.pipeline.runner; here the options become a ``RunOptions`` and its errors
become exit statuses and one-line messages.
"""

from __future__ import annotations

import shlex
import sys

from sweep.cli.args import PROG, InputError
from sweep.pipeline.runner import Interrupted, LostScenes, RunError, RunOptions, cluster_config, run_with_options


def cmd_run(args) -> int:
    """``gelsweep run``: run_study with the command line's options; the exit status (sweep.pipeline.runner)."""
    if args.workers is not None and args.scheduler:
        raise InputError("--workers and --scheduler exclude each other (the scheduler's cluster has its workers)")
    cluster = getattr(args, "cluster", None)
    if cluster is not None and (args.workers is not None or args.scheduler):
        raise InputError(
            "--cluster excludes --workers and --scheduler; give one of them (the job queue's jobs are the workers)"
        )
    command = shlex.join([PROG, *args.argv])
    try:
        options = RunOptions(
            out=args.out,
            workers=2 if args.workers is None else args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            restart=args.restart,
            batch=args.batch,
            progress=not args.quiet,
            cluster=cluster,
            command=command,
            log=sys.stderr,
        )
        ds, reused = run_with_options(args.study, options)
    except RunError as e:
        raise InputError(str(e)) from None
    except Interrupted as e:
        print(str(e), file=sys.stderr)
        return 130
    except LostScenes as e:
        print(f"error: {e}", file=sys.stderr)
        return 3
    m = int(ds.attrs["scenes"])
    failed = int(ds.attrs["failed_scenes"])
    if not reused:
        print(
            f"wrote {args.out}: {m} scenes" + (f", {failed} failed (see variables status, message)" if failed else ""),
            file=sys.stderr,
        )
    elif failed:
        print(f"{args.out}: {failed} of {m} scenes failed (see variables status, message)", file=sys.stderr)
    return 3 if failed else 0


def cmd_cluster_script(args) -> int:
    """``gelsweep cluster-script STUDY [--cluster FILE.toml]``: print the job script that
    ``run`` would submit (dask-jobqueue's, for the study's [cluster] or FILE's), start nothing."""
    from sweep.pipeline.cluster import describe, job_script
    from sweep.pipeline.study import StudyError, load_study

    try:
        study = load_study(args.study)
    except StudyError as e:
        raise InputError(f"{args.study}: {e}") from None
    try:
        c = cluster_config(args.cluster, study)
    except RunError as e:
        raise InputError(str(e)) from None
    if c is None:
        raise InputError(
            f"{args.study} has no [cluster] section and no --cluster FILE.toml was given; add a "
            "[cluster] table (system, cores, memory, walltime, ...: docs/cluster.md)"
        )
    print(
        f"# {describe(c)}: the job script dask-jobqueue submits for {args.study} (SCHEDULER-ADDRESS and the "
        "worker name are filled in at submission)"
    )
    print(job_script(c), end="")
    return 0
