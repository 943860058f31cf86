"""Read and check a topological map document (``topological_map.yaml``, §3.1).

``load_topological_map`` reads the YAML file; ``topological_map_from_dict``
checks a parsed document: every reference is to a defined node, edge or
segment, an edge's stated length is its end nodes' distance, each segment is
a continuous path and each route chains its segments end to start (the
directions are in ``topological_map.py``). Errors raise
``TopologicalMapError`` naming the file, the field path and the value.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from beobot_drake.world.topological_map import (
    MAP_FORMAT,
    Edge,
    Intersection,
    Node,
    Route,
    Segment,
    TopologicalMap,
    incident_edges,
    wrap_angle,
)
from beobot_drake.world.yaml_fields import FieldReader, WorldFileError

# An edge's stated length may differ from its end nodes' distance by this much
# (the coordinates are written with 4 decimals).
_LENGTH_TOL = 2e-3


class TopologicalMapError(WorldFileError):
    """The topological map file is malformed or inconsistent."""


def _orient_segment(rd: FieldReader, sid: str, eids: list[str], edges: dict[str, Edge],
                    path: str) -> tuple[str, ...]:
    first = edges[eids[0]]
    if len(eids) == 1:
        return first.a, first.b
    second = edges[eids[1]]
    shared = {first.a, first.b} & {second.a, second.b}
    if not shared:
        raise rd.fail(f"{path}.edges", eids, f"edges {eids[0]} and {eids[1]} share no node")
    cur = first.a if first.b in shared else first.b
    nodes = [cur]
    for i, eid in enumerate(eids):
        e = edges[eid]
        if cur not in (e.a, e.b):
            raise rd.fail(f"{path}.edges[{i}]", eid, f"does not continue from node {cur}")
        cur = e.b if e.a == cur else e.a
        nodes.append(cur)
    return tuple(nodes)


def _build_route(name: str, start: str, goal: str, seg_ids: list[str], m_nodes: dict[str, Node],
                 edges: dict[str, Edge], segments: dict[str, Segment],
                 incident: dict[str, list[str]], rd: FieldReader, path: str) -> Route:
    nodes = [start]
    pieces: list[tuple[str, bool]] = []
    seg_s = [0.0]
    # Route node index -> index of the segment starting there.
    boundaries: dict[int, int] = {}
    for i, sid in enumerate(seg_ids):
        if i > 0:
            boundaries[len(nodes) - 1] = i
        seg = segments[sid]
        if seg.nodes[0] != nodes[-1]:
            raise rd.fail(f"{path}.segments[{i}]", sid,
                          f"starts at node {seg.nodes[0]}, but the route is at {nodes[-1]}")
        for eid, (u, v) in zip(seg.edges, zip(seg.nodes[:-1], seg.nodes[1:], strict=True),
                               strict=True):
            pieces.append((eid, edges[eid].a == u))
            nodes.append(v)
        seg_s.append(seg_s[-1] + seg.length)
    if nodes[-1] != goal:
        raise rd.fail(f"{path}.goal", goal, f"the segments end at node {nodes[-1]}")
    pts = np.array([[m_nodes[n].x, m_nodes[n].y] for n in nodes])
    cum = np.concatenate([[0.0], np.cumsum([edges[e].length for e, _ in pieces])])
    widths = np.array([edges[e].width for e, _ in pieces])
    d = np.diff(pts, axis=0)
    heads = np.arctan2(d[:, 1], d[:, 0])
    inters = []
    for i in range(1, len(nodes) - 1):
        deg = len(incident[nodes[i]])
        if deg < 3 and i not in boundaries:
            continue
        turn = float(wrap_angle(heads[i] - heads[i - 1]))
        inters.append(Intersection(nodes[i], float(cum[i]), float(pts[i, 0]), float(pts[i, 1]),
                                   float(heads[i - 1]), float(heads[i]), turn, deg,
                                   boundaries.get(i, -1)))
    return Route(name, start, goal, tuple(seg_ids), tuple(pieces), tuple(nodes), pts, cum,
                 widths, np.array(seg_s), tuple(inters))


def _require_known(rd: FieldReader, refs: dict[str, str], known: dict, what: str) -> None:
    """Raise naming the field of the first reference to an undefined ``what``."""
    for field_path, ref in refs.items():
        if not isinstance(ref, str) or ref not in known:
            raise rd.fail(field_path, ref, f"unknown {what}")


def topological_map_from_dict(data: dict, source: str) -> TopologicalMap:
    """Validate a parsed map document; errors name ``source``, the field path and the value."""
    rd = FieldReader(source, TopologicalMapError)
    fmt = rd.string(data, "format", "<top>")
    if fmt != MAP_FORMAT:
        raise rd.fail("format", fmt, f"expected {MAP_FORMAT}")
    nodes: dict[str, Node] = {}
    for i, item in enumerate(rd.items(data, "nodes", "<top>")):
        p = f"nodes[{i}]"
        d = rd.mapping(item, p)
        nid = rd.unique_id(d, "id", p, set(nodes))
        nodes[nid] = Node(nid, rd.number(d, "x", p), rd.number(d, "y", p))
    edges: dict[str, Edge] = {}
    for i, item in enumerate(rd.items(data, "edges", "<top>")):
        p = f"edges[{i}]"
        d = rd.mapping(item, p)
        eid = rd.unique_id(d, "id", p, set(edges))
        a, b = rd.string(d, "from", p), rd.string(d, "to", p)
        _require_known(rd, {f"{p}.from": a, f"{p}.to": b}, nodes, "node")
        if a == b:
            raise rd.fail(f"{p}.to", b, "an edge must join two different nodes")
        length = rd.number(d, "length", p, lo=1e-3)
        true_len = float(np.hypot(nodes[a].x - nodes[b].x, nodes[a].y - nodes[b].y))
        if abs(length - true_len) > _LENGTH_TOL:
            raise rd.fail(f"{p}.length", length,
                          f"differs from the node distance {true_len:.4f} m")
        edges[eid] = Edge(eid, a, b, true_len, rd.number(d, "width", p, lo=0.5, hi=60.0))
    segments: dict[str, Segment] = {}
    for i, item in enumerate(rd.items(data, "segments", "<top>")):
        p = f"segments[{i}]"
        d = rd.mapping(item, p)
        sid = rd.unique_id(d, "id", p, set(segments))
        eids = rd.items(d, "edges", p)
        _require_known(rd, {f"{p}.edges[{j}]": e for j, e in enumerate(eids)}, edges, "edge")
        if len(set(eids)) != len(eids):
            raise rd.fail(f"{p}.edges", eids, "an edge appears twice")
        seg_nodes = _orient_segment(rd, sid, eids, edges, p)
        segments[sid] = Segment(sid, tuple(eids), seg_nodes,
                                float(sum(edges[e].length for e in eids)))
    incident = incident_edges(nodes, edges.values())
    routes: dict[str, Route] = {}
    for i, item in enumerate(rd.items(data, "routes", "<top>", allow_empty=True)):
        p = f"routes[{i}]"
        d = rd.mapping(item, p)
        name = rd.unique_id(d, "name", p, set(routes))
        start, goal = rd.string(d, "start", p), rd.string(d, "goal", p)
        _require_known(rd, {f"{p}.start": start, f"{p}.goal": goal}, nodes, "node")
        seg_ids = rd.items(d, "segments", p)
        _require_known(rd, {f"{p}.segments[{j}]": x for j, x in enumerate(seg_ids)}, segments,
                       "segment")
        routes[name] = _build_route(name, start, goal, seg_ids, nodes, edges, segments,
                                    incident, rd, p)
    return TopologicalMap(list(nodes.values()), list(edges.values()), list(segments.values()),
                          routes)


def load_topological_map(path: str | Path) -> TopologicalMap:
    """Load and validate a topological map YAML file (raises ``TopologicalMapError``)."""
    path = Path(path)
    rd = FieldReader(str(path), TopologicalMapError)
    return topological_map_from_dict(rd.load(path), str(path))
