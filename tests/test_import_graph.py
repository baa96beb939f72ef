"""The package graph of mjswarm has no cycles: no sub-package imports one that imports it back.

Every module under mjswarm/ is parsed (not imported) and every ``import mjswarm...`` / ``from mjswarm...
import`` counts, wherever it stands: at the top, inside a function (a lazy import is still a dependency)
or under ``if TYPE_CHECKING:``. A module belongs to the first component after ``mjswarm.`` (``envs`` for
mjswarm/envs/mujoco/scene.py); a top-level module (mjswarm/config.py) is a package of its own, and
mjswarm/__init__.py is ``mjswarm``.
"""

from __future__ import annotations

import ast
import os
from collections import defaultdict
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "mjswarm"

LEAVES = ("mjswarm.atomic", "mjswarm.metrics_csv", "mjswarm.sensing.scene_index")
"""Modules that import nothing of mjswarm: what sub-packages on both sides of a former cycle share."""


def module_files() -> dict[str, Path]:
    """Dotted module name -> file, for every .py under mjswarm/ (symlinked folders, assets and presets, skipped)."""
    found = {}
    for folder, dirs, files in os.walk(PACKAGE):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in files:
            if name.endswith(".py"):
                path = Path(folder) / name
                parts = ["mjswarm", *path.relative_to(PACKAGE).with_suffix("").parts]
                if parts[-1] == "__init__":
                    parts.pop()
                found[".".join(parts)] = path
    return found


def imported_modules(module: str, path: Path, known: set[str]) -> list[tuple[str, int]]:
    """(mjswarm module or package imported, line) for every import statement in ``path``."""
    is_package = path.name == "__init__.py"
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolved against this module's package
                base = module.split(".") if is_package else module.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            # ``from mjswarm.x import y`` imports module mjswarm.x.y when there is one, else names of mjswarm.x
            out += [(f"{source}.{alias.name}" if f"{source}.{alias.name}" in known else source, node.lineno)
                    for alias in node.names]
    return [(name, line) for name, line in out if name == "mjswarm" or name.startswith("mjswarm.")]


def package_of(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "mjswarm"


def package_edges() -> dict[tuple[str, str], list[str]]:
    """(importing package, imported package) -> the imports behind that edge, as 'file:line imports module'."""
    files = module_files()
    edges: dict[tuple[str, str], set[str]] = defaultdict(set)
    for module, path in sorted(files.items()):
        for target, line in imported_modules(module, path, set(files)):
            a, b = package_of(module), package_of(target)
            if a != b:
                edges[(a, b)].add(f"{path.relative_to(PACKAGE.parent)}:{line} imports {target}")
    return {edge: sorted(imports) for edge, imports in edges.items()}


def strongly_connected(nodes: set[str], edges: set[tuple[str, str]]) -> list[set[str]]:
    """Tarjan's strongly connected components."""
    succ: dict[str, list[str]] = defaultdict(list)
    for a, b in sorted(edges):
        succ[a].append(b)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[set[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in succ[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            components.append(component)

    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return components


def test_the_scanner_sees_every_kind_of_import():
    edges = package_edges()
    assert ("envs", "scenarios") in edges  # a top-level import (mjswarm/envs/core.py)
    assert ("tasks", "learn") in edges  # imports inside functions only (mjswarm/tasks.py)
    assert ("bench", "mjswarm") in edges  # ``import mjswarm`` (mjswarm/bench/run.py)
    assert ("mjswarm", "gym_env") in edges  # mjswarm/__init__.py: inside a function, inside a try
    assert not any(a == b for a, b in edges)


def test_no_cycles_between_sub_packages():
    edges = package_edges()
    nodes = {n for edge in edges for n in edge}
    cycles = [c for c in strongly_connected(nodes, set(edges)) if len(c) > 1]
    report = []
    for component in cycles:
        report.append("cycle among " + ", ".join(sorted(component)) + ":")
        for (a, b), imports in sorted(edges.items()):
            if a in component and b in component:
                report.append(f"  {a} -> {b}")
                report += [f"      {imp}" for imp in imports]
    assert not cycles, "\n".join(report)


def test_leaf_modules_import_nothing_of_mjswarm():
    files = module_files()
    for module in LEAVES:
        assert imported_modules(module, files[module], set(files)) == [], module
