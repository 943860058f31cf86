"""Merged glTF meshes drawn from the campus spec (DESIGN.md "Speed", "Building the scene").

Render cost in Drake's VTK grows with the number of drawn parts (about
0.1 ms each on Mesa; parts outside the view frustum are culled), so the campus
is one glTF file per route segment look plus one ground plane. Each file holds
at most four primitives: an atlas material (all facades of that segment, side
walls, roofs, trees, street furniture, edge lines and curbs), the segment's road
surface, its flanking ground and, for PROF's third segment, the plaza.

Roads: each edge's strip is trimmed where it meets other roads and a junction
patch fills the crossing, so no two road surfaces overlap; edge lines and
curbs stop at junctions and plazas. Ground cells (5 m) take the flank of
their nearest road. Everything is built from the ``Campus`` records, the same
ones that give the LRF and collision footprints.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from beobot_drake.world import textures as tx
from beobot_drake.world.campus_spec import Building, Campus, Look, Obstacle, Plaza
from beobot_drake.world.gltf_writer import Material, write_gltf
from beobot_drake.world.mesh_builder import MeshBuffer, UvRect, box_corners

# Heights above the ground cells (z = 0) keep depth-buffer precision at 100 m.
ROAD_Z = 0.03
LINE_Z = 0.045
BASE_Z = -0.1
CURB_H = 0.14
CURB_W = 0.15
LINE_W = 0.12
LINE_INSET = 0.3
GROUND_CELL = 5.0
GROUND_REACH = 55.0
# Two edges within this angle of a straight line continue one road: their
# strips butt at the node and need no trim (the corner formula's sin(angle)
# denominator would otherwise push the trim, and the junction patch, out by
# hundreds of kilometres when their widths differ).
STRAIGHT_THROUGH_SIN = math.sin(math.radians(5.0))
BASE_MARGIN = 1500.0
ATLAS_WIDTH = 2048
ATLAS_MAX_HEIGHT = 2048
FACADE_PX_PER_M = 20.0

_SWATCHES = {
    "bark": (95, 70, 50), "palm_bark": (140, 115, 85), "pole": (70, 72, 78),
    "lamp_head": (235, 235, 215), "wood": (150, 105, 60), "metal": (60, 60, 65),
    "rack": (175, 180, 185), "trash": (40, 85, 55), "curb": (200, 198, 190),
    "line_white": (245, 245, 245), "line_yellow": (240, 200, 40), "stone": (190, 185, 175),
    "water": (70, 130, 190), "roof": (95, 95, 100), "soil": (80, 55, 40),
    "sign_blue": (30, 70, 170), "sign_green": (20, 120, 60), "sign_red": (190, 30, 30),
}
_SWATCH_PX = 8


def _pack(images: dict[str, np.ndarray]) -> tuple[np.ndarray, dict[str, UvRect]] | None:
    """Shelf-pack named images into one atlas (None if it would not fit); UVs inset 0.5 px."""
    order = sorted(images, key=lambda k: (-images[k].shape[0], k))
    x = y = shelf = 0
    spots = {}
    for key in order:
        h, w = images[key].shape[:2]
        if w > ATLAS_WIDTH:
            return None
        if x + w > ATLAS_WIDTH:
            x, y, shelf = 0, y + shelf, 0
        spots[key] = (x, y)
        x += w
        shelf = max(shelf, h)
    height = int(math.ceil((y + shelf) / 64.0) * 64)
    if height > ATLAS_MAX_HEIGHT:
        return None
    img = np.zeros((height, ATLAS_WIDTH, 3), np.uint8)
    uvs = {}
    for key, (x0, y0) in spots.items():
        h, w = images[key].shape[:2]
        img[y0:y0 + h, x0:x0 + w] = images[key]
        uvs[key] = UvRect((x0 + 0.5) / ATLAS_WIDTH, (y0 + 0.5) / height,
                          (x0 + w - 0.5) / ATLAS_WIDTH, (y0 + h - 0.5) / height)
    return img, uvs


def _atlas_for(look: Look, buildings: list[Building]) -> tuple[np.ndarray, dict[str, UvRect]]:
    """Facades at the highest density (``FACADE_PX_PER_M`` or less) that fits one atlas."""
    k = FACADE_PX_PER_M
    while True:
        images = {f"facade:{b.id}": tx.facade(
            tx.stable_seed("facade", b.id), 2 * b.hx, b.height, k, look.wall_style,
            list(look.palette), look.accent, tx.building_name(tx.stable_seed("name", b.id)))
            for b in buildings}
        images["side"] = tx.side_wall(tx.stable_seed("side", look.name), look.wall_style,
                                      list(look.palette), 256, 256, 20.0)
        images["canopy"] = tx.canopy(tx.stable_seed("canopy", look.name), look.canopy_color)
        for name, color in _SWATCHES.items():
            images[f"sw:{name}"] = np.full((_SWATCH_PX, _SWATCH_PX, 3), color, np.uint8)
        packed = _pack(images)
        if packed is not None:
            atlas, uvs = packed
            # Flat colors sample the swatch centre only.
            for name in _SWATCHES:
                r = uvs[f"sw:{name}"]
                uvs[f"sw:{name}"] = UvRect.point((r.u0 + r.u1) / 2, (r.v0 + r.v1) / 2)
            return atlas, uvs
        k *= 0.85


def _rotate(yaw: float, lx: float, ly: float) -> tuple[float, float]:
    c, s = math.cos(yaw), math.sin(yaw)
    return c * lx - s * ly, s * lx + c * ly


def _add_obstacle(mb: MeshBuffer, ob: Obstacle, uv: dict[str, UvRect]) -> None:
    p, x, y, yaw = ob.params, ob.x, ob.y, ob.yaw
    sw = {k[3:]: v for k, v in uv.items() if k.startswith("sw:")}
    if ob.kind == "tree":
        tr, th, cr, ch = p["trunk_r"], p["trunk_h"], p["canopy_r"], p["canopy_h"]
        if ob.species == "palm":
            mb.add_cylinder(x, y, tr, 0.0, th + 0.2, sw["palm_bark"], 6, r_top=0.7 * tr)
            mb.add_ellipsoid(x, y, th + ch / 2, cr, cr, ch / 2, uv["canopy"], 3, 8)
        elif ob.species == "conifer":
            mb.add_cylinder(x, y, tr, 0.0, th + 0.5, sw["bark"], 6)
            mb.add_cylinder(x, y, cr, th, th + 0.65 * ch, uv["canopy"], 7, r_top=0.0, cap=False)
            mb.add_cylinder(x, y, 0.7 * cr, th + 0.35 * ch, th + ch, uv["canopy"], 7, r_top=0.0,
                            cap=False)
        else:
            mb.add_cylinder(x, y, tr, 0.0, th + 0.4, sw["bark"], 6)
            mb.add_ellipsoid(x, y, th + ch / 2, cr, cr, ch / 2, uv["canopy"], 4, 7)
    elif ob.kind == "lamp":
        mb.add_cylinder(x, y, p["r"], 0.0, p["h"], sw["pole"], 6, r_top=0.6 * p["r"])
        mb.add_box(x, y, yaw, 0.3, 0.12, p["h"] - 0.15, p["h"] + 0.05, sw["lamp_head"])
    elif ob.kind == "bollard":
        mb.add_cylinder(x, y, p["r"], 0.0, p["h"], sw["pole"], 6)
    elif ob.kind == "sign":
        mb.add_cylinder(x, y, p["r"], 0.0, p["h"], sw["pole"], 4)
        color = ("sign_blue", "sign_green", "sign_red")[tx.stable_seed(ob.id) % 3]
        mb.add_box(x, y, yaw, p["plate_w"] / 2, 0.02, p["h"] - 0.6, p["h"], sw[color])
    elif ob.kind == "trash_can":
        mb.add_cylinder(x, y, p["r"], 0.0, p["h"], sw["trash"], 8)
    elif ob.kind == "bench":
        length, depth, seat, back = p["length"], p["depth"], p["seat_h"], p["back_h"]
        mb.add_box(x, y, yaw, length / 2, depth / 2, seat - 0.06, seat, sw["wood"])
        for sx in (-1, 1):
            dx, dy = _rotate(yaw, sx * (length / 2 - 0.15), 0.0)
            mb.add_box(x + dx, y + dy, yaw, 0.04, depth / 2 - 0.03, 0.0, seat - 0.06, sw["metal"])
        if back > seat:
            dx, dy = _rotate(yaw, 0.0, depth / 2 - 0.04)
            mb.add_box(x + dx, y + dy, yaw, length / 2, 0.03, seat + 0.05, back, sw["wood"])
    elif ob.kind == "bike_rack":
        length, depth, h = p["length"], p["depth"], p["h"]
        for lx in np.arange(-length / 2 + 0.2, length / 2 - 0.1, 0.8):
            for ly in (-depth / 2 + 0.03, depth / 2 - 0.03):
                dx, dy = _rotate(yaw, lx, ly)
                mb.add_box(x + dx, y + dy, yaw, 0.025, 0.025, 0.0, h, sw["rack"])
            dx, dy = _rotate(yaw, lx, 0.0)
            mb.add_box(x + dx, y + dy, yaw, 0.025, depth / 2, h - 0.05, h, sw["rack"])
    elif ob.kind == "planter":
        mb.add_box(x, y, yaw, p["length"] / 2, p["depth"] / 2, 0.0, p["h"], sw["stone"],
                   top_uv=sw["soil"])
    elif ob.kind == "fountain":
        mb.add_cylinder(x, y, p["r"], 0.0, p["rim_h"], sw["stone"], 16, cap=False)
        mb.add_cylinder(x, y, p["r"] - 0.25, 0.0, p["rim_h"] - 0.1, sw["water"], 16)
        mb.add_cylinder(x, y, p["column_r"], 0.0, p["column_h"], sw["stone"], 8)
        mb.add_ellipsoid(x, y, 0.75 * p["column_h"], 1.3, 1.3, 0.25, sw["stone"], 3, 10)
    else:
        raise ValueError(f"obstacle {ob.id}: no mesh for kind {ob.kind!r}")


def _in_rect(p: np.ndarray, pl: Plaza, grow: float = 0.0) -> bool:
    d = p - np.array([pl.cx, pl.cy])
    c, s = math.cos(pl.yaw), math.sin(pl.yaw)
    return abs(c * d[0] + s * d[1]) <= pl.hx + grow and abs(-s * d[0] + c * d[1]) <= pl.hy + grow


def _exit_distance(p: np.ndarray, d: np.ndarray, pl: Plaza) -> float:
    """Distance along unit ``d`` from ``p`` (inside the plaza) to its boundary."""
    c, s = math.cos(pl.yaw), math.sin(pl.yaw)
    rel = p - np.array([pl.cx, pl.cy])
    best = math.inf
    for axis, half in ((np.array([c, s]), pl.hx), (np.array([-s, c]), pl.hy)):
        dv, pv = float(d @ axis), float(rel @ axis)
        if abs(dv) > 1e-9:
            best = min(best, ((half if dv > 0 else -half) - pv) / dv)
    return max(best, 0.0)


def _trims(campus: Campus) -> dict[tuple[str, str], float]:
    """How far each edge's strip stops short of each end node (junctions, bends, plazas)."""
    topo = campus.topo
    trims = {}
    for nid in topo.nodes:
        inc = topo.incident[nid]
        c = topo.xy(nid)
        dirs, halves = [], []
        for eid in inc:
            e = topo.edges[eid]
            other = topo.xy(e.b if e.a == nid else e.a)
            dirs.append((other - c) / e.length)
            halves.append(e.width / 2)
        plaza = next((p for p in campus.plazas if _in_rect(c, p)), None)
        for i, eid in enumerate(inc):
            if plaza is not None:
                n = np.array([-dirs[i][1], dirs[i][0]])
                trims[(eid, nid)] = max(_exit_distance(c + n * s * halves[i], dirs[i], plaza)
                                        for s in (1, -1))
                continue
            t = 0.0
            for j in range(len(inc)):
                if j == i:
                    continue
                cosa = float(np.clip(dirs[i] @ dirs[j], -1.0, 1.0))
                sina = math.sqrt(max(0.0, 1.0 - cosa * cosa))
                if sina < STRAIGHT_THROUGH_SIN:
                    continue
                t = max(t, (halves[j] + halves[i] * cosa) / sina)
            trims[(eid, nid)] = t
    return trims


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise) by the monotone chain."""
    pts = sorted(map(tuple, np.round(points, 6)))

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (p[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (p[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _strip(mb: MeshBuffer, a: np.ndarray, u: np.ndarray, t0: float, t1: float, lat0: float,
           lat1: float, z: float, uv_scale: float | None, uv: UvRect | None = None) -> None:
    """A flat quad along a road between arc lengths t0-t1 and lateral offsets lat0-lat1."""
    n = np.array([-u[1], u[0]])
    corners = [a + u * t0 + n * lat0, a + u * t1 + n * lat0, a + u * t1 + n * lat1,
               a + u * t0 + n * lat1]
    pos = np.array([[c[0], c[1], z] for c in corners])
    if uv_scale is not None:
        uvs = np.array([[t0, -lat0], [t1, -lat0], [t1, -lat1], [t0, -lat1]]) / uv_scale
    else:
        uvs = np.tile([uv.u0, uv.v0], (4, 1))
    mb.add(pos, np.tile([0.0, 0.0, 1.0], (4, 1)), uvs, [[0, 1, 2], [0, 2, 3]])


def _add_roads(campus: Campus, name: str, look: Look, road: MeshBuffer, atlas: MeshBuffer,
               uv: dict[str, UvRect], trims: dict) -> None:
    topo = campus.topo
    tile = tx.ROAD_TILE_M[look.road_surface]
    for eid, lk in campus.road_looks.items():
        if lk != name:
            continue
        e = topo.edges[eid]
        a, b = topo.xy(e.a), topo.xy(e.b)
        u = (b - a) / e.length
        t0, t1 = trims[(eid, e.a)], e.length - trims[(eid, e.b)]
        hw = e.width / 2
        if t1 - t0 < 0.05:
            continue
        _strip(road, a, u, t0, t1, -hw, hw, ROAD_Z, tile)
        for side in (1, -1):
            if look.edge_style in ("white_line", "yellow_line", "curb_line"):
                color = "line_yellow" if look.edge_style == "yellow_line" else "line_white"
                c = side * (hw - LINE_INSET)
                _strip(atlas, a, u, t0, t1, c - LINE_W / 2, c + LINE_W / 2, LINE_Z, None,
                       uv[f"sw:{color}"])
            if look.edge_style in ("curb", "curb_line"):
                n = np.array([-u[1], u[0]])
                lo, hi = (hw, hw + CURB_W) if side > 0 else (-hw - CURB_W, -hw)
                poly = np.array([a + u * t0 + n * lo, a + u * t1 + n * lo, a + u * t1 + n * hi,
                                 a + u * t0 + n * hi])
                atlas.add_prism(poly, 0.0, CURB_H, uv["sw:curb"], uv["sw:curb"])
    for nid in topo.nodes:
        inc = topo.incident[nid]
        if len(inc) < 2 or campus.road_looks[inc[0]] != name:
            continue
        c = topo.xy(nid)
        if any(_in_rect(c, p) for p in campus.plazas):
            continue
        corners = []
        for eid in inc:
            e = topo.edges[eid]
            d = (topo.xy(e.b if e.a == nid else e.a) - c) / e.length
            n = np.array([-d[1], d[0]])
            t = trims[(eid, nid)]
            corners += [c + d * t + n * e.width / 2, c + d * t - n * e.width / 2]
        if max(trims[(eid, nid)] for eid in inc) > 1e-3:
            road.add_polygon(_hull(np.array(corners)), ROAD_Z, tile)


def _ground_cells(campus: Campus) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cell indices (ix, iy), grid origin, and the look index of every cell near a road."""
    topo = campus.topo
    a = np.array([topo.xy(e.a) for e in topo.edges.values()])
    b = np.array([topo.xy(e.b) for e in topo.edges.values()])
    lo = np.minimum(a, b).min(axis=0) - GROUND_REACH
    hi = np.maximum(a, b).max(axis=0) + GROUND_REACH
    origin = np.floor(lo / GROUND_CELL) * GROUND_CELL
    nx, ny = (np.ceil((hi - origin) / GROUND_CELL)).astype(int)
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    cells = np.column_stack([ix.ravel(), iy.ravel()])
    centers = origin + (cells + 0.5) * GROUND_CELL
    d = b - a
    t = np.clip(((centers[:, None, :] - a[None]) * d[None]).sum(-1) / (d * d).sum(-1)[None], 0, 1)
    dist = np.linalg.norm(centers[:, None, :] - (a[None] + t[..., None] * d[None]), axis=-1)
    nearest = dist.argmin(axis=1)
    near = dist[np.arange(len(cells)), nearest] < GROUND_REACH
    names = list(campus.looks)
    look_of_edge = np.array([names.index(campus.road_looks[e]) for e in topo.edges])
    return cells[near], origin, look_of_edge[nearest[near]]


