"""Campus world: spec loading and errors, footprints and their index, looks, meshes, rendering."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from beobot_drake.world import textures as tx
from beobot_drake.world.campus_generator import generate_campus
from beobot_drake.world.campus_spec import (
    FLANKS,
    ROAD_SURFACES,
    CampusError,
    CircleFootprint,
    load_campus,
)
from beobot_drake.world.footprint_index import FootprintIndex
from beobot_drake.world.gltf_writer import Material, Primitive, write_gltf
from beobot_drake.world.lighting import PRESETS, lighting_for, lighting_preset

ROOT = Path(__file__).resolve().parents[1]
CAMPUS_DIR = ROOT / "models" / "campus"
LRF_Z = 0.60


@pytest.fixture(scope="module")
def campus(world):
    return world.campus


@pytest.fixture(scope="module")
def index(campus):
    return FootprintIndex.from_campus(campus)


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p (N, 2) to segment a-b."""
    d = b - a
    t = np.clip(((p - a) @ d) / (d @ d), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * d), axis=1)


def _road_clearance(campus, xy: np.ndarray) -> np.ndarray:
    """Signed distance of points to the nearest road edge (negative on a road)."""
    topo = campus.topo
    out = np.full(len(xy), np.inf)
    for e in topo.edges.values():
        out = np.minimum(out, _segment_distance(xy, topo.xy(e.a), topo.xy(e.b)) - e.width / 2)
    return out


# --- spec and its errors -------------------------------------------------------------------

def test_campus_loads_with_meshes_and_looks(campus):
    assert set(campus.topo.routes) == {"LIBR", "PROF", "ATHL"}
    assert all(m.is_file() for m in campus.meshes)
    for route in campus.topo.routes.values():
        for sid in route.segments:
            assert sid in campus.looks
    assert len(campus.buildings) > 80 and len(campus.obstacles) > 300
    kinds = {o.kind for o in campus.obstacles}
    assert {"tree", "lamp", "bench", "bike_rack", "trash_can", "sign", "fountain"} <= kinds


def test_models_campus_stays_small():
    total = sum(p.stat().st_size for p in CAMPUS_DIR.rglob("*") if p.is_file())
    assert total < 15e6, total


def test_each_segment_has_its_own_look(campus):
    looks = [campus.looks[s] for r in campus.topo.routes.values() for s in r.segments]
    keys = {(k.wall_style, k.palette[0], k.road_surface, k.tree_kind) for k in looks}
    assert len(keys) == 12
    for route in campus.topo.routes.values():
        segs = [campus.looks[s] for s in route.segments]
        for a, b in zip(segs[:-1], segs[1:], strict=True):
            assert (a.road_surface, a.wall_style) != (b.road_surface, b.wall_style)
        for sid in route.segments:
            for eid in campus.topo.segments[sid].edges:
                assert campus.road_looks[eid] == sid
    assert set(tx.ROAD_TILE_M) == set(ROAD_SURFACES)
    assert set(FLANKS) <= set(tx.GROUND_TILE_M)


def test_buildings_line_the_roads_2_to_6_m_back(campus):
    setbacks = []
    for b in campus.buildings:
        # Front face midpoint: the local -y face.
        f = np.array([b.cx + b.hy * math.sin(b.yaw), b.cy - b.hy * math.cos(b.yaw)])
        setbacks.append(_road_clearance(campus, f[None])[0])
    setbacks = np.array(setbacks)
    assert np.all(setbacks >= 2.0 - 1e-3), setbacks.min()
    assert np.mean(setbacks <= 6.0 + 1e-3) > 0.95, np.sort(setbacks)[-10:]
    # No wall comes within 2 m of any road: sample each building's outline.
    for b in campus.buildings:
        c, s = math.cos(b.yaw), math.sin(b.yaw)
        t = np.linspace(-1, 1, 9)
        local = np.concatenate([np.column_stack([t * b.hx, np.full(9, -b.hy)]),
                                np.column_stack([t * b.hx, np.full(9, b.hy)]),
                                np.column_stack([np.full(9, -b.hx), t * b.hy]),
                                np.column_stack([np.full(9, b.hx), t * b.hy])])
        world = local @ np.array([[c, s], [-s, c]]) + [b.cx, b.cy]
        assert _road_clearance(campus, world).min() > 1.9, b.id


