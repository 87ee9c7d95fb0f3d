"""Measure how a bundle of scalar kernel arguments compiles and runs in numba (docs/kernels.md).

    .venv/bin/python docs/measure_bundles.py [REPEATS]

A kernel of the shape of kernels/solve.py -- a loop calling three levels of helpers, each
reading eight scalars (four material, two ambient, two step-control) inside a loop over an
array -- is written five ways: the scalars as positional float arguments, as fields of numpy
structured records (``rec.w``), as NamedTuples, as a ``jitclass`` and as a ``StructRef``.  Each
variant is compiled in a fresh process with an empty numba cache dir (CPU seconds of the
process: import, typing, lowering, LLVM), then run warm (the best of REPEATS calls), and a
second fresh process with the same cache dir tells whether ``cache=True`` caches it (its CPU
seconds with the cache filled).  One line of JSON per variant.
"""

import json
import subprocess
import sys
import tempfile

COMMON = """
import numpy as np, numba, time, resource, math
from numba import njit
"""

# The bundles: class name -> (fields, the values a call passes, as source text); every field a float64.
BUNDLES = {
    "Mat": (("w", "alpha", "chi", "beta"), ("1e-4", "1e-3", "0.4", "1.5")),
    "Amb": (("mu_star", "fd_star"), ("-5e3", "1e4")),
    "Ctl": (("tol", "h"), ("1e-3", "1e-6")),
}

# leaf and mid of every bundled variant (the record variant's top unpacks its 1-element arrays)
LEAF_MID = """
@njit(cache=True)
def leaf(x, m, a, c, h):
    w = m.w; al = m.alpha; ch = m.chi; be = m.beta; mu = a.mu_star; fd = a.fd_star; tol = c.tol
    s = 0.0
    for i in range(x.shape[0]):
        s += (x[i] * w + al) / (1.0 + ch * x[i]) + be * math.log1p(x[i]) - mu * tol + fd * h
    return s
@njit(cache=True)
def mid(x, m, a, c, h):
    return leaf(x, m, a, c, h) + leaf(x, m, a, c, 0.5 * h)
"""
# the kernel of the variants whose bundles are objects (NamedTuple, jitclass, StructRef)
BUNDLED = (
    LEAF_MID
    + """@njit(cache=True)
def top(x, m, a, c, n):
    s = 0.0
    for k in range(n):
        s += mid(x, m, a, c, c.h) * 1e-9
    return s
def call(x, n):
    return top(x, """
    + ", ".join(f"{name}({', '.join(values)})" for name, (_, values) in BUNDLES.items())
    + """, n)
"""
)


def namedtuple_class(name, fields):
    """The source of a bundle as a NamedTuple of floats."""
    return f"class {name}(NamedTuple):\n" + "".join(f"    {f}: float\n" for f in fields)


def jitclass_class(name, fields):
    """The source of a bundle as a jitclass of float64 fields."""
    spec = ", ".join(f'("{f}", numba.float64)' for f in fields)
    return (
        f"@jitclass([{spec}])\nclass {name}:\n    def __init__(self, {', '.join(fields)}):\n        "
        + "; ".join(f"self.{f} = {f}" for f in fields)
        + "\n"
    )


def structref_class(name, fields):
    """The source of a bundle as a StructRef (its type, its proxy class, the fields)."""
    return (
        f"@structref.register\nclass {name}T(types.StructRef):\n    def preprocess_fields(self, fields):\n"
        "        return tuple((n, types.unliteral(t)) for n, t in fields)\n"
        f"class {name}(structref.StructRefProxy):\n    pass\n"
        f"structref.define_proxy({name}, {name}T, [" + ", ".join(f'"{f}"' for f in fields) + "])\n"
    )