def _add_ground(mb: MeshBuffer, cells: np.ndarray, origin: np.ndarray, tile: float) -> None:
    corners = np.concatenate([cells, cells + [1, 0], cells + [1, 1], cells + [0, 1]])
    keys, inverse = np.unique(corners[:, 0] * 1_000_003 + corners[:, 1], return_inverse=True)
    first = np.zeros(len(keys), int)
    first[inverse] = np.arange(len(corners))
    grid = corners[first]
    xy = origin + grid * GROUND_CELL
    quads = inverse.reshape(4, -1).T
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    mb.add(np.column_stack([xy, np.zeros(len(xy))]), np.tile([0.0, 0.0, 1.0], (len(xy), 1)),
           np.column_stack([xy[:, 0] / tile, -xy[:, 1] / tile]), tris)


def write_campus_meshes(campus: Campus, out_dir: Path) -> list[Path]:
    """Write textures and one glTF per look plus ``ground.gltf``; returns the mesh paths in
    draw (registration) order, the base plane last."""
    out_dir = Path(out_dir)
    tex_dir = out_dir / "textures"
    tex_dir.mkdir(parents=True, exist_ok=True)
    trims = _trims(campus)
    cells, origin, cell_look = _ground_cells(campus)
    written: set[str] = set()

    def texture(name: str, make) -> str:
        if name not in written:
            tx.write_png(tex_dir / f"{name}.png", make())
            written.add(name)
        return f"textures/{name}.png"

    base_tile = tx.GROUND_TILE_M["grass"]
    lo = origin - BASE_MARGIN
    hi = origin + cells.max(axis=0) * GROUND_CELL + BASE_MARGIN
    base = MeshBuffer()
    base.add_polygon(np.array([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]]), BASE_Z, base_tile)
    base_path = out_dir / "ground.gltf"
    write_gltf(base_path, [base.to_primitive(Material(
        "ground_base", texture("ground_grass", lambda: tx.ground_surface("grass")), True))])
    paths = []
    for li, (name, look) in enumerate(campus.looks.items()):
        buildings = [b for b in campus.buildings if b.look == name]
        atlas_img, uv = _atlas_for(look, buildings)
        atlas, road, ground, plaza = MeshBuffer(), MeshBuffer(), MeshBuffer(), MeshBuffer()
        # Draw order is near to far as seen from the road (trees and furniture, then curbs
        # and lines, then facades): the depth test then rejects hidden fragments before
        # they are shaded instead of shading them twice.
        for ob in campus.obstacles:
            if ob.look == name:
                _add_obstacle(atlas, ob, uv)
        _add_roads(campus, name, look, road, atlas, uv, trims)
        for b in buildings:
            atlas.add_prism(box_corners(b.cx, b.cy, b.yaw, b.hx, b.hy), 0.0, b.height, uv["side"],
                            uv["sw:roof"], [uv[f"facade:{b.id}"], uv["side"], uv["side"],
                                            uv["side"]])
        _add_ground(ground, cells[cell_look == li], origin, tx.GROUND_TILE_M[look.flank])
        for p in campus.plazas:
            if p.look == name:
                plaza.add_polygon(box_corners(p.cx, p.cy, p.yaw, p.hx, p.hy), ROAD_Z,
                                  tx.GROUND_TILE_M["plaza"])
        tx.write_png(tex_dir / f"{name}_atlas.png", atlas_img)
        prims = [
            atlas.to_primitive(Material(f"{name}_atlas", f"textures/{name}_atlas.png", False)),
            road.to_primitive(Material(f"road_{look.road_surface}", texture(
                f"road_{look.road_surface}", lambda s=look.road_surface: tx.road_surface(s)))),
            ground.to_primitive(Material(f"ground_{look.flank}", texture(
                f"ground_{look.flank}", lambda f=look.flank: tx.ground_surface(f)))),
            plaza.to_primitive(Material("plaza", texture(
                "ground_plaza", lambda: tx.ground_surface("plaza")))),
        ]
        path = out_dir / f"{name}.gltf"
        write_gltf(path, prims)
        paths.append(path)
    # The base plane lies under every area's ground cells: registered last, it is drawn
    # last, so the depth test discards its hidden part unshaded (about 2 ms of CPU per
    # 320x240 frame on Mesa when it was drawn first).
    return [*paths, base_path]
