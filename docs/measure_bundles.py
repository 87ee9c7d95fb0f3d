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

# the kernel of every bundled variant (the record variant unpacks its 1-element arrays in top)
BUNDLED = """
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
@njit(cache=True)
def top(x, m, a, c, n):
    s = 0.0
    for k in range(n):
        s += mid(x, m, a, c, c.h) * 1e-9
    return s
def call(x, n):
    return top(x, Mat(1e-4, 1e-3, 0.4, 1.5), Amb(-5e3, 1e4), Ctl(1e-3, 1e-6), n)
"""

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
    "record": """
MAT = np.dtype([("w", np.float64), ("alpha", np.float64), ("chi", np.float64), ("beta", np.float64)], align=True)
AMB = np.dtype([("mu_star", np.float64), ("fd_star", np.float64)], align=True)
CTL = np.dtype([("tol", np.float64), ("h", np.float64)], align=True)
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
@njit(cache=True)
def top(x, mat, amb, ctl, n):
    m = mat[0]; a = amb[0]; c = ctl[0]
    s = 0.0
    for k in range(n):
        s += mid(x, m, a, c, c.h) * 1e-9
    return s
def call(x, n):
    mat = np.zeros(1, MAT); mat[0] = (1e-4, 1e-3, 0.4, 1.5)
    amb = np.zeros(1, AMB); amb[0] = (-5e3, 1e4)
    ctl = np.zeros(1, CTL); ctl[0] = (1e-3, 1e-6)
    return top(x, mat, amb, ctl, n)
""",
    "namedtuple": """
from typing import NamedTuple
class Mat(NamedTuple):
    w: float
    alpha: float
    chi: float
    beta: float
class Amb(NamedTuple):
    mu_star: float
    fd_star: float
class Ctl(NamedTuple):
    tol: float
    h: float
""",
    "jitclass": """
from numba.experimental import jitclass
@jitclass([("w", numba.float64), ("alpha", numba.float64), ("chi", numba.float64), ("beta", numba.float64)])
class Mat:
    def __init__(self, w, alpha, chi, beta):
        self.w = w; self.alpha = alpha; self.chi = chi; self.beta = beta
@jitclass([("mu_star", numba.float64), ("fd_star", numba.float64)])
class Amb:
    def __init__(self, mu_star, fd_star):
        self.mu_star = mu_star; self.fd_star = fd_star
@jitclass([("tol", numba.float64), ("h", numba.float64)])
class Ctl:
    def __init__(self, tol, h):
        self.tol = tol; self.h = h
""",
    "structref": """
from numba.core import types
from numba.experimental import structref
@structref.register
class MatT(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((n, types.unliteral(t)) for n, t in fields)
class Mat(structref.StructRefProxy):
    pass
structref.define_proxy(Mat, MatT, ["w", "alpha", "chi", "beta"])
@structref.register
class AmbT(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((n, types.unliteral(t)) for n, t in fields)
class Amb(structref.StructRefProxy):
    pass
structref.define_proxy(Amb, AmbT, ["mu_star", "fd_star"])
@structref.register
class CtlT(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((n, types.unliteral(t)) for n, t in fields)
class Ctl(structref.StructRefProxy):
    pass
structref.define_proxy(Ctl, CtlT, ["tol", "h"])
""",
}

for _k in ("namedtuple", "jitclass", "structref"):
    BODY[_k] += BUNDLED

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
