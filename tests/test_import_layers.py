"""The import graph points down the layers (DESIGN.md "Layout"; ``scripts/import_graph.py``)."""

import importlib.util
from collections import defaultdict
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "import_graph.py"


@pytest.fixture(scope="module")
def graph():
    spec = importlib.util.spec_from_file_location("import_graph", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_no_import_points_up(graph):
    up = [f"{src} -> {dst} {modules}" for (src, dst), modules in graph.edges().items()
          if graph.RANK[graph.layer_of(dst)] > graph.RANK[graph.layer_of(src)]]
    assert up == []


def test_no_cycle_below_the_apps(graph):
    below = defaultdict(set)
    for src, dst in graph.edges():
        if "apps" not in (graph.layer_of(src), graph.layer_of(dst)):
            below[src].add(dst)
    assert graph.cycles(below) == []


def test_the_checks_catch_an_upward_edge_and_a_cycle(graph):
    rank = {room: graph.RANK[graph.layer_of(room)] for room in ("messages", "world", "config",
                                                                 "systems", "diagrams", "cli")}
    assert rank == {"messages": 0, "world": 1, "config": 2, "systems": 3, "diagrams": 4, "cli": 5}
    assert graph.cycles({"world": {"sensors"}, "sensors": {"world"}}) == [["sensors", "world"]]
    assert graph.cycles({"world": {"sensors"}, "sensors": set()}) == []
