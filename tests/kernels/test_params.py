"""The kernels' named argument bundles (kernels/params.py): every compiled function takes at most
10 parameters, and a bundle passed in the place of another is refused; the default build holds
one specialisation per kernel, every kernel compiled without reference counting and none
returning an array."""

import ast
import inspect
import math
import os
from pathlib import Path

import numpy as np
import pytest
from numba.core.errors import TypingError

from kernels import grid, params, state
from kernels.fv import FREE, rhs_mode
from kernels.laws import a_eq

KERNELS = Path(params.__file__).resolve().parent
MAX_PARAMS = 10


def _is_njit(decorator) -> bool:
    node = decorator.func if isinstance(decorator, ast.Call) else decorator
    name = node.attr if isinstance(node, ast.Attribute) else getattr(node, "id", "")
    return name in ("njit", "jit", "generated_jit")


def compiled_functions():
    """(file, line, name, parameter count) of every @njit function under kernels/."""
    out = []
    for path in sorted(KERNELS.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef) and any(_is_njit(d) for d in node.decorator_list):
                a = node.args
                n = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs) + bool(a.vararg) + bool(a.kwarg)
                out.append((path.relative_to(KERNELS.parent).as_posix(), node.lineno, node.name, n))
    return out


def test_no_compiled_function_takes_more_than_ten_parameters():
    found = compiled_functions()
    assert len(found) > 80  # the walk sees the kernels (a broken walk would pass vacuously)
    wide = [f"{f}:{line} {name} ({n})" for f, line, name, n in found if n > MAX_PARAMS]
    assert not wide, "compiled functions with more than 10 parameters: " + ", ".join(wide)


def test_the_walk_agrees_with_the_dispatchers():
    """Every @njit function the walk finds is a numba dispatcher with that many parameters."""
    import importlib

    for f, _, name, n in compiled_functions():
        mod = importlib.import_module(f.removesuffix(".py").replace("/", "."))
        disp = getattr(mod, name)
        assert hasattr(disp, "py_func"), (f, name)
        assert len(inspect.signature(disp.py_func).parameters) == n, (f, name)


def test_bundles_are_built_by_name_only():
    for make in (params.material, params.ambient, params.control, params.problem_of):
        kinds = {
            p.kind for p in list(inspect.signature(make).parameters.values())[2 if make is params.problem_of else 0 :]
        }
        assert kinds == {inspect.Parameter.KEYWORD_ONLY}, make.__name__
    with pytest.raises(TypeError):
        params.material(1.28e-4, 250.0, 0.4, 1.5)  # noqa -- positional values are refused


def _scene(cells=12):
    R_f = grid.reference_faces(cells)
    dvref, Rc = grid.geometry(R_f)
    w, al, ch = 1.28e-4, 250.0, 0.4
    v = grid.uniform_state(R_f, a_eq(0.0, w, al, ch) ** 3)
    mat = params.material(w=w, alpha=al, chi=ch, beta=1.5)
    amb = params.ambient(mu_star=-5e3, fd_star=1e4)
    return v, params.Geometry(dvref, Rc), mat, amb


def test_a_swapped_bundle_does_not_compile():
    v, geo, mat, amb = _scene()
    work, _, surf, _ = state.scratch(v.shape[0])
    f = np.zeros(v.shape[0])
    mode = np.int64(FREE)
    assert rhs_mode(v, params.Problem(geo, mat, amb), mode, work, surf, f) == 0
    # the material record has no mu_star, the ambient no w: numba's typing refuses it (a
    # TypingError, or the KeyError of the record's field lookup)
    with pytest.raises((TypingError, KeyError)):
        rhs_mode(v, params.Problem(geo, amb, mat), mode, work, surf, f)
    with pytest.raises(TypeError):  # refused before numba sees it
        params.problem(geo, amb, mat)


