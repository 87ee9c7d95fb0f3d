"""The import graph of the project's packages keeps the layers (README "Layout", issue #10).

Every module of kernels/, solver/, sweep/ and bench/ is parsed with ``ast``; its imports are
collected wherever they stand (module level or inside a function, absolute or relative) and
resolved to project modules.  Specified:
- no cycle among modules;
- kernels imports neither solver, sweep nor bench; solver imports neither sweep nor bench; sweep
  does not import bench (the layers, bottom up: kernels, solver, sweep, bench);
- no ``from X import _private`` across modules (a name another module needs is public);
- inside sweep, the subpackages keep their order: the analyses (``sweep.analysis``: critical,
  fracture, fields, fit) build on scenes, units and metadata and import neither the study pipeline,
  the CLI nor the figures; the pipeline's storage (``sweep.pipeline.checkpoint``, ``.result``)
  knows nothing of the analyses (a study's analysis stages are ``sweep.pipeline.stages``);
- the package never imports the tests' helpers (``support``, tests/support.py).
Tests are not checked: they may test private helpers.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("kernels", "solver", "sweep", "bench")
LAYER = {p: i for i, p in enumerate(PACKAGES)}  # a module imports only from its own layer or below


def module_files(root: Path, packages=PACKAGES) -> dict:
    """{dotted module name: path} of every .py file under the packages."""
    out = {}
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def imports_of(name: str, path: Path, modules) -> list:
    """[(target module, imported name or None, line)] of every import in the file that resolves
    to a project module; name: the importing module's dotted name."""
    is_pkg = path.name == "__init__.py"
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            for a in node.names:
                target = a.name
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target:
                    out.append((target, None, node.lineno))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base[: len(base) - node.level + (1 if is_pkg else 0)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            for a in node.names:
                sub = f"{mod}.{a.name}"
                if sub in modules:  # from pkg import submodule
                    out.append((sub, None, node.lineno))
                elif mod in modules:
                    out.append((mod, a.name, node.lineno))
    return out


def import_graph(root: Path = ROOT, packages=PACKAGES):
    modules = module_files(root, packages)
    return {m: imports_of(m, p, modules) for m, p in modules.items()}


def cycles(graph) -> list:
    """The strongly connected components with more than one module (or a self-import)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):  # Tarjan; the graph is small, recursion is fine
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w, _, _ in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or any(t == v for t, _, _ in graph[v]):
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def layer_breaches(graph) -> list:
    top = lambda m: m.split(".")[0]  # noqa: E731
    return [
        f"{m} -> {t} (line {ln})" for m, edges in graph.items() for t, _, ln in edges if LAYER[top(t)] > LAYER[top(m)]
    ]


def private_imports(graph) -> set:
    return {
        (m, t, n)
        for m, edges in graph.items()
        for t, n, _ in edges
        if n is not None and n.startswith("_") and not n.startswith("__") and t != m
    }


def test_no_import_cycle():
    assert cycles(import_graph()) == []


def test_layers_import_only_downwards():
    assert layer_breaches(import_graph()) == []


# (importer prefix, forbidden import prefixes): the order inside sweep
SWEEP_RULES = (
    ("sweep.analysis", ("sweep.pipeline", "sweep.cli", "sweep.plot", "sweep.paper_figures", "sweep.warm")),
    ("sweep.pipeline.checkpoint", ("sweep.analysis",)),
    ("sweep.pipeline.result", ("sweep.analysis",)),
    ("sweep.meta", ("sweep.analysis", "sweep.pipeline", "sweep.cli", "sweep.plot")),
    ("sweep.units", ("sweep.analysis", "sweep.pipeline", "sweep.cli", "sweep.plot")),
)


def _under(name: str, prefix: str) -> bool:
    return name == prefix or name.startswith(prefix + ".")


def sweep_breaches(graph, rules=SWEEP_RULES) -> list:
    return [
        f"{m} -> {t} (line {ln})"
        for m, edges in graph.items()
        for t, _, ln in edges
        for who, banned in rules
        if _under(m, who) and any(_under(t, b) for b in banned)
    ]


def test_sweep_subpackages_keep_their_order():
    assert sweep_breaches(import_graph()) == []


def test_the_package_does_not_import_test_helpers():
    bad = []
    for m, path in module_files(ROOT).items():
        for node in ast.walk(ast.parse(path.read_text())):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
            if isinstance(node, ast.ImportFrom) and not node.level:
                names = [node.module or ""]
            bad += [f"{m}: {n}" for n in names if n.split(".")[0] in ("support", "tests", "conftest")]
    assert bad == []


def test_no_private_imports_across_modules():
    assert private_imports(import_graph()) == set()


def test_the_checker_sees_local_relative_and_private_imports(tmp_path):
    """The checks above can fail: a small tree with a function-local relative import closing a
    cycle, a kernels -> sweep edge and a private import is reported as such."""
    (tmp_path / "kernels").mkdir()
    (tmp_path / "sweep").mkdir()
    (tmp_path / "kernels" / "__init__.py").write_text("")
    (tmp_path / "kernels" / "a.py").write_text("def f():\n    from sweep.b import g\n")
    (tmp_path / "sweep" / "__init__.py").write_text("from . import b\n")
    (tmp_path / "sweep" / "b.py").write_text("import kernels.a\n\ndef g():\n    from .c import _h\n")
    (tmp_path / "sweep" / "c.py").write_text("def _h():\n    from . import b\n")
    g = import_graph(tmp_path, ("kernels", "sweep"))
    assert g["sweep"] == [("sweep.b", None, 1)]
    assert sorted(map(sorted, cycles(g))) == [["kernels.a", "sweep.b", "sweep.c"]]
    assert layer_breaches(g) == ["kernels.a -> sweep.b (line 2)"]
    assert private_imports(g) == {("sweep.b", "sweep.c", "_h")}
    assert sweep_breaches(g, (("sweep.b", ("sweep.c",)),)) == ["sweep.b -> sweep.c (line 4)"]