def test_static_obstacles_mostly_off_the_road(campus):
    for o in campus.obstacles:
        xy = np.array([[f.cx, f.cy] for f in o.footprints()])
        clear = _road_clearance(campus, xy).min()
        if o.on_road:
            route = next(r for r in campus.topo.routes.values() if o.look in r.segments)
            _, lat, _, _ = route.project(np.array([o.x, o.y]))
            inner = abs(lat) - max(f.r if isinstance(f, CircleFootprint) else f.hy
                                   for f in o.footprints())
            assert 0.9 <= inner <= 1.7, (o.id, lat)
            assert any(LRF_Z <= f.z_max for f in o.footprints())
        else:
            assert clear > 0.0, o.id
    per_route = {r: sum(o.on_road and o.look in campus.topo.routes[r].segments
                        for o in campus.obstacles) for r in campus.topo.routes}
    assert all(n >= 2 for n in per_route.values()), per_route


def test_prof_plaza_and_fountain_beside_the_route(campus):
    (plaza,) = campus.plazas
    route = campus.topo.route("PROF")
    s, lat, _, _ = route.project(np.array([plaza.cx, plaza.cy]))
    assert abs(lat) < 1e-6 and 0.5 * route.length < s < route.length - 150.0
    (fountain,) = [o for o in campus.obstacles if o.kind == "fountain"]
    _, f_lat, _, _ = route.project(np.array([fountain.x, fountain.y]))
    assert abs(f_lat) - fountain.params["r"] > 5.0
    assert math.hypot(fountain.x - plaza.cx, fountain.y - plaza.cy) + fountain.params["r"] < \
        min(plaza.hx, plaza.hy)


def _copy_doc(tmp_path: Path, mutate) -> Path:
    doc = yaml.load((CAMPUS_DIR / "campus.yaml").read_text(), Loader=yaml.CSafeLoader)
    doc["topological_map"] = str(CAMPUS_DIR / "topological_map.yaml")
    doc["meshes"] = [str(CAMPUS_DIR / m) for m in doc["meshes"]]
    mutate(doc)
    path = tmp_path / "campus.yaml"
    path.write_text(yaml.dump(doc, Dumper=yaml.CSafeDumper, sort_keys=False))
    return path


@pytest.mark.parametrize("mutate, field, value", [
    (lambda d: d["buildings"][0].pop("height"), "buildings[0].height", "missing"),
    (lambda d: d["obstacles"][3].__setitem__("kind", "statue"), "obstacles[3].kind", "statue"),
    (lambda d: d["looks"][0].__setitem__("tree_spacing", "dense"), "looks[0].tree_spacing",
     "dense"),
    (lambda d: d["buildings"][2].__setitem__("look", "MARS_1"), "buildings[2].look", "MARS_1"),
    (lambda d: d["obstacles"][0].__setitem__("colour", "red"), "obstacles[0].colour", "red"),
    (lambda d: d["looks"][1].__setitem__("height", [20, 10]), "looks[1].height", "[20"),
    (lambda d: d["looks"][2]["palette"].__setitem__(1, [1, 2, 300]), "looks[2].palette[1][2]",
     "300"),
    (lambda d: d["meshes"].append("nowhere.gltf"), "meshes[13]", "nowhere.gltf"),
    (lambda d: d["roads"].pop(0), "roads", "LIBR_start"),
])
def test_bad_campus_fields_name_file_field_and_value(tmp_path, mutate, field, value):
    path = _copy_doc(tmp_path, mutate)
    with pytest.raises(CampusError) as err:
        load_campus(path)
    msg = str(err.value)
    assert str(path) in msg and field in msg and value in msg, msg


def test_malformed_campus_yaml_and_bad_map(tmp_path):
    bad = tmp_path / "campus.yaml"
    bad.write_text("format: beobot_campus/1\nlooks: [ {name: x\n")
    with pytest.raises(CampusError, match="malformed YAML") as err:
        load_campus(bad)
    assert str(bad) in str(err.value)
    broken_map = tmp_path / "map.yaml"
    broken_map.write_text("format: beobot_topological_map/1\nnodes: []\n")
    path = _copy_doc(tmp_path, lambda d: d.__setitem__("topological_map", str(broken_map)))
    with pytest.raises(CampusError, match="nodes") as err:
        load_campus(path)
    assert str(broken_map) in str(err.value)


