"""Topological map (§3.1): route lengths, segments, projections, turns, graph distance, errors."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from beobot_drake.world.topological_map import wrap_angle
from beobot_drake.world.topological_map_file import (
    TopologicalMapError,
    load_topological_map,
    topological_map_from_dict,
)

PAPER_LENGTHS = {"LIBR": 511.25, "PROF": 615.48, "ATHL": 401.16}


@pytest.fixture(scope="module")
def topo(world):
    return world.topo


def _interior_safe_s(route, rng, n, clearance=6.0):
    """Arc lengths at least ``clearance`` from every route node."""
    s = rng.uniform(clearance, route.length - clearance, 4 * n)
    d = np.abs(s[:, None] - route.cum_s[None, :]).min(axis=1)
    return s[d > clearance][:n]


def test_route_lengths_match_the_paper(topo):
    assert set(topo.routes) == set(PAPER_LENGTHS)
    for name, paper in PAPER_LENGTHS.items():
        length = topo.route(name).length
        assert abs(length - paper) / paper < 1e-3, (name, length)


def test_four_segments_of_one_to_three_edges(topo):
    for name in PAPER_LENGTHS:
        route = topo.route(name)
        assert len(route.segments) == 4
        for sid in route.segments:
            assert len(topo.segments[sid].edges) in (1, 2, 3)
        assert sum(topo.segments[s].length for s in route.segments) == pytest.approx(route.length)


def test_road_widths_are_6_to_8_m(topo):
    for e in topo.edges.values():
        assert 6.0 <= e.width <= 8.0, e
    route = topo.route("LIBR")
    w = route.width_at(np.linspace(0, route.length, 50))
    assert np.all((w >= 6.0) & (w <= 8.0))


def test_project_point_at_round_trip(topo):
    rng = np.random.default_rng(0)
    for name in PAPER_LENGTHS:
        route = topo.route(name)
        s = _interior_safe_s(route, rng, 200)
        lat = rng.uniform(-2.5, 2.5, len(s))
        xy, heading = route.point_at(s)
        normal = np.column_stack([-np.sin(heading), np.cos(heading)])
        s2, lat2, k, frac = topo.project(name, xy + lat[:, None] * normal)
        np.testing.assert_allclose(s2, s, atol=1e-9)
        np.testing.assert_allclose(lat2, lat, atol=1e-9)
        np.testing.assert_allclose(route.s_at(k, frac), s, atol=1e-9)
        # Scalar calls agree with the vectorized ones.
        one = route.project(xy[0] + lat[0] * normal[0])
        assert one[0] == pytest.approx(s[0]) and one[1] == pytest.approx(lat[0])
        assert isinstance(one[2], int)


def test_lateral_offset_is_positive_on_the_left(topo):
    route = topo.route("ATHL")
    xy, heading = route.point_at(50.0)
    left = xy + 1.5 * np.array([math.cos(heading + math.pi / 2), math.sin(heading + math.pi / 2)])
    right = xy + 1.5 * np.array([math.cos(heading - math.pi / 2), math.sin(heading - math.pi / 2)])
    assert route.project(left)[1] == pytest.approx(1.5)
    assert route.project(right)[1] == pytest.approx(-1.5)


def test_segment_fraction_runs_from_0_to_1(topo):
    route = topo.route("PROF")
    for k in range(4):
        a, b = route.segment_s[k], route.segment_s[k + 1]
        assert route.segment_at(a + 1e-6) == (k, pytest.approx(0.0, abs=1e-6))
        kk, frac = route.segment_at(0.5 * (a + b))
        assert kk == k and frac == pytest.approx(0.5)
    assert route.segment_at(route.length) == (3, pytest.approx(1.0))


def test_turns_at_intersections_with_correct_sign(topo):
    signs = []
    for name in PAPER_LENGTHS:
        route = topo.route(name)
        turns = [x for x in topo.intersections(name) if x.segment >= 0]
        assert [x.segment for x in turns] == [1, 2, 3]
        for x in turns:
            i = route.nodes.index(x.node)
            d_in = route.points[i] - route.points[i - 1]
            d_out = route.points[i + 1] - route.points[i]
            cross = d_in[0] * d_out[1] - d_in[1] * d_out[0]
            angle = math.atan2(cross, float(d_in @ d_out))
            assert x.turn_angle == pytest.approx(angle)
            assert math.radians(59.0) <= abs(x.turn_angle) <= math.radians(91.0)
            # Cross roads exist at every turn.
            assert x.degree >= 3 and topo.degree(x.node) == x.degree
            assert x.s == pytest.approx(route.segment_s[x.segment])
            signs.append(np.sign(x.turn_angle))
    assert {1.0, -1.0} <= set(signs)


def test_intersections_inside_segments_are_gentle(topo):
    for name in PAPER_LENGTHS:
        for x in topo.intersections(name):
            if x.segment < 0:
                assert abs(x.turn_angle) < math.radians(20.0)
                assert x.degree >= 3


def test_graph_distance_along_routes(topo):
    rng = np.random.default_rng(1)
    route = topo.route("LIBR")
    a = rng.uniform(0, route.length, 300)
    b = rng.uniform(0, route.length, 300)
    # The campus roads form trees, so along-route distance is the graph distance.
    np.testing.assert_allclose(topo.graph_distance("LIBR", a, b), np.abs(a - b), atol=1e-6)
    assert topo.graph_distance("LIBR", 10.0, 30.0) == pytest.approx(20.0)


def _square_loop_map() -> dict:
    """A 100 m square; the route goes three sides, so its ends are one side apart."""
    pts = {"a": (0, 0), "b": (100, 0), "c": (100, 100), "d": (0, 100)}
    nodes = [{"id": k, "x": v[0], "y": v[1]} for k, v in pts.items()]
    edges = [{"id": f"{u}{v}", "from": u, "to": v, "length": 100.0, "width": 7.0}
             for u, v in (("a", "b"), ("b", "c"), ("c", "d"), ("d", "a"))]
    return {"format": "beobot_topological_map/1", "nodes": nodes, "edges": edges,
            "segments": [{"id": "s1", "edges": ["ab", "bc"]}, {"id": "s2", "edges": ["cd"]}],
            "routes": [{"name": "R", "start": "a", "goal": "d", "segments": ["s1", "s2"]}]}


def test_graph_distance_takes_the_shorter_way_around():
    m = topological_map_from_dict(_square_loop_map(), "loop")
    assert m.route("R").length == pytest.approx(300.0)
    assert m.graph_distance("R", 0.0, 300.0) == pytest.approx(100.0)
    # 10 m back to a, 100 m along da, 10 m from d: not 280 m along the route.
    assert m.graph_distance("R", 10.0, 290.0) == pytest.approx(120.0)
    assert m.graph_distance("R", 50.0, 60.0) == pytest.approx(10.0)


def test_road_polylines_cover_every_edge(topo):
    lines = topo.road_polylines()
    total = sum(np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p, _ in lines)
    assert total == pytest.approx(sum(e.length for e in topo.edges.values()))
    assert all(p.ndim == 2 and p.shape[1] == 2 and len(p) >= 2 for p, _ in lines)
    assert len(lines) < len(topo.edges)


def test_localization_queries_agree(topo):
    # The queries MCL and the evaluation make at 30 Hz (their speed is measured in
    # benchmarks/bench_world.py): a route point projects back to its arc length, on
    # the centre line, and along a straight stretch the graph distance is the arc.
    route = topo.route("PROF")
    xy = np.array(route.point_at(123.0)[0])
    s, lateral, k, _ = route.project(xy)
    assert s == pytest.approx(123.0, abs=1e-6) and abs(lateral) < 1e-6
    assert k == route.segment_at(123.0)[0]
    assert topo.graph_distance(route, 100.0, 140.0) == pytest.approx(40.0, abs=1e-6)


def test_wrap_angle():
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)


def _write(tmp_path: Path, doc) -> Path:
    p = tmp_path / "map.yaml"
    p.write_text(doc if isinstance(doc, str) else yaml.safe_dump(doc))
    return p


@pytest.mark.parametrize("mutate, field, value", [
    (lambda d: d["nodes"][1].pop("x"), "nodes[1].x", None),
    (lambda d: d["nodes"][2].__setitem__("y", "north"), "nodes[2].y", "north"),
    (lambda d: d["edges"][0].__setitem__("to", "zz"), "edges[0].to", "zz"),
    (lambda d: d["edges"][1].__setitem__("length", 90.0), "edges[1].length", "90.0"),
    (lambda d: d["edges"][2].__setitem__("width", -3), "edges[2].width", "-3"),
    (lambda d: d["segments"][0].__setitem__("edges", ["ab", "cd"]), "segments[0].edges", "cd"),
    (lambda d: d["routes"][0].__setitem__("goal", "c"), "routes[0].goal", "'c'"),
    (lambda d: d["routes"][0].__setitem__("segments", ["s2", "s1"]), "routes[0].segments[0]",
     "s2"),
])
def test_bad_fields_name_file_field_and_value(tmp_path, mutate, field, value):
    doc = _square_loop_map()
    mutate(doc)
    path = _write(tmp_path, doc)
    with pytest.raises(TopologicalMapError) as err:
        load_topological_map(path)
    msg = str(err.value)
    assert str(path) in msg and field in msg
    if value is not None:
        assert value in msg
    else:
        assert "missing" in msg


def test_malformed_yaml_names_the_file(tmp_path):
    path = _write(tmp_path, "nodes: [ {id: a, x: 0\n")
    with pytest.raises(TopologicalMapError, match="malformed YAML") as err:
        load_topological_map(path)
    assert str(path) in str(err.value)
    with pytest.raises(TopologicalMapError, match="file not found"):
        load_topological_map(tmp_path / "nope.yaml")
