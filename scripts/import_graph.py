#!/usr/bin/env python3
"""Print the package -> package import graph of beobot_drake and flag edges that point up.

    .venv/bin/python scripts/import_graph.py          # every edge, with its layers
    .venv/bin/python scripts/import_graph.py --up     # only the edges that point up

A room is a subpackage (``beobot_drake.world``) or a top-level module
(``beobot_drake.config``); ``systems/`` and ``diagrams/`` are the installed
``beobot_drake.systems`` and ``beobot_drake.diagrams``. Each room has a layer
(DESIGN.md "Layout": algorithms <- systems <- diagrams <- apps); an edge
points up when it goes to a higher layer. Rooms that import each other in a
circle (in any layer) are listed as a cycle. Imports under ``if TYPE_CHECKING:``
and inside functions count too. Exit status 1 if an edge points up or rooms form a cycle.
"""

from __future__ import annotations

import ast
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Source folder -> dotted package, as pyproject.toml's package-dir maps them.
SOURCES = {"beobot_drake": "beobot_drake", "systems": "beobot_drake.systems",
           "diagrams": "beobot_drake.diagrams"}
# Layers, lowest first. A room not named here is a "base" room (messages, timing
# records, the schedule, file helpers) that any layer may use. ``scenario`` holds
# what reads the aggregate ``Scenario`` without building systems.
LAYERS = {
    "algorithms": ("perception", "localization", "navigation", "world", "sensors", "plant",
                   "analysis", "datasets", "driver", "faults", "oracles", "experiments",
                   "hardware"),
    "scenario": ("config", "scenario_loading", "vision_artifacts"),
    "systems": ("systems",),
    "diagrams": ("diagrams",),
    "apps": ("apps", "cli"),
}
RANK = {name: i for i, name in enumerate(("base", *LAYERS))}


def layer_of(room: str) -> str:
    """The layer of ``room`` (the part after ``beobot_drake.``)."""
    return next((layer for layer, rooms in LAYERS.items() if room in rooms), "base")


def room_of(module: str) -> str | None:
    """``world`` for ``beobot_drake.world.crowd``; None outside beobot_drake."""
    parts = module.split(".")
    return parts[1] if parts[0] == "beobot_drake" and len(parts) > 1 else None


def module_of(path: Path, folder: str) -> str:
    rel = path.relative_to(ROOT / folder).with_suffix("")
    parts = [p for p in rel.parts if p != "__init__"]
    return ".".join([SOURCES[folder], *parts])


def imported_modules(path: Path, module: str) -> set[str]:
    """Absolute names of the modules ``path`` imports (relative imports resolved)."""
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")
            if node.level:
                base = base[:len(base) - node.level + 1]
                names.add(".".join(base + ([node.module] if node.module else [])))
            elif node.module:
                names.add(node.module)
    return names


def edges() -> dict[tuple[str, str], list[str]]:
    """(from room, to room) -> the importing modules, for every import across rooms."""
    out: dict[tuple[str, str], list[str]] = defaultdict(list)
    for folder in SOURCES:
        for path in sorted((ROOT / folder).rglob("*.py")):
            module = module_of(path, folder)
            src = room_of(module)
            for name in sorted(imported_modules(path, module)):
                dst = room_of(name)
                if src and dst and dst != src:
                    out[(src, dst)].append(module)
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected sets of more than one room (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = stack[stack.index(v):]
            del stack[stack.index(v):]
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(found)


def main(argv: list[str]) -> int:
    only_up = "--up" in argv
    up = 0
    all_edges = edges()
    for (src, dst), modules in sorted(all_edges.items()):
        lsrc, ldst = layer_of(src), layer_of(dst)
        points_up = RANK[ldst] > RANK[lsrc]
        up += points_up
        if points_up or not only_up:
            mark = "  UP" if points_up else ""
            print(f"{src} ({lsrc}) -> {dst} ({ldst}): {len(modules)}{mark}"
                  + (f"  [{', '.join(sorted(set(modules)))}]" if points_up else ""))
    graph: dict[str, set[str]] = defaultdict(set)
    for src, dst in all_edges:
        graph[src].add(dst)
    loops = cycles(graph)
    for loop in loops:
        print("cycle: " + " <-> ".join(loop))
    print(f"{up} edges point up, {len(loops)} cycles")
    return 1 if up or loops else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
