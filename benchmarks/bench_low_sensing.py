"""Issue 17: which second sensing path sees below the 0.60 m LRF plane, and at what cost.

§4.2 (before Fig. 27): the planar LRF "is placed too high above the ground to
detect shorter or protruding object parts, such as the seat of a bench". The
candidates, measured here on this machine:

* ``low_lrf``: the second planar laser the station carries (0.25 m up, 10 m,
  1081 beams; ``station.low_lrf``): footprint query on the real campus plus
  the noisy ray cast, per scan.
* ``depth``: the depth image Drake's ``RgbdSensor`` renders beside the colour
  one (320x240, 60 deg, 1.17 m up, level), plus its back-projection to the
  obstacle points a grid map would take (height 0.05-1.15 m), per frame.
* ``tilted``: the 0.60 m LRF pitched down so its plane meets the ground 2 m
  ahead. What it sees follows from the geometry (a beam at azimuth a descends
  with slope tan(p) cos(a) / |horizontal|); its cost is that of a ray cast
  against the few footprints within 2 m and is not measured separately.

``sees()`` puts the three obstacles of ``tests/test_low_obstacles.py`` (a
0.45 m bench seat, a 0.5 m planter, a 5 cm x 0.45 m post) at several places
around the robot and counts the beams (pixels for the depth image) that
return from each.
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.geometry import (
    Box,
    Cylinder,
    GeometryInstance,
    MakeRenderEngineVtk,
    PerceptionProperties,
    RenderEngineVtkParams,
    RenderLabel,
    SceneGraph,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder

from beobot_drake.config import StationConfig
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.sensors.lrf_model import LrfModel
from beobot_drake.sensors.sensor_config import CameraConfig
from beobot_drake.systems.camera import AddCamera, camera_info
from beobot_drake.world.loaded_world import load_world

CAMERA_Z, LRF_Z, LOW_Z = 1.17, 0.60, 0.25
TILT_GROUND_M = 2.0  # where the tilted plane meets the ground, straight ahead
# name -> (box half sizes (hx, hy) or a circle radius, height)
OBSTACLES = {"bench_seat": ((0.3, 0.9), 0.45), "planter": ((0.5, 1.2), 0.5),
             "thin_post": (0.05, 0.45)}
# (metres ahead, metres left) of the obstacle centre, robot at the origin facing +x
PLACES = ((1.0, 0.0), (1.5, 0.0), (3.0, 0.0), (6.0, 0.0), (1.5, 1.5), (0.0, 1.5))


def _median_ms(fn, n: int) -> float:
    times = []
    for _ in range(n):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def low_lrf_scan_ms(n: int = 200) -> dict:
    """Median ms per scan of each laser on the campus along ATHL, 40 people around."""
    world = load_world(load_scenario(None, []).world.campus)
    route = world.route("ATHL")
    rng = np.random.default_rng(0)
    st = StationConfig()
    out = {}
    for name, cfg, z in (("lrf", st.lrf, LRF_Z), ("low_lrf", st.low_lrf, LOW_Z)):
        model = LrfModel(cfg)
        poses = [route.point_at(s) for s in np.linspace(5.0, route.length - 5.0, n)]
        k = iter(range(10 * n))

        def scan(model=model, cfg=cfg, z=z, poses=poses, k=k) -> None:
            (x, y), yaw = poses[next(k) % len(poses)]
            boxes, circles = world.footprints.query(x, y, cfg.range_max, z)
            people = np.column_stack([x + rng.uniform(-8, 8, 40), y + rng.uniform(-3, 3, 40),
                                      np.full(40, 0.25)])
            people = people[np.hypot(people[:, 0] - x, people[:, 1] - y) > 0.8]
            model.scan(np.array([x, y]), yaw, boxes, np.vstack([circles, people]), rng)

        out[f"{name}_scan_ms"] = round(_median_ms(scan, n), 3)
    return out


def _footprints(place: tuple[float, float], name: str) -> tuple[np.ndarray, np.ndarray]:
    size, _ = OBSTACLES[name]
    if isinstance(size, tuple):
        return np.array([[*place, 0.0, *size]]), np.zeros((0, 3))
    return np.zeros((0, 5)), np.array([[*place, size]])


def _laser_hits(z: float, place: tuple[float, float], name: str) -> int:
    """Beams of a planar laser at height ``z`` (0.30 m ahead of the axle) that hit."""
    if z > OBSTACLES[name][1]:
        return 0
    model = LrfModel(StationConfig().low_lrf)
    boxes, circles = _footprints((place[0] - 0.30, place[1]), name)
    return int(np.isfinite(model.true_ranges(np.zeros(2), 0.0, boxes, circles)).sum())


def _tilted_hits(place: tuple[float, float], name: str, step: float = 0.01) -> int:
    """Beams of the LRF pitched to meet the ground ``TILT_GROUND_M`` ahead that hit the
    obstacle before the ground (sampled every ``step`` m of horizontal distance)."""
    model = LrfModel(StationConfig().lrf)
    pitch = math.atan2(LRF_Z, TILT_GROUND_M)
    a = model.beam_angles
    dirs = np.column_stack([np.cos(a) * math.cos(pitch), np.sin(a),
                            -np.cos(a) * math.sin(pitch)])
    horiz = np.hypot(dirs[:, 0], dirs[:, 1])
    d = np.arange(step, 10.0, step)[None, :]                    # horizontal distance
    px = (dirs[:, 0] / horiz)[:, None] * d - (place[0] - 0.30)
    py = (dirs[:, 1] / horiz)[:, None] * d - place[1]
    pz = LRF_Z + (dirs[:, 2] / horiz)[:, None] * d
    size, height = OBSTACLES[name]
    if isinstance(size, tuple):
        inside = (np.abs(px) <= size[0]) & (np.abs(py) <= size[1])
    else:
        inside = np.hypot(px, py) <= size
    hit = inside & (pz >= 0.0) & (pz <= height)
    first_hit = np.where(hit.any(axis=1), hit.argmax(axis=1), d.shape[1])
    ground = np.where((pz < 0.0).any(axis=1), (pz < 0.0).argmax(axis=1), d.shape[1])
    return int(np.count_nonzero(first_hit < ground))


def _depth_rig():
    """A depth RgbdSensor (the station camera's intrinsics) over a ground plane."""
    b = DiagramBuilder()
    sg = b.AddSystem(SceneGraph())
    sg.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams(backend="EGL")))
    source = sg.RegisterSource("bench")
    X_PC = RigidTransform(RollPitchYaw(-np.pi / 2, 0.0, -np.pi / 2), [0.20, 0.0, CAMERA_Z])
    rgbd = AddCamera(b, sg, sg.world_frame_id(), X_PC, CameraConfig(), "vtk")
    return b, sg, source, rgbd


