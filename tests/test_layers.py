"""The import contract: layers import downwards only, and module-level imports form no cycle.

Layers, lowest first (DESIGN.md, "the way the data flows")::

    base      fuzzypdc (the package's __init__), fuzzypdc.errors, fuzzypdc._validation, fuzzypdc.io
    generic   fuzzypdc.ts, fuzzypdc.synthesis, fuzzypdc.pdc, fuzzypdc.interop (python-control
              adapters; python-control, which imports matplotlib, only inside functions)
    robot     fuzzypdc.robot
    deploy    fuzzypdc.deploy
    study     fuzzypdc.study
    report    fuzzypdc.report
    cli       fuzzypdc.cli

A module may import its own layer and the layers below it, at module level or inside a function.
The module-level imports form an acyclic graph.  The checks read the source with `ast`, so they
see every import, including those of code paths the other tests never run.
"""

from __future__ import annotations

import ast
import functools
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "fuzzypdc"

LAYERS = ("base", "generic", "robot", "deploy", "study", "report", "cli")
#: First component after ``fuzzypdc.`` -> layer; the package's own ``__init__`` is base.
LAYER_OF = {
    "errors": "base",
    "_validation": "base",
    "io": "base",
    "ts": "generic",
    "synthesis": "generic",
    "pdc": "generic",
    "interop": "generic",
    "robot": "robot",
    "deploy": "deploy",
    "study": "study",
    "report": "report",
    "cli": "cli",
}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
PACKAGES = {name for name, p in MODULES.items() if p.name == "__init__.py"}


def layer(module: str) -> str:
    """The layer of a ``fuzzypdc`` module (an unlisted top-level module is an error)."""
    parts = module.split(".")
    if len(parts) == 1:
        return "base"
    try:
        return LAYER_OF[parts[1]]
    except KeyError:
        raise AssertionError(
            f"{module}: no layer for fuzzypdc.{parts[1]}; add it to LAYER_OF in this test"
        ) from None


def _resolve(module: str, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".") if module in PACKAGES else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _targets(module: str, node) -> list[str]:
    """The ``fuzzypdc`` modules an import statement loads (the named ones, not their parents)."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    elif isinstance(node, ast.ImportFrom):
        origin = _resolve(module, node)
        # ``from fuzzypdc.x import y`` loads fuzzypdc.x.y when y is a submodule
        names = [
            f"{origin}.{a.name}" if f"{origin}.{a.name}" in MODULES else origin for a in node.names
        ]
    else:  # importlib.import_module("fuzzypdc....") with a literal name
        names = [node.args[0].value]
    return [n for n in names if n == "fuzzypdc" or n.startswith("fuzzypdc.")]


def _is_import_module_call(node) -> bool:
    return (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Attribute | ast.Name)
        and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
        and len(node.args) == 1
        and isinstance(node.args[0], ast.Constant)
        and isinstance(node.args[0].value, str)
    )


def _imports(module: str) -> list[tuple[str, int, bool]]:
    """``(target, line, at_module_level)`` for every ``fuzzypdc`` import of ``module``."""
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"), filename=str(MODULES[module]))
    found = []

    def visit(node, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inside = in_function or isinstance(
                child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda
            )
            if isinstance(child, ast.Import | ast.ImportFrom) or _is_import_module_call(child):
                for target in _targets(module, child):
                    found.append((target, child.lineno, not inside))
            visit(child, inside)

    visit(tree, False)
    return found


@functools.cache
def _all_imports() -> dict[str, list[tuple[str, int, bool]]]:
    """`_imports` of every module, parsed once, when a test first asks (not while pytest
    collects: every worker collects this file, one runs it)."""
    return {m: _imports(m) for m in MODULES}


def _edge(module: str, target: str, line: int) -> str:
    return f"{module} ({layer(module)}) -> {target} ({layer(target)})  [line {line}]"


def test_every_module_has_a_layer():
    assert {layer(m) for m in MODULES} <= set(LAYERS)
    assert {"fuzzypdc.ts", "fuzzypdc.synthesis", "fuzzypdc.robot", "fuzzypdc.cli"} <= PACKAGES


def test_the_parser_sees_module_and_function_level_imports():
    # known answers on a module that imports at both levels
    found = {(t, top) for t, _, top in _all_imports()["fuzzypdc.cli.commands.design"]}
    assert ("fuzzypdc.robot.design", False) in found
    assert ("fuzzypdc.study.config", False) in found
    found = {(t, top) for t, _, top in _all_imports()["fuzzypdc.ts.it2"]}
    assert ("fuzzypdc.ts.model", True) in found


def test_no_module_imports_a_higher_layer():
    rank = {name: i for i, name in enumerate(LAYERS)}
    bad = {
        _edge(m, target, line)
        for m, imports in _all_imports().items()
        for target, line, _ in imports
        if rank[layer(target)] > rank[layer(m)]
    }
    assert not bad, (
        f"{len(bad)} import(s) of a higher layer (order: {' < '.join(LAYERS)}); move the code "
        "down or the import up:\n  " + "\n  ".join(sorted(bad))
    )


def _module_graph() -> dict[str, dict[str, int]]:
    """Module-level import graph; importing ``a.b.c`` also runs the ``a.b`` package's __init__."""
    graph: dict[str, dict[str, int]] = {m: {} for m in MODULES}
    for m, imports in _all_imports().items():
        for target, line, top in imports:
            if not top:
                continue
            parts = target.split(".")
            chain = [".".join(parts[:k]) for k in range(2, len(parts) + 1)]
            for t in chain:
                # a package the importer lives in has started its __init__ already
                if t != m and t in MODULES and not m.startswith(t + "."):
                    graph[m].setdefault(t, line)
    return graph