# --- footprints ----------------------------------------------------------------------------

def _brute_force(boxes, circles, x, y, r, z):
    dx, dy = x - boxes[:, 0], y - boxes[:, 1]
    c, s = np.cos(boxes[:, 2]), np.sin(boxes[:, 2])
    ex = np.maximum(np.abs(c * dx + s * dy) - boxes[:, 3], 0)
    ey = np.maximum(np.abs(-s * dx + c * dy) - boxes[:, 4], 0)
    kb = np.hypot(ex, ey) <= r
    kc = np.hypot(x - circles[:, 0], y - circles[:, 1]) <= r + circles[:, 2]
    if z is not None:
        kb &= (boxes[:, 5] <= z) & (z <= boxes[:, 6])
        kc &= (circles[:, 3] <= z) & (z <= circles[:, 4])
    return np.flatnonzero(kb), np.flatnonzero(kc)


def test_footprint_index_equals_brute_force(campus, index):
    boxes, circles = campus.footprint_arrays()
    rng = np.random.default_rng(3)
    lo = np.minimum(boxes[:, :2].min(0), circles[:, :2].min(0)) - 40
    hi = np.maximum(boxes[:, :2].max(0), circles[:, :2].max(0)) + 40
    found = 0
    for i in range(400):
        x, y = rng.uniform(lo, hi)
        if i % 2:  # half the queries on the roads, where the LRF works
            route = list(campus.topo.routes.values())[i % 3]
            (x, y), _ = route.point_at(rng.uniform(0, route.length))
        r = rng.uniform(0.5, 30.0)
        z = (None, LRF_Z, 0.3, 3.0)[i % 4]
        bi, ci = index.query_ids(x, y, r, z)
        eb, ec = _brute_force(boxes, circles, x, y, r, z)
        np.testing.assert_array_equal(np.sort(bi), eb)
        np.testing.assert_array_equal(np.sort(ci), ec)
        qb, qc = index.query(x, y, r, z)
        np.testing.assert_array_equal(qb, boxes[eb, :5])
        np.testing.assert_array_equal(qc, circles[ec, :3])
        found += len(eb) + len(ec)
    assert found > 1000


def test_lrf_plane_sees_trunks_and_racks_not_bench_seats(campus, index):
    boxes, circles = campus.footprint_arrays()
    bench = next(o for o in campus.obstacles if o.kind == "bench" and o.params["back_h"] == 0)
    bi, _ = index.query_ids(bench.x, bench.y, 0.05, LRF_Z)
    assert not any(np.allclose(boxes[i, :2], [bench.x, bench.y]) for i in bi)
    bi, _ = index.query_ids(bench.x, bench.y, 0.05, 0.3)
    assert any(np.allclose(boxes[i, :2], [bench.x, bench.y]) for i in bi)
    for kind in ("tree", "lamp", "trash_can", "sign"):
        o = next(o for o in campus.obstacles if o.kind == kind)
        _, ci = index.query_ids(o.x, o.y, 0.01, LRF_Z)
        assert len(ci) >= 1, kind
    rack = next(o for o in campus.obstacles if o.kind == "bike_rack")
    bi, _ = index.query_ids(rack.x, rack.y, 0.01, LRF_Z)
    assert len(bi) >= 1


# --- textures, glTF, lighting --------------------------------------------------------------

def test_facades_do_not_repeat():
    look = ("brick", [(165, 70, 50), (140, 60, 45)], (30, 60, 120))
    a = tx.facade(1, 30.0, 14.0, 20.0, *look, "HALL 1")
    b = tx.facade(2, 30.0, 14.0, 20.0, *look, "HALL 2")
    assert a.shape == (280, 600, 3) and not np.array_equal(a, b)
    np.testing.assert_array_equal(a, tx.facade(1, 30.0, 14.0, 20.0, *look, "HALL 1"))
    # 40 px (2 m) patches of the upper floors: nearly all distinct.
    patches = {a[y:y + 40, x:x + 40].tobytes() for y in range(0, 160, 40)
               for x in range(0, 560, 40)}
    assert len(patches) >= 0.9 * 4 * 14
    assert a.std() > 30.0