def test_record_fields_hold_the_values_given():
    ctl = params.control(a0=1.2, a_eq=0.9, tol=1e-3, h0=1e-14, t_max=1e6, max_steps=12345, settle=1e-5, peak_drop=0.05)
    assert (ctl["a0"], ctl["a_eq"], ctl["tol"], ctl["h0"]) == (1.2, 0.9, 1e-3, 1e-14)
    assert ctl["t_max"] == 1e6 and ctl["max_steps"] == 12345 and ctl["settle"] == 1e-5 and ctl["peak_drop"] == 0.05
    amb = params.ambient(mu_star=-5e3, fd_star=math.inf)
    assert amb["mu_star"] == -5e3 and amb["fd_star"] == math.inf
    mat = params.material(w=1.28e-4, alpha=250.0, chi=0.4, beta=1.5)
    assert (mat["w"], mat["alpha"], mat["chi"], mat["beta"]) == (1.28e-4, 250.0, 0.4, 1.5)


SPECIALISATIONS = """
import importlib, json, math, pkgutil
import kernels
from sweep.pipeline.execute import warm, warm_fields, representatives
from sweep.warm import KINDS
warm(representatives(KINDS))
warm_fields("auto")
many, arrays_out = {}, {}
for m in pkgutil.walk_packages(kernels.__path__, "kernels."):
    mod = importlib.import_module(m.name)
    for name, obj in vars(mod).items():
        if getattr(obj, "__module__", None) == m.name and hasattr(obj, "signatures"):
            if len(obj.signatures) > 1:
                many[m.name + "." + name] = [str(s) for s in obj.signatures]
            for sig, cres in obj.overloads.items():
                if "array" in str(cres.signature.return_type).lower():
                    arrays_out[m.name + "." + name] = str(cres.signature.return_type)
print(json.dumps({"many": many, "arrays_out": arrays_out}))
"""


def _keywords(decorator) -> dict:
    if not isinstance(decorator, ast.Call):
        return {}
    return {k.arg: getattr(k.value, "value", None) for k in decorator.keywords}


def test_every_kernel_runs_without_reference_counting():
    """Every @njit function under kernels/ is compiled with ``_nrt=False``: no kernel allocates
    (the caller owns every array), so numba's reference counts of array views (row slices,
    ``.view(np.int64)``, bundle fields) are pure cost: they were ~19 % of a solve's compiled time
    (docs/kernels.md).  Without them a kernel cannot allocate (numba refuses to compile it) and
    must not hand an array to Python (nothing would own it):
    test_the_default_build_compiles_each_kernel_once lists the kernels that return arrays."""
    missing = []
    for path in sorted(KERNELS.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef):
                for d in node.decorator_list:
                    if _is_njit(d) and _keywords(d).get("_nrt", True) is not False:
                        missing.append(f"{path.relative_to(KERNELS.parent).as_posix()}:{node.lineno} {node.name}")
    assert len(compiled_functions()) > 80
    assert not missing, "kernels compiled with reference counting: " + ", ".join(missing)


def test_the_default_build_compiles_each_kernel_once(tmp_path):
    """What sweep.warm compiles (every solver, fields) holds one specialisation per kernel: a
    literal constant or a second argument type would compile a kernel (and every caller above
    it) again.  The one exception: kernels.observe.reset, one per observables layout (the
    solver's and the Eulerian loop's records).  Compiled cold, in an empty cache of its own: a
    kernel loaded from the cache lists only the signatures its process asked for, so a filled
    cache would hide a second specialisation."""
    import json
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["GELSWEEP_CACHE_DIR"] = str(tmp_path)
    p = subprocess.run(
        [sys.executable, "-c", SPECIALISATIONS], capture_output=True, text=True, cwd=KERNELS.parent, env=env
    )
    assert p.returncode == 0, p.stderr[-2000:]
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert set(out["many"]) <= {"kernels.observe.reset"}, out["many"]
    # compiled without reference counting (test_every_kernel_runs_without_reference_counting), a
    # kernel returning an array to Python would hand back memory nothing owns; numba refuses a
    # returned array that is not an argument, but not a tuple of views.  The one such kernel is
    # kernels.fv.work_rows: row views of its argument, for other kernels only.
    assert set(out["arrays_out"]) <= {"kernels.fv.work_rows"}, out["arrays_out"]
