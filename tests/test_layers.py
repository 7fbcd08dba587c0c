"""The one-way imports of docs/architecture.md, checked with ``ast`` over every import in clipft/
(module level and inside functions)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "clipft"

LAYERS = {
    "": 1,  # clipft/__init__.py
    "errors": 1,
    "interrupt": 1,
    "workers": 1,
    "tasks": 1,
    "models": 1,
    "preprocess": 1,
    "scoring": 1,
    "sim": 1,
    "collect": 2,
    "train": 2,
    "control": 3,
    "eval": 4,
    "baseline": 4,
    "score": 4,
    "scorers": 4,
    "rewards": 4,
    "robots": 5,
    "cli": 6,
    "demo": 6,
    "bench": 6,
}
"""The layer of each top-level module or subpackage: a module imports its own layer or lower ones."""

KNOWN: set[tuple[str, str]] = set()
"""Wrong-way imports that remain (docs/architecture.md, 'Where the code stands'): none. A fixed one
must leave this set; no new one may join it."""

KNOWN_CYCLES: set[tuple[str, ...]] = set()
"""Import cycles that remain: none."""


def import_graph() -> dict[str, set[str]]:
    """{module: the clipft modules it imports}, every ``import`` statement of every module."""
    sources = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        sources[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph = {}
    for module, path in sources.items():
        names = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
                    base = base[: len(base) - (node.level - 1)]
                    name = ".".join(base + ([node.module] if node.module else []))
                else:
                    name = node.module or ""
                names.update([name, *(f"{name}.{alias.name}" for alias in node.names)])
            elif isinstance(node, ast.Import):
                names.update(alias.name for alias in node.names)
        resolved = set()
        for name in names:
            if not name.startswith("clipft"):
                continue
            while name not in sources and "." in name:  # an imported attribute, not a module
                name = name.rsplit(".", 1)[0]
            resolved.add(name)
        graph[module] = resolved - {module, "clipft"}
    return graph


def _part(module: str) -> str:
    bits = module.split(".")
    return bits[1] if len(bits) > 1 else ""


def wrong_way(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    found = set()
    for module, imported in graph.items():
        for other in imported:
            mine, theirs = _part(module), _part(other)
            if (
                LAYERS[theirs] > LAYERS[mine]
                or (mine == "control" and theirs in ("train", "eval"))
                or (mine == "robots" and theirs == "eval")
                or (mine == "sim" and theirs == "robots")
                or (theirs == "cli" and mine != "cli")
            ):
                found.add((module, other))
    return found


def cycles(graph: dict[str, set[str]]) -> set[tuple[str, ...]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = set()

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for other in graph.get(node, ()):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.add(tuple(sorted(component)))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_every_module_has_a_layer():
    assert {_part(module) for module in import_graph()} <= set(LAYERS)


def test_imports_run_one_way():
    assert wrong_way(import_graph()) == KNOWN


def test_no_import_cycle():
    assert cycles(import_graph()) == KNOWN_CYCLES


def test_the_check_sees_a_wrong_way_import_and_a_cycle():
    graph = {
        "clipft.sim.scene": {"clipft.robots.fiducial"},
        "clipft.control.scorer": {"clipft.train.trainer"},
        "clipft.train.x": {"clipft.train.y"},
        "clipft.train.y": {"clipft.train.x", "clipft.tasks"},
    }
    assert wrong_way(graph) == {
        ("clipft.sim.scene", "clipft.robots.fiducial"),
        ("clipft.control.scorer", "clipft.train.trainer"),
    }
    assert cycles(graph) == {("clipft.train.x", "clipft.train.y")}