def record_variant():
    """The bundles as numpy structured records (``rec.w``), passed as 1-element arrays."""
    dtypes = "".join(
        f"{name.upper()} = np.dtype([" + ", ".join(f'("{f}", np.float64)' for f in fields) + "], align=True)\n"
        for name, (fields, _) in BUNDLES.items()
    )
    top = """@njit(cache=True)
def top(x, mat, amb, ctl, n):
    m = mat[0]; a = amb[0]; c = ctl[0]
    s = 0.0
    for k in range(n):
        s += mid(x, m, a, c, c.h) * 1e-9
    return s
def call(x, n):
"""
    fill = "".join(
        f"    {name.lower()} = np.zeros(1, {name.upper()}); {name.lower()}[0] = ({', '.join(values)})\n"
        for name, (_, values) in BUNDLES.items()
    )
    return "\n" + dtypes + LEAF_MID.lstrip("\n") + top + fill + "    return top(x, mat, amb, ctl, n)\n"


def bundled_variant(imports, make_class):
    """The bundles as objects: ``imports``, one class per bundle by ``make_class``, the BUNDLED kernel."""
    return imports + "".join(make_class(name, fields) for name, (fields, _) in BUNDLES.items()) + BUNDLED


BODY = {
    "positional": """
@njit(cache=True)
def leaf(x, w, al, ch, be, mu, fd, tol, h):
    s = 0.0
    for i in range(x.shape[0]):
        s += (x[i] * w + al) / (1.0 + ch * x[i]) + be * math.log1p(x[i]) - mu * tol + fd * h
    return s
@njit(cache=True)
def mid(x, w, al, ch, be, mu, fd, tol, h):
    return leaf(x, w, al, ch, be, mu, fd, tol, h) + leaf(x, w, al, ch, be, mu, fd, tol, 0.5 * h)
@njit(cache=True)
def top(x, w, al, ch, be, mu, fd, tol, h, n):
    s = 0.0
    for k in range(n):
        s += mid(x, w, al, ch, be, mu, fd, tol, h) * 1e-9
    return s
def call(x, n):
    return top(x, 1e-4, 1e-3, 0.4, 1.5, -5e3, 1e4, 1e-3, 1e-6, n)
""",
    "record": record_variant(),
    "namedtuple": bundled_variant("\nfrom typing import NamedTuple\n", namedtuple_class),
    "jitclass": bundled_variant("\nfrom numba.experimental import jitclass\n", jitclass_class),
    "structref": bundled_variant(
        "\nfrom numba.core import types\nfrom numba.experimental import structref\n", structref_class
    ),
}

RUN = """
x = np.linspace(0.0, 1.0, 200)
c0 = time.process_time()
val = call(x, 1)
compile_cpu = time.process_time() - c0
best = math.inf
for _ in range({repeats}):
    t0 = time.perf_counter(); call(x, 2000); best = min(best, time.perf_counter() - t0)
print(json.dumps(dict(cpu=resource.getrusage(resource.RUSAGE_SELF).ru_utime
                      + resource.getrusage(resource.RUSAGE_SELF).ru_stime,
                      compile_cpu=compile_cpu, run_s=best, value=val)))
"""


def one(name, cache_dir, repeats):
    with tempfile.TemporaryDirectory() as d:
        mod = f"{d}/bundle_{name}.py"  # an imported module: numba caches functions of a module file
        with open(mod, "w") as fh:
            fh.write(COMMON + "import json\n" + BODY[name] + RUN.format(repeats=repeats))
        env = {"NUMBA_CACHE_DIR": cache_dir, "PATH": "/usr/bin:/bin"}
        outs = []
        for _ in range(2):  # cold, then with the cache the first run left
            cmd = [sys.executable, "-c", f"import sys; sys.path.insert(0, {d!r}); import bundle_{name}"]
            p = subprocess.run(cmd, capture_output=True, text=True, env=env)
            if p.returncode != 0:
                return {"variant": name, "error": p.stderr.strip().splitlines()[-1]}
            outs.append(json.loads(p.stdout))
        return {
            "variant": name,
            "cold_compile_cpu_s": round(outs[0]["compile_cpu"], 3),
            "cached_load_cpu_s": round(outs[1]["compile_cpu"], 3),
            "warm_run_s": round(outs[0]["run_s"], 5),
            "value": outs[0]["value"],
        }


def main():
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    for name in BODY:
        with tempfile.TemporaryDirectory() as cache:
            print(json.dumps(one(name, cache, repeats)), flush=True)


if __name__ == "__main__":
    main()