def test_gltf_writer_round_trip(tmp_path):
    pos = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 3.0]])
    prim = Primitive(Material("m", "t.png", True), pos, np.tile([0.0, 0.0, 1.0], (3, 1)),
                     np.zeros((3, 2)), np.array([[0, 1, 2]]))
    write_gltf(tmp_path / "a.gltf", [prim])
    doc = json.loads((tmp_path / "a.gltf").read_text())
    assert doc["asset"]["version"] == "2.0"
    assert doc["samplers"][doc["textures"][0]["sampler"]]["wrapS"] == 10497  # REPEAT
    blob = (tmp_path / "a.bin").read_bytes()
    view = doc["bufferViews"][doc["accessors"][0]["bufferView"]]
    stored = np.frombuffer(blob[view["byteOffset"]:view["byteOffset"] + view["byteLength"]],
                           np.float32).reshape(-1, 3)
    # y-up on disk: (x, z, -y).
    np.testing.assert_allclose(stored, pos[:, [0, 2, 1]] * [1, 1, -1])
    write_gltf(tmp_path / "b.gltf", [prim], embed=True)
    assert json.loads((tmp_path / "b.gltf").read_text())["buffers"][0]["uri"].startswith("data:")
    with pytest.raises(ValueError, match="triangle index"):
        Primitive(prim.material, pos, prim.normals, prim.uvs, np.array([[0, 1, 5]]))


def test_lighting_presets_and_table_i():
    assert lighting_for("PROF", "low") == "cloudy"
    assert lighting_for("LIBR", "high") == "sunny"
    assert lighting_for("ATHL", "low") == "late_afternoon"
    for name in PRESETS:
        preset = lighting_preset(name)
        # Each light costs render time per fragment: few lights, yet no wall facing any
        # compass direction left unlit, and the ground lit from above.
        assert 2 <= len(preset.lights) <= 3
        assert all(li.type == "directional" and li.frame == "world" for li in preset.lights)
        toward = np.array([np.asarray(li.direction) for li in preset.lights])
        power = np.array([li.intensity for li in preset.lights])
        az = np.radians(np.arange(0.0, 360.0, 5.0))
        walls = np.column_stack([np.cos(az), np.sin(az), np.zeros_like(az)])
        wall_light = np.clip(-walls @ toward.T, 0.0, None) @ power
        assert wall_light.min() > 0.15, (name, wall_light.min())
        assert np.clip(-toward[:, 2], 0.0, None) @ power > 0.5, name
    with pytest.raises(ValueError, match="sunny"):
        lighting_preset("dusk")
    with pytest.raises(ValueError, match="route"):
        lighting_for("GYM", "low")


# --- generator -----------------------------------------------------------------------------

def _tree_bytes(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


def test_segment_meshes_stay_near_their_roads(campus):
    """No vertex of a segment's mesh lies far from the road network.

    Guards the junction trims: two nearly collinear edges of different widths
    once pushed a junction patch (road surface) 190-430 km out along a stub."""
    nodes = np.array([campus.topo.xy(n) for n in campus.topo.nodes])
    lo, hi = nodes.min(axis=0) - 100.0, nodes.max(axis=0) + 100.0
    for path in sorted((CAMPUS_DIR / "meshes").glob("*.gltf")):
        if path.stem == "ground":
            continue
        doc = json.loads(path.read_text())
        for prim in doc["meshes"][0]["primitives"]:
            acc = doc["accessors"][prim["attributes"]["POSITION"]]
            # glTF is y-up: world (x, y) is (x, -z).
            xmin, xmax = acc["min"][0], acc["max"][0]
            ymin, ymax = -acc["max"][2], -acc["min"][2]
            assert lo[0] <= xmin and xmax <= hi[0] and lo[1] <= ymin and ymax <= hi[1], \
                f"{path.name} material {prim['material']}: x {xmin:.0f}..{xmax:.0f}, " \
                f"y {ymin:.0f}..{ymax:.0f} outside {lo.round()}..{hi.round()}"


def test_generator_is_deterministic_and_committed_output_is_current(tmp_path):
    first = _tree_bytes(generate_campus(tmp_path / "a").source.parent)
    second = _tree_bytes(generate_campus(tmp_path / "b").source.parent)
    assert first.keys() == second.keys()
    assert [k for k in first if first[k] != second[k]] == []
    committed = _tree_bytes(CAMPUS_DIR)
    assert committed.keys() == first.keys()
    assert [k for k in first if first[k] != committed[k]] == []


# --- Drake: registration, collision geometry, rendering ------------------------------------

@pytest.fixture(scope="module")
def scene(campus):
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from beobot_drake.diagrams.campus_scene import AddCampusToScene

    builder = DiagramBuilder()
    plant, sg = AddMultibodyPlantSceneGraph(builder, 0.0)
    info = AddCampusToScene(plant, campus, lighting="sunny", scene_graph=sg)
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(context))
    return info, sg, query


