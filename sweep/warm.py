"""``gelsweep warm`` (also ``python -m sweep.warm``): compile the kernels into numba's cache (or
check they are there).

Run by ``make venv`` after installing (and again whenever kernels/*.py change: numba's cache
directory is keyed by a hash of the kernel sources, kernels/__init__.py), and at the start of
every HPC job (sweep.pipeline.cluster), so that the first ``scene``, ``run`` or test of a user starts
solving at once instead of after ~25 s of silent compilation.  It compiles what a study can
need: the solver (one build for every method and for fields), the paper's Eulerian grid and
the closed-form quasi-static model, by solving one tiny scene of each (sweep.pipeline.execute.warm), and
the snapshot kernel of fields runs (a 16-cell scene with two field times:
sweep.pipeline.execute.warm_fields).

Prints one line: ``kernels compiled into numba's cache in 24.1 s (...)`` or ``kernels already in
numba's cache (1.3 s to load ...)``; ``--quiet``: nothing unless it compiled.
"""

from __future__ import annotations

import sys
import time

KINDS = (("auto", "clustered"), ("auto", "paper"))


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    quiet = "--quiet" in argv
    unknown = [a for a in argv if a != "--quiet"]
    if unknown:
        print(f"gelsweep warm: error: unknown argument {unknown[0]!r}; allowed: --quiet", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    import numba

    from sweep.pipeline.execute import fields_compiled, kernels_need_compiling, representatives, warm, warm_fields

    reps = representatives(KINDS)
    cold = kernels_need_compiling(reps) or fields_compiled("auto") is not True  # unsure: say it compiles
    if cold:
        print("compiling kernels into numba's cache (once per kernel change, ~25 s)", file=sys.stderr, flush=True)
    warm(reps)
    warm_fields("auto")
    dt = time.perf_counter() - t0
    where = numba.config.CACHE_DIR
    what = "the solver, paper grid, quasi-static, fields"
    if cold:
        print(f"kernels compiled into numba's cache in {dt:.1f} s ({what}; {where})", file=sys.stderr)
    elif not quiet:
        print(f"kernels already in numba's cache ({dt:.1f} s to load {what}; {where})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
