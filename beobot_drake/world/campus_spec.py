"""The campus spec (DESIGN.md "World"): the one geometry source for renderer, LRF and ground truth.

``campus.yaml`` names the topological map (roads, segments, routes: §3.1), the
per-segment looks, plazas, buildings and static obstacles, and the merged glTF
meshes drawn from them. The meshes, the LRF/collision footprints and the
ground-truth road centres all derive from these records.

Footprint heights (the LRF scans a plane 0.60 m up, §4): walls, tree trunks,
lamp and sign poles, trash cans (0.95 m), bike racks (0.8 m), bench backrests
(0.85 m) and the fountain rim (0.7 m) cut that plane; bench seats (0.45 m),
planters (0.5 m) and bollards (short thin posts) do not, as §4.2 reports for
the seat of a bench (issue 17: the low laser at 0.25 m sees them). Collision
geometry uses the same boxes and cylinders.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from beobot_drake.world.topological_map import TopologicalMap
from beobot_drake.world.topological_map_file import TopologicalMapError, load_topological_map
from beobot_drake.world.yaml_fields import FieldReader, WorldFileError

CAMPUS_FORMAT = "beobot_campus/1"
WALL_STYLES = ("plaster", "brick", "panels", "glass")
TREE_KINDS = ("round", "conifer", "palm", "columnar")
EDGE_STYLES = ("white_line", "yellow_line", "curb", "curb_line")
ROAD_SURFACES = ("asphalt_dark", "asphalt_light", "concrete", "brick", "pavers")
FLANKS = ("grass", "grass_dry", "paving", "mulch")
# Obstacle kind -> its size parameters (metres). ``tree`` also has ``species``.
OBSTACLE_PARAMS: dict[str, tuple[str, ...]] = {
    "tree": ("trunk_r", "trunk_h", "canopy_r", "canopy_h"),
    "lamp": ("r", "h"),
    "bollard": ("r", "h"),
    "sign": ("r", "h", "plate_w"),
    "trash_can": ("r", "h"),
    "bench": ("length", "depth", "seat_h", "back_h"),
    "bike_rack": ("length", "depth", "h"),
    "planter": ("length", "depth", "h"),
    "fountain": ("r", "rim_h", "column_r", "column_h"),
}

Color = tuple[int, int, int]


class CampusError(WorldFileError):
    """The campus spec (or the topological map it names) is malformed."""


@dataclass(frozen=True)
class Look:
    """How one route segment looks (DESIGN.md "World"): the gist classifier depends on it."""

    name: str
    wall_style: str
    palette: tuple[Color, ...]
    accent: Color
    height: tuple[float, float]
    setback: tuple[float, float]
    tree_kind: str
    tree_spacing: float
    canopy_color: Color
    road_surface: str
    flank: str
    edge_style: str


@dataclass(frozen=True)
class BoxFootprint:
    """An oriented box: centre, yaw, half sizes, vertical extent."""

    owner: str
    cx: float
    cy: float
    yaw: float
    hx: float
    hy: float
    z_min: float
    z_max: float


@dataclass(frozen=True)
class CircleFootprint:
    """A vertical cylinder: centre, radius, vertical extent."""

    owner: str
    cx: float
    cy: float
    r: float
    z_min: float
    z_max: float


@dataclass(frozen=True)
class Building:
    """A box building; its street facade is the local -y face (yaw = street direction)."""

    id: str
    look: str
    cx: float
    cy: float
    yaw: float
    hx: float
    hy: float
    height: float

    def footprint(self) -> BoxFootprint:
        return BoxFootprint(self.id, self.cx, self.cy, self.yaw, self.hx, self.hy, 0.0,
                            self.height)


@dataclass(frozen=True)
class Obstacle:
    """A static obstacle with sizes ``OBSTACLE_PARAMS[kind]``; ``on_road``: inside a road edge."""

    id: str
    kind: str
    look: str
    x: float
    y: float
    yaw: float
    params: dict[str, float] = field(hash=False)
    species: str = ""
    on_road: bool = False

    def footprints(self) -> list[BoxFootprint | CircleFootprint]:
        p = self.params
        if self.kind == "tree":
            return [CircleFootprint(self.id, self.x, self.y, p["trunk_r"], 0.0, p["trunk_h"])]
        if self.kind in ("lamp", "bollard", "sign", "trash_can"):
            return [CircleFootprint(self.id, self.x, self.y, p["r"], 0.0, p["h"])]
        if self.kind == "fountain":
            return [CircleFootprint(self.id, self.x, self.y, p["r"], 0.0, p["rim_h"]),
                    CircleFootprint(self.id, self.x, self.y, p["column_r"], 0.0, p["column_h"])]
        if self.kind == "bench":
            out = [BoxFootprint(self.id, self.x, self.y, self.yaw, p["length"] / 2,
                                p["depth"] / 2, 0.0, p["seat_h"])]
            if p["back_h"] > p["seat_h"]:
                # The backrest stands along the rear (local +y) edge.
                off = p["depth"] / 2 - 0.04
                out.append(BoxFootprint(self.id, self.x - off * math.sin(self.yaw),
                                        self.y + off * math.cos(self.yaw), self.yaw,
                                        p["length"] / 2, 0.04, 0.0, p["back_h"]))
            return out
        return [BoxFootprint(self.id, self.x, self.y, self.yaw, p["length"] / 2, p["depth"] / 2,
                             0.0, p["h"])]


@dataclass(frozen=True)
class Plaza:
    """An open paved area (§4.2's fountain area): an oriented rectangle where roads dissolve."""

    id: str
    look: str
    cx: float
    cy: float
    yaw: float
    hx: float
    hy: float


@dataclass
class Campus:
    """The loaded campus: topological map plus everything standing on it."""

    source: Path
    topo: TopologicalMap
    looks: dict[str, Look]
    road_looks: dict[str, str]
    plazas: list[Plaza]
    buildings: list[Building]
    obstacles: list[Obstacle]
    meshes: list[Path]

    def footprints(self) -> tuple[list[BoxFootprint], list[CircleFootprint]]:
        """Every static footprint: buildings, then obstacles in file order."""
        boxes: list[BoxFootprint] = [b.footprint() for b in self.buildings]
        circles: list[CircleFootprint] = []
        for ob in self.obstacles:
            for fp in ob.footprints():
                (boxes if isinstance(fp, BoxFootprint) else circles).append(fp)
        return boxes, circles

    def footprint_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Boxes (N, 7) [cx, cy, yaw, hx, hy, z_min, z_max], circles (M, 5) [cx, cy, r, z_min,
        z_max]."""
        boxes, circles = self.footprints()
        b = np.array([[f.cx, f.cy, f.yaw, f.hx, f.hy, f.z_min, f.z_max] for f in boxes])
        c = np.array([[f.cx, f.cy, f.r, f.z_min, f.z_max] for f in circles])
        return b.reshape(-1, 7), c.reshape(-1, 5)

    def building_boxes(self) -> np.ndarray:
        """The buildings' outlines, boxes (N, 5) [cx, cy, yaw, hx, hy]: the map the
        brain's map-lateral matcher reads (``navigation/map_lateral.py``)."""
        fps = [b.footprint() for b in self.buildings]
        return np.array([[f.cx, f.cy, f.yaw, f.hx, f.hy] for f in fps]).reshape(-1, 5)

    def to_dict(self) -> dict:
        """The YAML document for this campus (``load_campus`` reads it back)."""
        def color(c: Color) -> list[int]:
            return [int(v) for v in c]

        return {
            "format": CAMPUS_FORMAT,
            "topological_map": "topological_map.yaml",
            "meshes": [str(m.relative_to(self.source.parent)) for m in self.meshes],
            "looks": [{"name": k.name, "wall_style": k.wall_style,
                       "palette": [color(c) for c in k.palette], "accent": color(k.accent),
                       "height": list(k.height), "setback": list(k.setback),
                       "tree_kind": k.tree_kind, "tree_spacing": k.tree_spacing,
                       "canopy_color": color(k.canopy_color), "road_surface": k.road_surface,
                       "flank": k.flank, "edge_style": k.edge_style}
                      for k in self.looks.values()],
            "roads": [{"edge": e, "look": k} for e, k in self.road_looks.items()],
            "plazas": [{"id": p.id, "look": p.look, **_rounded(p, "cx", "cy", "yaw", "hx", "hy")}
                       for p in self.plazas],
            "buildings": [{"id": b.id, "look": b.look,
                           **_rounded(b, "cx", "cy", "yaw", "hx", "hy", "height")}
                          for b in self.buildings],
            "obstacles": [_obstacle_dict(o) for o in self.obstacles],
        }


def spec_round(v: float) -> float:
    """Values as written to ``campus.yaml`` (0.1 mm); the generator builds meshes from these."""
    return round(float(v), 4) + 0.0


def _rounded(obj: object, *names: str) -> dict[str, float]:
    return {n: spec_round(getattr(obj, n)) for n in names}


def _obstacle_dict(o: Obstacle) -> dict:
    d: dict = {"id": o.id, "kind": o.kind, "look": o.look, **_rounded(o, "x", "y", "yaw")}
    if o.species:
        d["species"] = o.species
    if o.on_road:
        d["on_road"] = True
    d.update({k: spec_round(o.params[k]) for k in OBSTACLE_PARAMS[o.kind]})
    return d


class _CampusReader(FieldReader):
    def color(self, v: object, path: str) -> Color:
        c = self.number_list(v, path, 3, 0, 255)
        return int(c[0]), int(c[1]), int(c[2])

    def known_keys(self, d: dict, allowed: set[str], path: str) -> None:
        for k in d:
            if k not in allowed:
                raise self.fail(f"{path}.{k}", d[k],
                                f"unknown field; valid: {', '.join(sorted(allowed))}")

    def look_ref(self, d: dict, path: str, looks: dict[str, Look]) -> str:
        name = self.string(d, "look", path)
        if name not in looks:
            raise self.fail(f"{path}.look", name, "unknown look")
        return name


def _read_look(rd: _CampusReader, d: dict, p: str) -> Look:
    rd.known_keys(d, {f for f in Look.__dataclass_fields__}, p)
    colors = [rd.color(c, f"{p}.palette[{i}]") for i, c in enumerate(rd.items(d, "palette", p))]
    height = rd.numbers(d, "height", p, 2, 2.0, 200.0)
    setback = rd.numbers(d, "setback", p, 2, 0.0, 50.0)
    for key, (lo, hi) in (("height", height), ("setback", setback)):
        if lo > hi:
            raise rd.fail(f"{p}.{key}", [lo, hi], "lower bound above upper bound")
    return Look(rd.string(d, "name", p), rd.string(d, "wall_style", p, WALL_STYLES),
                tuple(colors), rd.color(rd.field(d, "accent", p), f"{p}.accent"),
                (height[0], height[1]),
                (setback[0], setback[1]), rd.string(d, "tree_kind", p, TREE_KINDS),
                rd.number(d, "tree_spacing", p, 1.0, 500.0),
                rd.color(rd.field(d, "canopy_color", p), f"{p}.canopy_color"),
                rd.string(d, "road_surface", p, ROAD_SURFACES), rd.string(d, "flank", p, FLANKS),
                rd.string(d, "edge_style", p, EDGE_STYLES))


def _read_obstacle(rd: _CampusReader, d: dict, p: str, looks: dict[str, Look],
                   seen: set[str]) -> Obstacle:
    oid = rd.unique_id(d, "id", p, seen)
    kind = rd.string(d, "kind", p, tuple(OBSTACLE_PARAMS))
    names = OBSTACLE_PARAMS[kind]
    allowed = {"id", "kind", "look", "x", "y", "yaw", "on_road", *names}
    if kind == "tree":
        allowed.add("species")
    rd.known_keys(d, allowed, p)
    on_road = d.get("on_road", False)
    if not isinstance(on_road, bool):
        raise rd.fail(f"{p}.on_road", on_road, "expected true or false")
    params = {n: rd.number(d, n, p, 0.0, 100.0) for n in names}
    return Obstacle(oid, kind, rd.look_ref(d, p, looks), rd.number(d, "x", p),
                    rd.number(d, "y", p), rd.number(d, "yaw", p, -10.0, 10.0), params,
                    rd.string(d, "species", p, TREE_KINDS) if kind == "tree" else "", on_road)


def load_campus(path: str | Path) -> Campus:
    """Load and validate ``campus.yaml`` and the topological map it names.

    Raises ``CampusError`` naming the file, the field path and the value.
    """
    path = Path(path)
    rd = _CampusReader(str(path), CampusError)
    data = rd.load(path)
    rd.known_keys(data, {"format", "topological_map", "meshes", "looks", "roads", "plazas",
                         "buildings", "obstacles"}, "<top>")
    fmt = rd.string(data, "format", "<top>")
    if fmt != CAMPUS_FORMAT:
        raise rd.fail("format", fmt, f"expected {CAMPUS_FORMAT}")
    topo_path = path.parent / rd.string(data, "topological_map", "<top>")
    try:
        topo = load_topological_map(topo_path)
    except TopologicalMapError as err:
        raise CampusError(f"{path}: topological_map: {err}") from err
    meshes = []
    for i, m in enumerate(rd.items(data, "meshes", "<top>")):
        mp = path.parent / str(m)
        if not isinstance(m, str) or not mp.is_file():
            raise rd.fail(f"meshes[{i}]", m, "mesh file not found")
        meshes.append(mp)
    looks: dict[str, Look] = {}
    for i, item in enumerate(rd.items(data, "looks", "<top>")):
        look = _read_look(rd, rd.mapping(item, f"looks[{i}]"), f"looks[{i}]")
        if look.name in looks:
            raise rd.fail(f"looks[{i}].name", look.name, "duplicate look")
        looks[look.name] = look
    road_looks: dict[str, str] = {}
    for i, item in enumerate(rd.items(data, "roads", "<top>")):
        p = f"roads[{i}]"
        d = rd.mapping(item, p)
        edge = rd.string(d, "edge", p)
        if edge not in topo.edges:
            raise rd.fail(f"{p}.edge", edge, f"unknown edge in {topo_path.name}")
        road_looks[edge] = rd.look_ref(d, p, looks)
    missing = [e for e in topo.edges if e not in road_looks]
    if missing:
        raise rd.fail("roads", missing[:5], "edges without a look")
    plazas, buildings, obstacles = [], [], []
    seen: set[str] = set()
    for i, item in enumerate(rd.items(data, "plazas", "<top>", allow_empty=True)):
        p = f"plazas[{i}]"
        d = rd.mapping(item, p)
        rd.known_keys(d, {"id", "look", "cx", "cy", "yaw", "hx", "hy"}, p)
        plazas.append(Plaza(rd.unique_id(d, "id", p, seen), rd.look_ref(d, p, looks),
                            rd.number(d, "cx", p), rd.number(d, "cy", p),
                            rd.number(d, "yaw", p, -10.0, 10.0), rd.number(d, "hx", p, 0.5),
                            rd.number(d, "hy", p, 0.5)))
    for i, item in enumerate(rd.items(data, "buildings", "<top>", allow_empty=True)):
        p = f"buildings[{i}]"
        d = rd.mapping(item, p)
        rd.known_keys(d, {"id", "look", "cx", "cy", "yaw", "hx", "hy", "height"}, p)
        buildings.append(Building(rd.unique_id(d, "id", p, seen), rd.look_ref(d, p, looks),
                                  rd.number(d, "cx", p), rd.number(d, "cy", p),
                                  rd.number(d, "yaw", p, -10.0, 10.0),
                                  rd.number(d, "hx", p, 0.5, 500.0),
                                  rd.number(d, "hy", p, 0.5, 500.0),
                                  rd.number(d, "height", p, 1.0, 300.0)))
    for i, item in enumerate(rd.items(data, "obstacles", "<top>", allow_empty=True)):
        p = f"obstacles[{i}]"
        obstacles.append(_read_obstacle(rd, rd.mapping(item, p), p, looks, seen))
    return Campus(path, topo, looks, road_looks, plazas, buildings, obstacles, meshes)
