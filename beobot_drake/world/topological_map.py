"""The topological map of §3.1: graph G = {V, E}, segments and routes, with fast route queries.

Nodes carry metric coordinates; an edge's cost is its length (the distance
between its end nodes) and it has a road width. A segment is an ordered list of
edges forming a continuous path (§3.1: views within a segment look alike, so
gist classifies segments). A route is a start node, a goal node and the edge
list that joins them, given as consecutive segments ("we specify a path as the
exact location of the end points and a list of edges", §3.1).

A segment's direction: with two or more edges it starts at the node of its
first edge not shared with the second; a single-edge segment runs from its
edge's ``from`` node to its ``to`` node. A route must chain its segments
end to start, from ``start`` to ``goal``.

Route queries take one point or arrays of points and run in numpy (they are
called at 30 Hz): projection to arc length and signed lateral offset (left of
the direction of travel is positive, REP-103), points and headings at arc
length, road width, intersections with their turn angles (§3.2.3, last part:
the angle between the incoming and outgoing edges) and the longitudinal
distance along the graph used as the localization error (§4.1). The YAML
file is read and checked by ``topological_map_file.py``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

# The ``format`` of the YAML document (``to_dict``; ``topological_map_file`` reads it).
MAP_FORMAT = "beobot_topological_map/1"


@dataclass(frozen=True)
class Node:
    id: str
    x: float
    y: float


@dataclass(frozen=True)
class Edge:
    """An undirected road edge; ``length`` is its cost W_e (§3.1), ``width`` the road width."""

    id: str
    a: str
    b: str
    length: float
    width: float


@dataclass(frozen=True)
class Segment:
    """An ordered edge list (§3.1) and its node sequence in the direction of travel."""

    id: str
    edges: tuple[str, ...]
    nodes: tuple[str, ...]
    length: float


@dataclass(frozen=True)
class Intersection:
    """A route node where roads meet; ``turn_angle`` > 0 is a left turn (§3.2.3)."""

    node: str
    s: float
    x: float
    y: float
    in_heading: float
    out_heading: float
    turn_angle: float
    degree: int
    # Index of the route segment that starts here, or -1 inside a segment.
    segment: int


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap to (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(a), 2 * np.pi)


@dataclass(frozen=True)
class Route:
    """A route as a polyline with per-piece edges, widths and segment boundaries."""

    name: str
    start: str
    goal: str
    segments: tuple[str, ...]
    # (edge id, traversed from ``a`` to ``b``) per polyline piece.
    edges: tuple[tuple[str, bool], ...]
    nodes: tuple[str, ...]
    points: np.ndarray = field(repr=False)
    cum_s: np.ndarray = field(repr=False)
    widths: np.ndarray = field(repr=False)
    segment_s: np.ndarray = field(repr=False)
    intersections: tuple[Intersection, ...] = field(repr=False)

    @property
    def length(self) -> float:
        return float(self.cum_s[-1])

    @property
    def headings(self) -> np.ndarray:
        d = np.diff(self.points, axis=0)
        return np.arctan2(d[:, 1], d[:, 0])

    @property
    def start_pose(self) -> tuple[float, float, float]:
        """(x, y, yaw) at the start, facing along the first edge."""
        return float(self.points[0, 0]), float(self.points[0, 1]), float(self.headings[0])

    def _piece(self, s: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.cum_s, s, side="right") - 1, 0, len(self.widths) - 1)

    def project(self, xy: np.ndarray):
        """Nearest route point: (arc length s, signed lateral offset, segment index, fraction l).

        ``xy`` is (2,) or (N, 2); results are scalars or (N,) arrays. The
        lateral offset is positive left of the direction of travel; past the
        route ends it is measured from the end pieces' lines.
        """
        xy = np.asarray(xy, dtype=float)
        single = xy.ndim == 1
        q = xy.reshape(-1, 2)
        p0 = self.points[:-1]
        d = np.diff(self.points, axis=0)
        seg_len = np.diff(self.cum_s)
        u = d / seg_len[:, None]
        rel = q[:, None, :] - p0[None, :, :]
        t = np.clip(np.einsum("nkj,kj->nk", rel, u), 0.0, seg_len[None, :])
        diff = rel - t[:, :, None] * u[None, :, :]
        i = np.argmin(np.einsum("nkj,nkj->nk", diff, diff), axis=1)
        rows = np.arange(len(q))
        s = self.cum_s[i] + t[rows, i]
        lat = u[i, 0] * rel[rows, i, 1] - u[i, 1] * rel[rows, i, 0]
        k, frac = self.segment_at(s)
        if single:
            return float(s[0]), float(lat[0]), int(k[0]), float(frac[0])
        return s, lat, k, frac

    def point_at(self, s: np.ndarray | float):
        """(xy, heading) at arc length ``s`` (clamped to the route); vectorized over ``s``."""
        s_arr = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        i = self._piece(s_arr)
        d = np.diff(self.points, axis=0)
        u = d / np.diff(self.cum_s)[:, None]
        xy = self.points[i] + u[i] * (s_arr - self.cum_s[i])[..., None]
        heading = np.arctan2(u[i, 1], u[i, 0])
        if np.ndim(s) == 0:
            return xy.reshape(2), float(heading)
        return xy, heading

    def width_at(self, s: np.ndarray | float):
        """Road width at arc length ``s``."""
        w = self.widths[self._piece(np.clip(np.asarray(s, dtype=float), 0.0, self.length))]
        return float(w) if np.ndim(s) == 0 else w

    def segment_at(self, s: np.ndarray | float):
        """(route segment index k, fraction l in [0, 1]) at arc length ``s`` (§3.1 particles)."""
        s_arr = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        k = np.clip(np.searchsorted(self.segment_s, s_arr, side="right") - 1, 0,
                    len(self.segments) - 1)
        frac = (s_arr - self.segment_s[k]) / (self.segment_s[k + 1] - self.segment_s[k])
        if np.ndim(s) == 0:
            return int(k), float(frac)
        return k, frac

    def s_at(self, k: np.ndarray | int, frac: np.ndarray | float):
        """Arc length of (route segment index ``k``, fraction ``l``)."""
        k = np.asarray(k)
        s = self.segment_s[k] + np.asarray(frac) * (self.segment_s[k + 1] - self.segment_s[k])
        return float(s) if np.ndim(s) == 0 else s


class TopologicalMap:
    """G = {V, E} with segments and routes (§3.1)."""

    def __init__(self, nodes: list[Node], edges: list[Edge], segments: list[Segment],
                 routes: dict[str, Route]) -> None:
        self.nodes = {n.id: n for n in nodes}
        self.edges = {e.id: e for e in edges}
        self.segments = {s.id: s for s in segments}
        self.routes = routes
        self._node_index = {n.id: i for i, n in enumerate(nodes)}
        self.incident = incident_edges(self.nodes, edges)
        n = len(nodes)
        rows = [self._node_index[e.a] for e in edges] + [self._node_index[e.b] for e in edges]
        cols = [self._node_index[e.b] for e in edges] + [self._node_index[e.a] for e in edges]
        w = [e.length for e in edges] * 2
        self._dist = shortest_path(csr_matrix((w, (rows, cols)), shape=(n, n)), directed=False)
        order = {eid: i for i, eid in enumerate(self.edges)}
        # Per route piece: node indices of its edge (a, b), forward flag, length, edge number.
        self._pieces = {
            r.name: (np.array([[self._node_index[self.edges[e].a],
                                self._node_index[self.edges[e].b]] for e, _ in r.edges]),
                     np.array([fwd for _, fwd in r.edges]),
                     np.array([self.edges[e].length for e, _ in r.edges]),
                     np.array([order[e] for e, _ in r.edges]))
            for r in routes.values()}

    def xy(self, node: str) -> np.ndarray:
        return np.array([self.nodes[node].x, self.nodes[node].y])

    def degree(self, node: str) -> int:
        return len(self.incident[node])

    def route(self, route: str | Route) -> Route:
        if isinstance(route, Route):
            return route
        if route not in self.routes:
            raise KeyError(f"unknown route {route!r}; have {', '.join(self.routes)}")
        return self.routes[route]

    def project(self, route: str | Route, xy: np.ndarray):
        """See ``Route.project``."""
        return self.route(route).project(xy)

    def point_at(self, route: str | Route, s: np.ndarray | float):
        """See ``Route.point_at``."""
        return self.route(route).point_at(s)

    def width_at(self, route: str | Route, s: np.ndarray | float):
        """See ``Route.width_at``."""
        return self.route(route).width_at(s)

    def intersections(self, route: str | Route) -> tuple[Intersection, ...]:
        """Route nodes where three or more roads meet, or segments change, with turn angles."""
        return self.route(route).intersections

    def graph_distance(self, route: str | Route, s_a: np.ndarray | float,
                       s_b: np.ndarray | float):
        """Shortest distance along the graph's edges between route positions ``s_a`` and ``s_b``.

        This is the longitudinal localization error of §4.1 (estimate vs
        truth, both as arc lengths on the route); vectorized, broadcasting.
        """
        r = self.route(route)
        sa, sb = np.broadcast_arrays(np.clip(np.asarray(s_a, float), 0, r.length),
                                     np.clip(np.asarray(s_b, float), 0, r.length))
        ends, fwd, length, piece = self._pieces[r.name]

        def locate(s):
            i = r._piece(s)
            t = s - r.cum_s[i]
            return ends[i], np.where(fwd[i], t, length[i] - t), length[i], piece[i]

        (ea, ta, la, pa), (eb, tb, lb, pb) = locate(sa), locate(sb)
        # From each end of a's edge to each end of b's edge, plus the offsets.
        da = np.stack([ta, la - ta])
        db = np.stack([tb, lb - tb])
        best = np.full(sa.shape, np.inf)
        for i in range(2):
            for j in range(2):
                best = np.minimum(best, da[i] + self._dist[ea[..., i], eb[..., j]] + db[j])
        same = pa == pb
        best = np.where(same, np.minimum(best, np.abs(ta - tb)), best)
        return float(best) if best.ndim == 0 else best

    def road_polylines(self) -> list[tuple[np.ndarray, float]]:
        """Every road as (points (N, 2), width); edges chain through two-way equal-width nodes."""
        done: set[str] = set()
        out = []
        for eid, e in self.edges.items():
            if eid in done:
                continue
            done.add(eid)
            chain = [e.a, e.b]
            for forward in (True, False):
                while True:
                    end = chain[-1] if forward else chain[0]
                    nxt = [x for x in self.incident[end] if x not in done
                           and self.edges[x].width == e.width]
                    if self.degree(end) != 2 or not nxt:
                        break
                    ne = self.edges[nxt[0]]
                    done.add(ne.id)
                    other = ne.b if ne.a == end else ne.a
                    if forward:
                        chain.append(other)
                    else:
                        chain.insert(0, other)
            out.append((np.array([self.xy(n) for n in chain]), e.width))
        return out

    def to_dict(self) -> dict:
        """The YAML document for this map (``topological_map_file`` reads it back)."""
        return {
            "format": MAP_FORMAT,
            "nodes": [{"id": n.id, "x": round(n.x, 4), "y": round(n.y, 4)}
                      for n in self.nodes.values()],
            "edges": [{"id": e.id, "from": e.a, "to": e.b, "length": round(e.length, 4),
                       "width": e.width} for e in self.edges.values()],
            "segments": [{"id": s.id, "edges": list(s.edges)} for s in self.segments.values()],
            "routes": [{"name": r.name, "start": r.start, "goal": r.goal,
                        "segments": list(r.segments)} for r in self.routes.values()],
        }


def incident_edges(nodes, edges) -> dict[str, list[str]]:
    """Edge ids meeting at each node."""
    out: dict[str, list[str]] = {n: [] for n in nodes}
    for e in edges:
        out[e.a].append(e.id)
        out[e.b].append(e.id)
    return out
