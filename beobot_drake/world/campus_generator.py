"""Deterministic campus generator (DESIGN.md "World"); writes ``models/campus``.

    python -m beobot_drake.world.campus_generator [--out models/campus]

Writes the topological map (``topological_map.yaml``, §3.1), the campus spec
(``campus.yaml``: looks, plazas, buildings, static obstacles) and the merged
glTF meshes with their textures (``meshes/``). The road network comes from
``campus_layout``; buildings line every road 2-6 m behind its edge; trees,
lamps, signs, benches, bike racks, trash cans and planters stand off the
drivable road, except a few "margin" obstacles per route placed inside the
road edge so that the navigator must avoid them (§4.2, Fig. 26: street signs,
a long bike rack). PROF's plaza holds the fountain (§4.2) off the route line.

All randomness comes from generators seeded by stable names, so every run
writes the same bytes.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from beobot_drake.world.campus_layout import ROUTE_PLANS, build_road_network
from beobot_drake.world.campus_meshes import write_campus_meshes
from beobot_drake.world.campus_spec import Building, Campus, Look, Obstacle, Plaza, spec_round
from beobot_drake.world.textures import stable_seed
from beobot_drake.world.topological_map import TopologicalMap
from beobot_drake.world.topological_map_file import topological_map_from_dict

# One look per route segment (DESIGN.md "World": facade palette and height,
# tree kind and spacing, road surface, flanks, edge marking).
_LOOKS = {
    "LIBR_1": ("brick", ((165, 70, 50), (140, 60, 45), (185, 95, 70)), (30, 60, 120), (12, 20),
               (3, 5), "round", 14.0, (50, 95, 40), "pavers", "paving", "curb"),
    "LIBR_2": ("plaster", ((230, 215, 185), (215, 200, 170), (240, 230, 210)), (150, 40, 40),
               (9, 14), (2, 4), "columnar", 9.0, (40, 80, 35), "brick", "grass", "curb_line"),
    "LIBR_3": ("panels", ((190, 190, 185), (160, 165, 170), (215, 215, 210)), (230, 150, 20),
               (14, 24), (4, 6), "round", 18.0, (75, 120, 50), "concrete", "grass_dry",
               "white_line"),
    "LIBR_4": ("glass", ((90, 140, 190), (70, 120, 170), (110, 160, 200)), (200, 200, 210),
               (16, 28), (3, 6), "palm", 12.0, (80, 130, 60), "asphalt_light", "paving", "curb"),
    "PROF_1": ("brick", ((200, 160, 100), (185, 145, 90), (215, 175, 120)), (20, 90, 60), (8, 14),
               (2, 5), "conifer", 10.0, (30, 70, 40), "asphalt_dark", "grass", "white_line"),
    "PROF_2": ("plaster", ((245, 245, 240), (230, 150, 110), (235, 235, 225)), (60, 60, 140),
               (6, 10), (2, 4), "round", 8.0, (60, 115, 45), "concrete", "grass", "curb"),
    "PROF_3": ("panels", ((215, 200, 170), (200, 185, 155), (225, 215, 190)), (120, 30, 30),
               (10, 16), (3, 6), "round", 12.0, (70, 125, 55), "pavers", "mulch", "curb_line"),
    "PROF_4": ("brick", ((120, 40, 35), (105, 35, 30), (140, 55, 45)), (220, 200, 60), (12, 18),
               (3, 5), "palm", 14.0, (90, 140, 60), "asphalt_light", "paving", "yellow_line"),
    "ATHL_1": ("panels", ((240, 240, 240), (225, 225, 230), (200, 40, 40)), (200, 30, 30),
               (10, 16), (2, 5), "columnar", 12.0, (45, 90, 45), "asphalt_dark", "grass",
               "yellow_line"),
    "ATHL_2": ("glass", ((80, 150, 120), (60, 130, 100), (100, 170, 140)), (240, 240, 240),
               (14, 20), (4, 6), "conifer", 15.0, (35, 75, 45), "concrete", "paving", "curb"),
    "ATHL_3": ("plaster", ((170, 180, 200), (150, 160, 185), (190, 200, 215)), (250, 160, 40),
               (8, 12), (2, 4), "round", 10.0, (85, 130, 50), "asphalt_light", "grass_dry",
               "white_line"),
    "ATHL_4": ("brick", ((215, 120, 60), (195, 105, 50), (230, 140, 80)), (40, 40, 40), (6, 10),
               (2, 5), "palm", 9.0, (95, 145, 65), "brick", "grass", "curb_line"),
}
# Tree size ranges by species: trunk radius, trunk (footprint) height, canopy radius, height.
_TREES = {
    "round": ((0.18, 0.26), (2.6, 3.2), (2.2, 3.2), (3.5, 5.0)),
    "conifer": ((0.18, 0.24), (2.4, 2.8), (1.8, 2.4), (6.0, 8.0)),
    "palm": ((0.2, 0.26), (8.0, 11.0), (2.2, 2.8), (1.2, 1.8)),
    "columnar": ((0.14, 0.18), (2.4, 2.8), (0.9, 1.3), (5.0, 7.0)),
}
# Kinds placed inside the road edge (all cut the 0.60 m LRF plane).
_MARGIN_KINDS = ("bike_rack", "sign", "trash_can")
PLAZA_HALF = (20.0, 18.0)
FOUNTAIN_OFFSET = 10.0


@dataclass
class _Placer:
    """Accepted footprints as oriented boxes [cx, cy, yaw, hx, hy] for overlap tests."""

    roads: np.ndarray
    solids: list

    def free(self, box: tuple[float, float, float, float, float], road_gap: float | None,
             solid_gap: float) -> bool:
        """Clear of solids by ``solid_gap`` and of roads by ``road_gap`` (None: roads allowed)."""
        if road_gap is not None and _overlaps(box, self.roads, road_gap).any():
            return False
        return not (self.solids and _overlaps(box, np.array(self.solids), solid_gap).any())


def _overlaps(a: tuple, bs: np.ndarray, gap: float) -> np.ndarray:
    """Separating-axis test: is box ``a`` closer than ``gap`` (along some axis) to boxes ``bs``?"""
    bs = np.asarray(bs, dtype=float).reshape(-1, 5)
    ca, sa = math.cos(a[2]), math.sin(a[2])
    cb, sb = np.cos(bs[:, 2]), np.sin(bs[:, 2])
    d = bs[:, :2] - np.array(a[:2])
    hit = np.ones(len(bs), bool)
    axes = [(np.full(len(bs), ca), np.full(len(bs), sa)), (np.full(len(bs), -sa),
            np.full(len(bs), ca)), (cb, sb), (-sb, cb)]
    for ux, uy in axes:
        ra = abs(a[3]) * np.abs(ca * ux + sa * uy) + abs(a[4]) * np.abs(-sa * ux + ca * uy)
        rb = bs[:, 3] * np.abs(cb * ux + sb * uy) + bs[:, 4] * np.abs(-sb * ux + cb * uy)
        hit &= np.abs(d[:, 0] * ux + d[:, 1] * uy) < ra + rb + gap
    return hit


def _looks() -> dict[str, Look]:
    return {name: Look(name, v[0], v[1], v[2], (float(v[3][0]), float(v[3][1])),
                       (float(v[4][0]), float(v[4][1])), v[5], v[6], v[7], v[8], v[9], v[10])
            for name, v in _LOOKS.items()}


def _edge_frame(topo: TopologicalMap, eid: str):
    e = topo.edges[eid]
    a, b = topo.xy(e.a), topo.xy(e.b)
    u = (b - a) / e.length
    return e, a, u, np.array([-u[1], u[0]])


def _road_boxes(topo: TopologicalMap) -> np.ndarray:
    """Each road edge as a box from node to node, extended by half a width past both nodes."""
    rows = []
    for eid in topo.edges:
        e, a, u, _ = _edge_frame(topo, eid)
        c = a + u * e.length / 2
        rows.append([c[0], c[1], math.atan2(u[1], u[0]), e.length / 2 + e.width / 2, e.width / 2])
    return np.array(rows)


def _place_buildings(topo, looks, road_looks, placer, plazas) -> list[Building]:
    out: list[Building] = []
    # Dead ends first: a building closes the view down every stub road.
    for eid, e in topo.edges.items():
        if topo.degree(e.b) == 1:
            out.extend(_terminal_building(topo, eid, looks[road_looks[eid]], placer, plazas, out))
    for eid in topo.edges:
        e, a, u, n = _edge_frame(topo, eid)
        look = looks[road_looks[eid]]
        heading = math.atan2(u[1], u[0])
        for side in (1, -1):
            rng = np.random.default_rng(stable_seed("buildings", eid, side))
            t = rng.uniform(1.0, 6.0)
            while t < e.length + 4.0:
                front = rng.uniform(14.0, 34.0)
                depth = rng.uniform(12.0, 22.0)
                setback = rng.uniform(*look.setback)
                c = a + u * (t + front / 2) + n * side * (e.width / 2 + setback + depth / 2)
                yaw = heading if side > 0 else heading + math.pi
                box = (c[0], c[1], math.atan2(math.sin(yaw), math.cos(yaw)), front / 2, depth / 2)
                if placer.free(box, 1.99, 2.0) and not _overlaps(box, plazas, 3.0).any():
                    out.append(_building(out, look.name, box, rng.uniform(*look.height)))
                    placer.solids.append(box)
                    t += front + rng.uniform(4.0, 12.0)
                else:
                    t += 3.0
    return out


def _building(placed: list[Building], look: str, box: tuple, height: float) -> Building:
    """A building numbered within its look, with values as written to the spec."""
    bid = f"B_{look}_{sum(b.look == look for b in placed):02d}"
    return Building(bid, look, *(spec_round(v) for v in box), spec_round(height))


def _terminal_building(topo, eid, look, placer, plazas, out) -> list[Building]:
    """A building closing the view at a dead end, facing back along the road."""
    e, a, u, _ = _edge_frame(topo, eid)
    rng = np.random.default_rng(stable_seed("terminal", eid))
    depth = rng.uniform(12.0, 18.0)
    # The road's own box reaches half a width past its end: stay 2.5 m beyond that.
    c = topo.xy(e.b) + u * (e.width / 2 + 2.5 + depth / 2)
    # Street facade (local -y) faces back along the road: local +y is the road direction.
    box = (c[0], c[1], math.atan2(-u[0], u[1]), e.width / 2 + rng.uniform(8.0, 14.0), depth / 2)
    if not placer.free(box, 1.99, 2.0) or _overlaps(box, plazas, 3.0).any():
        return []
    placer.solids.append(box)
    return [_building(out, look.name, box, rng.uniform(*look.height))]


class _Obstacles:
    def __init__(self, placer: _Placer) -> None:
        self.placer = placer
        self.items: list[Obstacle] = []

    def add(self, kind: str, look: str, x: float, y: float, yaw: float, params: dict,
            half: tuple[float, float], species: str = "", on_road: bool = False,
            road_gap: float | None = 0.2, solid_gap: float = 0.3, check: bool = True) -> bool:
        """Add unless it would overlap a solid (or, off-road kinds, a road); ``check=False``
        skips the tests for pieces the caller has already placed clear."""
        box = (x, y, yaw, half[0], half[1])
        if check and not self.placer.free(box, None if on_road else road_gap, solid_gap):
            return False
        self.placer.solids.append(box)
        oid = f"{kind}_{len(self.items):04d}"
        self.items.append(Obstacle(oid, kind, look, spec_round(x), spec_round(y), spec_round(yaw),
                                   {k: spec_round(v) for k, v in params.items()}, species,
                                   on_road))
        return True


def _place_street_furniture(topo, looks, road_looks, obs: _Obstacles) -> None:
    for eid in topo.edges:
        e, a, u, n = _edge_frame(topo, eid)
        look = looks[road_looks[eid]]
        heading = math.atan2(u[1], u[0])
        rng = np.random.default_rng(stable_seed("furniture", eid))
        hw = e.width / 2
        lamp_side = 1 if rng.random() < 0.5 else -1
        for t in np.arange(rng.uniform(6.0, 14.0), e.length - 4.0, 28.0):
            p = a + u * t + n * lamp_side * (hw + 0.6)
            obs.add("lamp", look.name, p[0], p[1], heading, {"r": 0.09, "h": 5.0}, (0.09, 0.09))
        for side in (1, -1):
            yaw = heading if side > 0 else heading + math.pi
            yaw = math.atan2(math.sin(yaw), math.cos(yaw))
            spacing = look.tree_spacing
            t = rng.uniform(2.0, spacing)
            while t < e.length - 2.0:
                _add_tree(obs, rng, look, a + u * t + n * side * (hw + rng.uniform(1.0, 1.6)))
                t += spacing * rng.uniform(0.85, 1.15)
            if e.length > 30.0:
                t = rng.uniform(0.25, 0.75) * e.length
                p = a + u * t + n * side * (hw + rng.uniform(1.7, 2.3))
                back = 0.85 if rng.random() < 0.6 else 0.0
                bench = {"length": 1.8, "depth": 0.6, "seat_h": 0.45, "back_h": back}
                if obs.add("bench", look.name, p[0], p[1], yaw, bench, (0.9, 0.3)):
                    q = p + u * 1.6
                    obs.add("trash_can", look.name, q[0], q[1], 0.0, {"r": 0.3, "h": 0.95},
                            (0.3, 0.3))
            if e.length > 40.0 and rng.random() < 0.6:
                length = rng.uniform(3.0, 5.0)
                p = a + u * rng.uniform(0.2, 0.8) * e.length + n * side * (hw + 1.5)
                obs.add("bike_rack", look.name, p[0], p[1], heading,
                        {"length": length, "depth": 0.6, "h": 0.8}, (length / 2, 0.3))
            if look.flank in ("paving", "mulch") and e.length > 30.0:
                p = a + u * rng.uniform(0.3, 0.7) * e.length + n * side * (hw + 2.6)
                obs.add("planter", look.name, p[0], p[1], heading,
                        {"length": 2.4, "depth": 1.0, "h": 0.5}, (1.2, 0.5))
        p = a + u * min(6.0, e.length / 2) + n * -lamp_side * (hw + 0.5)
        obs.add("sign", look.name, p[0], p[1], heading, {"r": 0.04, "h": 2.4, "plate_w": 0.6},
                (0.3, 0.05))


def _add_tree(obs: _Obstacles, rng: np.random.Generator, look: Look, p: np.ndarray,
              species: str = "", check: bool = True) -> bool:
    species = species or look.tree_kind
    tr, th, cr, ch = (rng.uniform(*rng_range) for rng_range in _TREES[species])
    params = {"trunk_r": tr, "trunk_h": th, "canopy_r": cr, "canopy_h": ch}
    # Canopies may overhang the road but not clip into walls: keep them off solids.
    return obs.add("tree", look.name, p[0], p[1], 0.0, params, (tr, tr), species,
                   solid_gap=0.9 * cr, check=check)


def _place_margin_obstacles(topo: TopologicalMap, obs: _Obstacles) -> None:
    """Per route, three obstacles whose inner edge is 1.0-1.6 m from the road centre."""
    for plan in ROUTE_PLANS:
        route = topo.routes[plan.name]
        rng = np.random.default_rng(stable_seed("margin", plan.name))
        for i, frac in enumerate((0.2, 0.5, 0.8)):
            s = frac * route.length + rng.uniform(-10.0, 10.0)
            while any(abs(s - x.s) < 15.0 for x in route.intersections):
                s += 7.0
            p, heading = route.point_at(s)
            side = 1 if i % 2 == 0 else -1
            n = np.array([-math.sin(heading), math.cos(heading)])
            kind = _MARGIN_KINDS[i % len(_MARGIN_KINDS)]
            inner = rng.uniform(1.0, 1.6)
            k, _ = route.segment_at(s)
            look = route.segments[k]
            if kind == "bike_rack":
                c = p + n * side * (inner + 0.3)
                obs.add(kind, look, c[0], c[1], heading, {"length": 3.0, "depth": 0.6, "h": 0.8},
                        (1.5, 0.3), on_road=True)
            elif kind == "sign":
                c = p + n * side * (inner + 0.04)
                obs.add(kind, look, c[0], c[1], heading, {"r": 0.04, "h": 2.4, "plate_w": 0.6},
                        (0.3, 0.05), on_road=True)
            else:
                c = p + n * side * (inner + 0.3)
                obs.add(kind, look, c[0], c[1], 0.0, {"r": 0.3, "h": 0.95}, (0.3, 0.3),
                        on_road=True)


def _plazas(topo, net) -> list[Plaza]:
    out = []
    for route_name, node, heading_deg in net.plaza_nodes:
        c = topo.xy(node)
        seg = next(s for s in topo.routes[route_name].segments
                   if node in topo.segments[s].nodes[1:-1])
        out.append(Plaza(f"plaza_{route_name}", seg, c[0], c[1],
                         spec_round(math.radians(heading_deg)), *PLAZA_HALF))
    return out


def _furnish_plaza(plaza: Plaza, look: Look, obs: _Obstacles) -> None:
    """The fountain beside the route line (§4.2), benches facing it, trees in planters."""
    u = np.array([math.cos(plaza.yaw), math.sin(plaza.yaw)])
    n = np.array([-u[1], u[0]])
    f = np.array([plaza.cx, plaza.cy]) + n * FOUNTAIN_OFFSET
    obs.add("fountain", look.name, f[0], f[1], 0.0,
            {"r": 3.5, "rim_h": 0.7, "column_r": 0.6, "column_h": 2.6}, (3.5, 3.5),
            road_gap=None)
    for ang in (-0.5 * math.pi, 0.0, 0.5 * math.pi, math.pi):
        d = u * math.cos(ang) + n * math.sin(ang)
        if np.dot(d, n) < -0.5:
            continue
        p = f + d * 6.0
        yaw = math.atan2(d[1], d[0]) - 0.5 * math.pi
        obs.add("bench", look.name, p[0], p[1], math.atan2(math.sin(yaw), math.cos(yaw)),
                {"length": 1.8, "depth": 0.6, "seat_h": 0.45, "back_h": 0.0}, (0.9, 0.3),
                road_gap=None)
    rng = np.random.default_rng(stable_seed("plaza", plaza.id))
    for sx in (-1, 1):
        for sy in (-1, 1):
            p = np.array([plaza.cx, plaza.cy]) + u * sx * (plaza.hx - 3.0) + n * sy * (
                plaza.hy - 3.0)
            if obs.placer.free((p[0], p[1], plaza.yaw, 1.1, 1.1), None, 0.3):
                _add_tree(obs, rng, look, p, "round", check=False)
                obs.add("planter", look.name, p[0], p[1], plaza.yaw,
                        {"length": 2.2, "depth": 2.2, "h": 0.5}, (1.1, 1.1), check=False)


def generate_campus(out: Path) -> Campus:
    """Build the campus and write all files under ``out``; returns the in-memory campus."""
    out = Path(out)
    (out / "meshes").mkdir(parents=True, exist_ok=True)
    # Drop this generator's outputs from an earlier run (a removed look would linger).
    for pattern in ("*.gltf", "*.bin", "textures/*.png"):
        for stale in (out / "meshes").glob(pattern):
            stale.unlink()
    net = build_road_network()
    topo = topological_map_from_dict(net.topo, "campus_layout")
    looks = _looks()
    plazas = _plazas(topo, net)
    plaza_boxes = np.array([[p.cx, p.cy, p.yaw, p.hx, p.hy] for p in plazas]).reshape(-1, 5)
    placer = _Placer(_road_boxes(topo), [])
    buildings = _place_buildings(topo, looks, net.edge_looks, placer, plaza_boxes)
    obs = _Obstacles(placer)
    for p in plazas:
        _furnish_plaza(p, looks[p.look], obs)
    _place_margin_obstacles(topo, obs)
    placer.roads = np.vstack([placer.roads, plaza_boxes])
    _place_street_furniture(topo, looks, net.edge_looks, obs)
    campus = Campus(out / "campus.yaml", topo, looks, dict(net.edge_looks), plazas, buildings,
                    obs.items, [])
    campus.meshes = write_campus_meshes(campus, out / "meshes")
    _dump(out / "topological_map.yaml", topo.to_dict())
    _dump(out / "campus.yaml", campus.to_dict())
    return campus


def _dump(path: Path, doc: dict) -> None:
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100)
    path.write_text(f"# Generated by beobot_drake.world.campus_generator; do not edit.\n{text}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="models/campus", help="output directory")
    args = ap.parse_args(argv)
    campus = generate_campus(Path(args.out))
    for name, r in campus.topo.routes.items():
        x, y, yaw = r.start_pose
        print(f"{name}: {r.length:.2f} m, start ({x:.2f}, {y:.2f}) heading "
              f"{math.degrees(yaw):.1f} deg")
    print(f"{len(campus.buildings)} buildings, {len(campus.obstacles)} obstacles, "
          f"{len(campus.meshes)} mesh files in {args.out}")


if __name__ == "__main__":
    main()