def _add(sg, source, shape, xyz, label: int, name: str) -> None:
    inst = GeometryInstance(RigidTransform(xyz), shape, name)
    props = PerceptionProperties()
    props.AddProperty("label", "id", RenderLabel(label))
    inst.set_perception_properties(props)
    sg.RegisterAnchoredGeometry(source, inst)


def depth_pixels() -> dict[str, list[int]]:
    """Pixels of each obstacle in the depth camera's view at each of ``PLACES``."""
    out = {}
    for name, (size, height) in OBSTACLES.items():
        counts = []
        for place in PLACES:
            b, sg, source, rgbd = _depth_rig()
            _add(sg, source, Box(80, 80, 0.1), [0, 0, -0.05], 1, "ground")
            shape = (Box(2 * size[0], 2 * size[1], height) if isinstance(size, tuple)
                     else Cylinder(size, height))
            _add(sg, source, shape, [*place, height / 2], 2, name)
            diagram = b.Build()
            ctx = diagram.CreateDefaultContext()
            label = rgbd.label_image_output_port().Eval(rgbd.GetMyContextFromRoot(ctx))
            counts.append(int(np.count_nonzero(np.asarray(label.data) == 2)))
        out[name] = counts
    return out


def depth_frame_ms(n: int = 30) -> float:
    """Median ms per depth frame (render + back-projection to obstacle points)."""
    rng = np.random.default_rng(0)
    b, sg, source, rgbd = _depth_rig()
    _add(sg, source, Box(80, 80, 0.1), [0, 0, -0.05], 1, "ground")
    for i in range(60):  # the colour benchmark's 60-geometry street (bench_sensors.py)
        shape = Box(*rng.uniform(1, 8, 3)) if i < 40 else Cylinder(0.3, 4.0)
        _add(sg, source, shape, [*rng.uniform(-30, 30, 2), 2.0], 3 + i, f"g{i}")
    diagram = b.Build()
    ctx = diagram.CreateDefaultContext()
    sensor_ctx = rgbd.GetMyContextFromRoot(ctx)
    port = rgbd.depth_image_32F_output_port()
    info = camera_info(CameraConfig())
    u, v = np.meshgrid(np.arange(info.width()), np.arange(info.height()))
    ray_x = (u - info.center_x()) / info.focal_x()
    ray_y = (v - info.center_y()) / info.focal_y()
    port.Eval(sensor_ctx)                                  # first frame builds the pipeline

    def frame() -> None:
        ctx.SetTime(ctx.get_time() + 1.0 / 30.0)           # invalidates the cached image
        z = np.asarray(port.Eval(sensor_ctx).data)[:, :, 0]
        height = CAMERA_Z - z * ray_y                      # camera +y is down
        keep = np.isfinite(z) & (height > 0.05) & (height < 1.15)
        np.column_stack([z[keep], -z[keep] * ray_x[keep]])  # forward, left (m)

    return _median_ms(frame, n)


def sees() -> dict[str, dict[str, list[int]]]:
    """Returns per obstacle and sensor at each of ``PLACES`` (beams; pixels for depth)."""
    depth = depth_pixels()
    return {name: {"lrf_0.60m": [_laser_hits(LRF_Z, p, name) for p in PLACES],
                   "low_lrf_0.25m": [_laser_hits(LOW_Z, p, name) for p in PLACES],
                   "tilted_lrf": [_tilted_hits(p, name) for p in PLACES],
                   "depth_px": depth[name]}
            for name in OBSTACLES}


def run() -> dict:
    """Cost per scan / frame of each candidate, and what each sees."""
    return {**low_lrf_scan_ms(), "depth_frame_ms": round(depth_frame_ms(), 3),
            "places_ahead_left_m": [list(p) for p in PLACES], "sees": sees(),
            "target_low_lrf_scan_ms": 1.0, "target_depth_frame_ms": 3.0}


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=1))
