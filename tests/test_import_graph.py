"""The package's import graph, read from the source with ``ast`` (imports inside functions included):
no circles, core imports nothing outside core but gest_drake.errors, and no layer imports a higher one.

Layers, lowest first: base (the package itself and errors) < core < systems, robot and the file
utilities (store, video, parallel, cluster, progress) < demonstrator < the jobs (every other module at the top
level) < cli. A module may import its own layer and the ones below.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "gest_drake"

BASE, CORE, SYSTEMS, DEMONSTRATOR, JOBS, CLI = range(6)
LAYER_NAMES = ("base", "core", "systems/robot", "demonstrator", "jobs", "cli")
_PACKAGE_LAYERS = {"core": CORE, "systems": SYSTEMS, "robot": SYSTEMS, "demonstrator": DEMONSTRATOR}
# Top-level modules are jobs unless listed here: the file and process utilities sit with systems (a
# systems module reads videos, the demonstrator writes datasets through them).
_MODULE_LAYERS = {"gest_drake": BASE, "gest_drake.errors": BASE, "gest_drake.store": SYSTEMS,
                  "gest_drake.video": SYSTEMS, "gest_drake.parallel": SYSTEMS, "gest_drake.progress": SYSTEMS,
                  "gest_drake.bounds": SYSTEMS, "gest_drake.cluster": SYSTEMS, "gest_drake.dask_worker": SYSTEMS,
                  "gest_drake.cli": CLI, "gest_drake.__main__": CLI}


def _modules(package: Path = PACKAGE) -> dict[str, Path]:
    """Every module of the package by dotted name (a package by its own name, for its __init__)."""
    modules = {}
    for path in sorted(package.rglob("*.py")):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    return modules


def _resolve(name: str, modules: dict) -> str | None:
    """The package module a dotted name refers to (the longest prefix that is one)."""
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def import_graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    """module -> the package modules it imports anywhere in its source."""
    modules = _modules(package)
    graph = {}
    for module, path in modules.items():
        here = module if path.name == "__init__.py" else module.rpartition(".")[0]
        imported = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parent = here.split(".")[: len(here.split(".")) - node.level + 1]
                    base = ".".join(parent + ([base] if base else []))
                # ``from package import name``: name is a module, or something the package defines
                names = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base
                         for alias in node.names]
            else:
                continue
            for name in names:
                if name.split(".")[0] == package.name:
                    target = _resolve(name, modules)
                    if target and target != module:
                        imported.add(target)
        graph[module] = imported
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle as [a, b, ..., a], or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(module: str) -> list[str] | None:
        state[module] = 1
        path.append(module)
        for target in sorted(graph.get(module, ())):
            if state.get(target) == 1:
                return path[path.index(target):] + [target]
            if target not in state:
                found = visit(target)
                if found:
                    return found
        path.pop()
        state[module] = 2
        return None

    for module in sorted(graph):
        if module not in state:
            found = visit(module)
            if found:
                return found
    return None


@functools.lru_cache(maxsize=1)
def _package_graph() -> dict[str, set[str]]:
    return import_graph()


def layer(module: str) -> int:
    if module in _MODULE_LAYERS:
        return _MODULE_LAYERS[module]
    parts = module.split(".")
    return _PACKAGE_LAYERS.get(parts[1], JOBS) if len(parts) > 1 else BASE


def test_the_graph_sees_imports_inside_functions_and_relative_ones(tmp_path):
    package = tmp_path / "gest_drake"
    (package / "core").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "core" / "__init__.py").write_text("")
    (package / "core" / "a.py").write_text("def f():\n    from gest_drake import report\n")
    (package / "core" / "b.py").write_text("from . import a\nfrom .a import f\n")
    (package / "report.py").write_text("import gest_drake.core.b as b\n")
    graph = import_graph(package)
    assert graph["gest_drake.core.a"] == {"gest_drake.report"}
    assert graph["gest_drake.core.b"] == {"gest_drake.core.a"}
    assert graph["gest_drake.report"] == {"gest_drake.core.b"}
    assert find_cycle(graph) == ["gest_drake.core.a", "gest_drake.report", "gest_drake.core.b", "gest_drake.core.a"]
    assert find_cycle({"x": {"y"}, "y": set()}) is None


def test_no_import_circles():
    cycle = find_cycle(_package_graph())
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_core_imports_only_core_and_errors():
    outside = sorted((module, target) for module, targets in _package_graph().items()
                     if module.startswith("gest_drake.core") for target in targets
                     if not target.startswith("gest_drake.core") and target != "gest_drake.errors")
    assert not outside, f"core imports outside core: {outside}"


@pytest.mark.parametrize("module", sorted(_modules()))
def test_no_module_imports_a_higher_layer(module):
    upward = sorted(target for target in _package_graph()[module] if layer(target) > layer(module))
    assert not upward, (f"{module} ({LAYER_NAMES[layer(module)]}) imports "
                        + ", ".join(f"{t} ({LAYER_NAMES[layer(t)]})" for t in upward))