def _cycles(graph: dict[str, dict[str, int]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out = []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(graph[root]))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(graph[w])))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_cycle_finder_on_a_known_graph():
    graph = {"a": {"b": 1}, "b": {"c": 1}, "c": {"a": 1}, "d": {"a": 1}, "e": {}}
    assert _cycles(graph) == [["a", "b", "c"]]
    assert _cycles({"a": {"b": 1}, "b": {}}) == []


def test_module_level_imports_have_no_cycle():
    graph = _module_graph()
    cycles = _cycles(graph)
    lines = []
    for comp in cycles:
        members = set(comp)
        edges = [
            f"{m} -> {t}  [line {line}]"
            for m in comp
            for t, line in sorted(graph[m].items())
            if t in members
        ]
        lines.append(f"cycle among {', '.join(comp)}:\n    " + "\n    ".join(edges))
    assert not cycles, (
        f"{len(cycles)} import cycle(s) at module level; move one import of each into the "
        "function that needs it, or the shared code into a lower module:\n  " + "\n  ".join(lines)
    )


# ------------------------------------------------------------------------ what an import loads


#: The child interpreters run these sources, whatever the caller's environment selects.
_ENV = {
    **{k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "MPLBACKEND")},
    "PYTHONPATH": str(SRC),
}


def _loaded_after(code: str) -> set[str]:
    """Names in ``sys.modules`` after running ``code`` in a fresh interpreter on these sources."""
    probe = f"{code}\nimport sys\nprint('\\n'.join(sorted(sys.modules)))\n"
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, env=_ENV, check=False
    )
    assert done.returncode == 0, done.stderr
    return set(done.stdout.split())


def _heavy(loaded: set[str], roots: tuple[str, ...]) -> list[str]:
    return sorted(m for m in loaded if m.split(".")[0] in roots or m in roots)


HAS_PDC = importlib.util.find_spec("fuzzypdc.pdc") is not None


def _generic_modules() -> list[str]:
    mods = [m for m in MODULES if layer(m) == "generic"]
    return sorted(m for m in mods if HAS_PDC or not m.startswith("fuzzypdc.pdc"))


def test_generic_modules_load_no_application_and_no_matplotlib():
    mods = _generic_modules()
    assert "fuzzypdc.ts.model" in mods and "fuzzypdc.synthesis.it2" in mods
    if HAS_PDC:
        assert "fuzzypdc.pdc" in mods
    loaded = _loaded_after("\n".join(f"import {m}" for m in mods))
    assert set(mods) <= loaded
    above = sorted(
        m for m in loaded if m.startswith("fuzzypdc.") and layer(m) not in ("base", "generic")
    )
    assert not above, f"importing {', '.join(mods)} loads {', '.join(above)}"
    assert not _heavy(loaded, ("matplotlib",))


@pytest.mark.skipif(not HAS_PDC, reason="fuzzypdc.pdc is not on this branch yet (written apart)")
def test_pdc_alone_loads_no_application():
    loaded = _loaded_after("import fuzzypdc.pdc")
    assert not [m for m in loaded if m.startswith(("fuzzypdc.robot", "fuzzypdc.study"))]


def test_cli_parser_loads_no_numerical_stack():
    loaded = _loaded_after(
        "import fuzzypdc.cli\n"
        "fuzzypdc.cli._parser()\n"
        "try:\n"
        "    fuzzypdc.cli.main(['--help'])\n"
        "except SystemExit:\n"
        "    pass\n"
    )
    assert "fuzzypdc.cli.commands.run" in loaded  # the commands were registered
    assert not _heavy(loaded, ("cvxpy", "numba", "matplotlib", "numpy", "scipy"))


def test_import_fuzzypdc_is_light():
    loaded = _loaded_after("import fuzzypdc\nfuzzypdc.__all__\ndir(fuzzypdc)")
    assert not _heavy(loaded, ("cvxpy", "numba", "matplotlib", "scipy"))
    # the public names are imported on first use, not by ``import fuzzypdc``
    assert not [m for m in loaded if m.startswith("fuzzypdc.")]


# ------------------------------------------------------------------ the user's matplotlib backend

_PLOTS_PROBE = """
import matplotlib
matplotlib.use("svg")
import importlib, pkgutil, sys, tempfile
import fuzzypdc.report.plots as plots
assert "matplotlib.pyplot" not in sys.modules
for info in pkgutil.iter_modules(plots.__path__):
    importlib.import_module(f"fuzzypdc.report.plots.{info.name}")
records = [
    {"status": "ok", "params": {"x": x, "y": y},
     "result": {"feasible": x + y < 3, "decay_rate": 0.1 * (x + y)}}
    for x in range(3) for y in range(3)
]
with tempfile.TemporaryDirectory() as d:
    written = plots.sweep_figures(records, d)
    assert sorted(p.name for p in written) == ["decay_rate.png", "feasibility.png"], written
    assert all(p.stat().st_size > 0 for p in written)
print("BACKEND", matplotlib.get_backend())
print("PYPLOT", "matplotlib.pyplot" in sys.modules)
"""


def test_plots_leave_the_users_backend_alone():
    done = subprocess.run(
        [sys.executable, "-c", _PLOTS_PROBE], capture_output=True, text=True, env=_ENV, check=False
    )
    assert done.returncode == 0, done.stderr
    out = dict(line.split(" ", 1) for line in done.stdout.splitlines())
    assert out["BACKEND"] == "svg"
    assert out["PYPLOT"] == "False"  # figures are written without pyplot
