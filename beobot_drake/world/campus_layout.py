"""The campus road network: three routes of the paper's lengths, with cross roads (§4, Table I).

Each route is four segments (§4: "Each route consists of four segments.
Between them are intersections that force the system to make decisions");
a segment is one to three edges (§3.1). The plans below give every edge as
(turn before it in degrees, left positive; length in metres), so a route's
length is exactly the sum of its legs: LIBR 511.25 m, PROF 615.48 m,
ATHL 401.16 m. Turns between segments are 60-90 deg, left and right.

Every turn has cross roads (the incoming road goes on straight, and some turns
are four-way), segment-interior nodes have side streets, the roads continue
past each route's start and goal, and PROF crosses an open plaza with a
fountain (§4.2). The three routes lie in three neighbourhoods of one campus.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beobot_drake.world.topological_map import MAP_FORMAT

SIDE_STREET_WIDTH = 6.0
SIDE_STREET_LENGTH = 32.0
CROSS_STUB_LENGTH = 34.0


@dataclass(frozen=True)
class SegmentPlan:
    """Edges as (turn_deg, length_m); side streets per interior node as angles from the road."""

    width: float
    legs: tuple[tuple[float, float], ...]
    side_streets: tuple[tuple[float, ...], ...] = ()
    # At the node that starts this segment (not the first): add a road going on
    # straight from the previous segment, and one backwards from this one.
    through: bool = True
    back: bool = False


@dataclass(frozen=True)
class RoutePlan:
    name: str
    paper_length: float
    origin: tuple[float, float]
    heading_deg: float
    segments: tuple[SegmentPlan, ...]
    start_stub: float = 28.0
    goal_stub: float = 28.0
    # (segment index, interior node index) holding the plaza, if any.
    plaza_at: tuple[int, int] | None = None


ROUTE_PLANS = (
    RoutePlan("LIBR", 511.25, (0.0, 0.0), 0.0, (
        SegmentPlan(7.0, ((0, 90.0), (0, 62.0)), ((90, -90),)),
        SegmentPlan(6.5, ((-90, 118.0),), back=True),
        SegmentPlan(8.0, ((75, 48.0), (12, 52.0)), ((-90,),)),
        SegmentPlan(7.0, ((65, 70.0), (0, 71.25)), ((90,),), back=True),
    )),
    RoutePlan("PROF", 615.48, (150.0, -300.0), 270.0, (
        SegmentPlan(7.5, ((0, 80.0), (0, 85.0)), ((-90,),)),
        SegmentPlan(6.0, ((90, 70.0), (-10, 80.0)), ((90,),), back=True),
        SegmentPlan(8.0, ((-80, 90.0), (-15, 60.0)), ((-100,),)),
        SegmentPlan(7.0, ((70, 70.48), (0, 80.0)), ((90,),)),
    ), plaza_at=(2, 0)),
    RoutePlan("ATHL", 401.16, (-40.0, 250.0), 0.0, (
        SegmentPlan(6.5, ((0, 110.0),)),
        SegmentPlan(7.5, ((-60, 45.0), (0, 50.0)), ((90,),)),
        SegmentPlan(7.0, ((85, 48.0), (10, 40.0)), ((-90,),), back=True),
        SegmentPlan(6.0, ((-90, 60.0), (0, 48.16)), ((90,),)),
    )),
)


@dataclass
class RoadNetwork:
    """The topological map document plus the look (segment id) of every edge and the plazas."""

    topo: dict
    edge_looks: dict[str, str]
    # (route name, node id, heading of the incoming road) per plaza.
    plaza_nodes: list[tuple[str, str, float]]


def _unit(deg: float) -> np.ndarray:
    return np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])


def build_road_network() -> RoadNetwork:
    """Lay out all routes and their cross roads (deterministic)."""
    nodes: list[dict] = []
    edges: list[dict] = []
    segments: list[dict] = []
    routes: list[dict] = []
    looks: dict[str, str] = {}
    plazas: list[tuple[str, str, float]] = []

    def node(nid: str, p: np.ndarray) -> str:
        nodes.append({"id": nid, "x": round(float(p[0]), 4), "y": round(float(p[1]), 4)})
        return nid

    def edge(eid: str, a: str, b: str, width: float, look: str) -> str:
        edges.append({"id": eid, "from": a, "to": b, "width": width})
        looks[eid] = look
        return eid

    def stub(tag: str, at: str, p: np.ndarray, deg: float, length: float, width: float,
             look: str) -> None:
        end = node(f"{tag}_end", p + length * _unit(deg))
        edge(tag, at, end, width, look)

    for plan in ROUTE_PLANS:
        r = plan.name
        legs = sum(length for seg in plan.segments for _, length in seg.legs)
        if abs(legs - plan.paper_length) > 1e-9:
            raise ValueError(f"route plan {r}: legs sum to {legs} m, the paper says "
                             f"{plan.paper_length} m")
        pos = np.array(plan.origin, dtype=float)
        heading = plan.heading_deg
        cur = node(f"{r}_n0", pos)
        first_look = f"{r}_1"
        stub(f"{r}_start", cur, pos, heading + 180.0, plan.start_stub, plan.segments[0].width,
             first_look)
        count = 0
        seg_ids = []
        for k, seg in enumerate(plan.segments):
            sid = f"{r}_{k + 1}"
            seg_ids.append(sid)
            seg_edges = []
            for j, (turn, length) in enumerate(seg.legs):
                if j == 0 and k > 0:
                    prev = plan.segments[k - 1]
                    if seg.through:
                        stub(f"{r}_t{k}", cur, pos, heading, CROSS_STUB_LENGTH,
                             min(prev.width, seg.width), f"{r}_{k}")
                    if seg.back:
                        stub(f"{r}_b{k}", cur, pos, heading + turn + 180.0, CROSS_STUB_LENGTH,
                             min(prev.width, seg.width), sid)
                if j > 0:
                    for m, rel in enumerate(seg.side_streets[j - 1]):
                        stub(f"{r}_s{k + 1}{j}{m}", cur, pos, heading + rel, SIDE_STREET_LENGTH,
                             SIDE_STREET_WIDTH, sid)
                    if plan.plaza_at == (k, j - 1):
                        plazas.append((r, cur, heading))
                heading += turn
                count += 1
                pos = pos + length * _unit(heading)
                nxt = node(f"{r}_n{count}", pos)
                seg_edges.append(edge(f"{r}_e{count}", cur, nxt, seg.width, sid))
                cur = nxt
            segments.append({"id": sid, "edges": seg_edges})
        stub(f"{r}_goal", cur, pos, heading, plan.goal_stub, plan.segments[-1].width,
             seg_ids[-1])
        routes.append({"name": r, "start": f"{r}_n0", "goal": cur, "segments": seg_ids})
    for e in edges:
        a = next(n for n in nodes if n["id"] == e["from"])
        b = next(n for n in nodes if n["id"] == e["to"])
        e["length"] = round(math.hypot(a["x"] - b["x"], a["y"] - b["y"]), 4)
    topo = {"format": MAP_FORMAT, "nodes": nodes, "edges": edges,
            "segments": segments, "routes": routes}
    return RoadNetwork(topo, looks, plazas)