def test_few_perception_geometries(campus, scene):
    info, sg, query = scene
    assert len(info.visual_ids) == len(campus.meshes)
    prims = sum(len(json.loads(m.read_text())["meshes"][0]["primitives"]) for m in campus.meshes)
    assert prims < 60, prims
    boxes, circles = campus.footprints()
    assert len(info.collision_owner) == len(boxes) + len(circles)


def test_collision_geometry_matches_footprints(campus, scene):
    info, _, query = scene
    boxes, circles = campus.footprints()
    rng = np.random.default_rng(5)
    for i in rng.choice(len(boxes) + len(circles), 25, replace=False):
        fp = (boxes + circles)[i]
        p = np.array([fp.cx, fp.cy, 0.5 * (fp.z_min + fp.z_max)])
        hits = [d for d in query.ComputeSignedDistanceToPoint(p, 0.0) if d.distance < 0]
        assert fp.owner in {info.collision_owner[d.id_G] for d in hits}
    clear = np.array([0.0, 0.0, 0.6])  # LIBR start, on the road
    assert query.ComputeSignedDistanceToPoint(clear, 0.5) == []


def _pixel(fx: float, d: float, lateral: float) -> tuple[int, int]:
    """Image (row, col) of the ground point d ahead, ``lateral`` left of a level camera."""
    return int(round(120 + fx * 1.17 / d)), int(round(160 - fx * lateral / d))


def test_render_campus_from_a_road(campus, scene, index):
    from pydrake.geometry import ClippingRange, ColorRenderCamera, RenderCameraCore
    from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
    from pydrake.systems.sensors import CameraInfo

    _, sg, query = scene
    camera = ColorRenderCamera(RenderCameraCore(
        "campus_vtk", CameraInfo(320, 240, math.pi / 3), ClippingRange(0.1, 300.0),
        RigidTransform()), False)
    fx = 160.0 / math.tan(math.pi / 6)
    route = campus.topo.route("LIBR")
    # A spot where the flank 10 m ahead is in plain view (nothing standing near the ray).
    for s in np.arange(20.0, 140.0, 4.0):
        xy, heading = route.point_at(s)
        u = np.array([math.cos(heading), math.sin(heading)])
        n = np.array([-u[1], u[0]])
        side = [sd for sd in (1, -1) if all(
            sum(map(len, index.query_ids(*(xy + u * t + n * sd * (route.width_at(s) / 2 + 1.2)
                                           * t / 10.0), 0.8))) == 0
            for t in np.linspace(6.0, 10.0, 5))]
        if side:
            break
    assert side, "no clear view of a road flank"
    pose = RigidTransform(RotationMatrix.MakeZRotation(heading)
                          @ RotationMatrix(RollPitchYaw(-math.pi / 2, 0.0, -math.pi / 2)),
                          [xy[0], xy[1], 1.17])
    # Its speed is a benchmark's (benchmarks/bench_sensors.py, the camera in bench_station.py).
    image = query.RenderColorImage(camera, sg.world_frame_id(), pose)
    rgb = np.array(image.data)[:, :, :3].astype(float)
    assert rgb.std() > 20.0
    road_r, road_c = _pixel(fx, 10.0, 0.0)
    flank_r, flank_c = _pixel(fx, 10.0, side[0] * (route.width_at(s) / 2 + 1.2))
    road = rgb[road_r - 2:road_r + 3, road_c - 3:road_c + 4].reshape(-1, 3).mean(0)
    flank = rgb[flank_r - 2:flank_r + 3, flank_c - 2:flank_c + 3].reshape(-1, 3).mean(0)
    assert np.linalg.norm(road - flank) > 25.0, (road, flank)
