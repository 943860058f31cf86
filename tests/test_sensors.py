"""Station sensor models and systems (DESIGN.md "Plant and sensors (sim station)")."""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.common.value import Value
from pydrake.geometry import (
    Box,
    GeometryInstance,
    LightParameter,
    MakeRenderEngineVtk,
    PerceptionProperties,
    RenderEngineVtkParams,
    RenderLabel,
    Rgba,
    SceneGraph,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from beobot_drake.sensors.encoder_model import EncoderModel, angle_to_ticks, ticks_to_distance
from beobot_drake.sensors.imu_model import GRAVITY, ImuModel, body_accel, wrap_angle
from beobot_drake.sensors.lrf_model import LrfModel
from beobot_drake.sensors.raycast import cast_rays, cast_rays_from_many
from beobot_drake.sensors.sensor_config import CameraConfig, EncoderConfig, ImuConfig, LrfConfig
from beobot_drake.systems.camera import AddCamera, CameraSampler
from beobot_drake.systems.encoders import WheelEncoders
from beobot_drake.systems.imu import ImuSensor
from beobot_drake.systems.lrf import LaserScanner
from beobot_drake.timing_config import periodic
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.crowd_snapshot import CrowdSnapshot

NOISELESS = LrfConfig(range_noise_std=0.0, dropout_prob=0.0)
# A wall 5 m ahead: box centred at x = 5.5, 1 m thick, 100 m long.
WALL = np.array([[5.5, 0.0, 0.0, 0.5, 50.0]])
NO_CIRCLES = np.zeros((0, 3))


# ---- brute-force reference: per beam, per shape, box edges as segments -----------------
def _ray_segment(o, d, p, q):
    e = q - p
    den = d[0] * (-e[1]) + d[1] * e[0]
    if abs(den) < 1e-15:
        return math.inf
    w = p - o
    t = (w[0] * (-e[1]) + w[1] * e[0]) / den
    u = (d[0] * w[1] - d[1] * w[0]) / den
    return t if t >= 0.0 and 0.0 <= u <= 1.0 else math.inf


def _reference(origin, angles, boxes, circles, max_range):
    out = []
    for a in angles:
        d = np.array([math.cos(a), math.sin(a)])
        best = math.inf
        for cx, cy, yaw, hx, hy in boxes:
            c, s = math.cos(yaw), math.sin(yaw)
            lx = c * (origin[0] - cx) + s * (origin[1] - cy)
            ly = -s * (origin[0] - cx) + c * (origin[1] - cy)
            if abs(lx) <= hx and abs(ly) <= hy:
                best = 0.0
                continue
            corners = [np.array([cx + c * sx * hx - s * sy * hy, cy + s * sx * hx + c * sy * hy])
                       for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]
            for i in range(4):
                best = min(best, _ray_segment(origin, d, corners[i], corners[(i + 1) % 4]))
        for cx, cy, r in circles:
            f = origin - np.array([cx, cy])
            b = f @ d
            disc = b * b - (f @ f - r * r)
            if f @ f <= r * r:
                best = 0.0
            elif disc >= 0.0 and -b - math.sqrt(disc) >= 0.0:
                best = min(best, -b - math.sqrt(disc))
        out.append(best if best <= max_range else math.inf)
    return np.array(out)


def _random_scene(rng):
    boxes = np.column_stack([rng.uniform(-15, 15, (30, 2)), rng.uniform(-3, 3, 30),
                             rng.uniform(0.1, 3, (30, 2))])
    circles = np.column_stack([rng.uniform(-15, 15, (15, 2)), rng.uniform(0.1, 1.0, 15)])
    return boxes, circles


@pytest.mark.parametrize("seed", range(8))
def test_raycast_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    boxes, circles = _random_scene(rng)
    origin = rng.uniform(-5, 5, 2)
    if seed % 2:
        # Just off a box side: inside the box's bounding circle, outside the box.
        boxes[0, 3:5] = (2.5, 1.5)
        c, s = math.cos(boxes[0, 2]), math.sin(boxes[0, 2])
        origin = boxes[0, :2] + np.array([2.6 * c - 0.3 * s, 2.6 * s + 0.3 * c])
    # Drop shapes that contain the origin (covered by the test below).
    boxes = boxes[[_reference(origin, [0.0], b[None], NO_CIRCLES, 99.0)[0] > 0 for b in boxes]]
    circles = circles[np.hypot(*(circles[:, :2] - origin).T) > circles[:, 2]]
    angles = rng.uniform(-np.pi, np.pi, 180)
    got = cast_rays(origin, angles, boxes, circles, 12.0)
    ref = _reference(origin, angles, boxes, circles, 12.0)
    assert np.array_equal(np.isinf(got), np.isinf(ref))
    fin = np.isfinite(ref)
    assert fin.sum() > 20
    assert np.any(ref[fin] > 0.0)
    np.testing.assert_allclose(got[fin], ref[fin], atol=1e-9)


def test_raycast_origin_inside_shape_blocks_every_beam():
    angles = np.linspace(-np.pi, np.pi, 37)
    # Origins far from the centres: the cone pre-test must still pass every beam.
    box = np.array([[1.0, 1.0, 0.0, 5.0, 3.0]])
    np.testing.assert_array_equal(cast_rays([5.0, 3.5], angles, box, NO_CIRCLES, 30.0), 0.0)
    circle = np.array([[0.0, 0.0, 3.0]])
    np.testing.assert_array_equal(cast_rays([2.5, 0.0], angles, WALL, circle, 30.0), 0.0)


def test_raycast_rejects_bad_shapes():
    with pytest.raises(ValueError, match="boxes must have shape"):
        cast_rays([0, 0], [0.0], np.zeros((2, 4)), NO_CIRCLES, 30.0)
    with pytest.raises(ValueError, match="radius"):
        cast_rays([0, 0], [0.0], WALL, [[1.0, 1.0, -0.5]], 30.0)


def test_lrf_geometry_is_rep103():
    m = LrfModel(NOISELESS)
    assert len(m.beam_angles) == 1081
    assert m.angle_min == pytest.approx(-math.radians(135.0))
    assert m.angle_increment == pytest.approx(math.radians(0.25))
    assert m.beam_angles[-1] == pytest.approx(math.radians(135.0))
    # A post on the robot's left (+y) is seen by a beam at +90 deg (CCW).
    post = np.array([[0.0, 3.0, 0.1]])
    r = m.scan([0, 0], 0.0, np.zeros((0, 5)), post, np.random.default_rng(0))
    i = int(np.argmin(r))
    assert m.beam_angles[i] == pytest.approx(math.pi / 2, abs=1e-9)
    assert r[i] == pytest.approx(2.9)


def test_lrf_wall_range_noise_free():
    m = LrfModel(NOISELESS)
    r = m.scan([0.0, 0.0], 0.0, WALL, NO_CIRCLES, np.random.default_rng(1))
    front = np.abs(m.beam_angles) < math.radians(80.0)
    np.testing.assert_allclose(r[front], 5.0 / np.cos(m.beam_angles[front]), rtol=1e-12)
    behind = np.abs(m.beam_angles) > math.radians(95.0)
    assert np.all(np.isinf(r[behind]))


def test_lrf_noise_statistics_match_config():
    cfg = dataclasses.replace(NOISELESS, range_noise_std=0.03)
    m = LrfModel(cfg)
    rng = np.random.default_rng(2)
    front = np.abs(m.beam_angles) < math.radians(45.0)
    truth = 5.0 / np.cos(m.beam_angles[front])
    err = np.concatenate([m.scan([0, 0], 0.0, WALL, NO_CIRCLES, rng)[front] - truth
                          for _ in range(20)])
    assert abs(err.mean()) < 0.002
    assert err.std() == pytest.approx(0.03, rel=0.05)


def test_lrf_invalid_beams_follow_rep117():
    m = LrfModel(dataclasses.replace(NOISELESS, dropout_prob=0.25))
    rng = np.random.default_rng(3)
    front = np.abs(m.beam_angles) < math.radians(45.0)
    scans = np.array([m.scan([0, 0], 0.0, WALL, NO_CIRCLES, rng)[front] for _ in range(20)])
    assert np.isnan(scans).mean() == pytest.approx(0.25, abs=0.03)
    # Closer than range_min (0.1 m) reads -inf, nothing within range_max (30 m) +inf.
    m0 = LrfModel(NOISELESS)
    near_wall = np.array([[0.55, 0.0, 0.0, 0.5, 50.0]])          # face 0.05 m ahead
    assert m0.scan([0, 0], 0.0, near_wall, NO_CIRCLES, rng)[540] == -np.inf
    far_wall = np.array([[40.5, 0.0, 0.0, 0.5, 50.0]])
    assert np.all(m0.scan([0, 0], 0.0, far_wall, NO_CIRCLES, rng) == np.inf)


def test_lrf_deterministic_by_seed():
    m = LrfModel(LrfConfig())
    boxes, circles = _random_scene(np.random.default_rng(5))
    a = m.scan([0.5, 0.5], 0.3, boxes, circles, np.random.default_rng(7))
    b = m.scan([0.5, 0.5], 0.3, boxes, circles, np.random.default_rng(7))
    c = m.scan([0.5, 0.5], 0.3, boxes, circles, np.random.default_rng(8))
    assert np.isfinite(a).sum() > 500
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_lrf_config_errors_name_the_field():
    with pytest.raises(ValueError, match=r"lrf\.num_beams = 1: must be >= 2"):
        LrfModel(LrfConfig(num_beams=1))
    with pytest.raises(ValueError, match=r"lrf\.dropout_prob = 1\.5"):
        LrfModel(LrfConfig(dropout_prob=1.5))


def test_imu_heading_bias_noise_and_wrap():
    cfg = ImuConfig()
    m = ImuModel(cfg)
    rng = np.random.default_rng(5)
    yaw = 0.7
    readings = [m.measure(0.0, yaw, 0.2, np.zeros(2), rng) for _ in range(4000)]
    h_err = np.array([r.heading for r in readings]) - yaw
    assert h_err.mean() == pytest.approx(cfg.heading_bias, abs=4 * cfg.heading_noise_std / 60)
    assert h_err.std() == pytest.approx(cfg.heading_noise_std, rel=0.05)
    g_err = np.array([r.yaw_rate for r in readings]) - 0.2
    assert g_err.mean() == pytest.approx(cfg.gyro_bias, abs=4 * cfg.gyro_noise_std / 60)
    assert g_err.std() == pytest.approx(cfg.gyro_noise_std, rel=0.05)
    az = np.array([r.accel[2] for r in readings])
    assert az.mean() == pytest.approx(GRAVITY, abs=0.01)
    # Near +pi the bias pushes the compass across the seam to just above -pi.
    near_pi = [m.measure(0.0, math.pi - 0.005, 0.0, np.zeros(2), rng).heading
               for _ in range(500)]
    assert all(-math.pi < h <= math.pi for h in near_pi)
    assert np.mean(np.array(near_pi) < 0.0) > 0.9
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)


def test_body_accel_rotates_into_the_body_frame():
    # Facing +y (yaw pi/2) and speeding up along world +y is forward acceleration.
    a = body_accel([0.0, 0.0], [0.0, 0.5], math.pi / 2, 0.5)
    np.testing.assert_allclose(a, [1.0, 0.0], atol=1e-12)
    with pytest.raises(ValueError, match="dt"):
        body_accel([0, 0], [0, 0], 0.0, 0.0)


def test_encoder_ticks_to_distance_within_one_tick():
    cfg = EncoderConfig(scale_error_std=0.0)
    m = EncoderModel(cfg, np.random.default_rng(0))
    r = 0.17
    tick_len = 2 * math.pi * r / cfg.ticks_per_rev
    for angle in np.random.default_rng(6).uniform(-300.0, 300.0, 200):
        left, right = m.ticks(angle, -angle)
        d_true = angle * r
        for ticks, truth in ((left, d_true), (right, -d_true)):
            d = ticks_to_distance(ticks, cfg.ticks_per_rev, r)
            assert 0.0 <= truth - d < tick_len + 1e-12  # floor quantization
    assert angle_to_ticks(-1e-9, 4096) == -1


def test_encoder_slip_is_a_seeded_constant_scale():
    cfg = EncoderConfig(scale_error_std=0.01)
    a = EncoderModel(cfg, np.random.default_rng(1))
    b = EncoderModel(cfg, np.random.default_rng(1))
    assert a.scale == b.scale and a.scale != (1.0, 1.0)
    left, _ = a.ticks(1000.0, 0.0)
    assert left == angle_to_ticks(1000.0 * a.scale[0], cfg.ticks_per_rev)
    with pytest.raises(ValueError, match=r"station\.encoders\.ticks_per_rev"):
        EncoderModel(EncoderConfig(ticks_per_rev=0), np.random.default_rng(0))


# ---- Drake systems ----------------------------------------------------------------------
class FakeIndex:
    """Stands in for the world footprint index; records its queries."""

    def __init__(self, boxes, circles):
        self.boxes, self.circles, self.calls = boxes, circles, []

    def query(self, x, y, radius, z):
        self.calls.append((x, y, radius, z))
        return self.boxes, self.circles


def _simulate(systems, links, t_end):
    b = DiagramBuilder()
    for s in systems:
        b.AddSystem(s)
    for src, dst in links:
        b.Connect(src, dst)
    sim = Simulator(b.Build())
    sim.AdvanceTo(t_end)
    return sim


def test_laser_scanner_rate_stamps_mount_and_pedestrian():
    trace = TimingTrace()
    cfg = dataclasses.replace(NOISELESS, timing=periodic(20.0, latency=0.01))
    index = FakeIndex(WALL, NO_CIRCLES)
    lrf = LaserScanner(config=cfg, footprints=index, trace=trace)
    # Robot at the origin facing +x; the LRF sits 0.30 m ahead of the chassis centre.
    state = ConstantVectorSource([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    person = CrowdSnapshot(0.0, np.array([[3.3, 3.0, 0.25]]), np.zeros((1, 2)),
                           np.zeros((0, 5)), np.zeros((0, 2)))
    crowd = ConstantValueSource(Value[object](person))
    sim = _simulate([state, crowd, lrf], [(state.get_output_port(), lrf.GetInputPort(
        "robot_state")), (crowd.get_output_port(), lrf.GetInputPort("crowd"))], 1.0)
    rows = trace.released("lrf")
    np.testing.assert_allclose([r.trigger_t for r in rows], np.arange(20) * 0.05, atol=1e-9)
    np.testing.assert_allclose([r.release_t - r.trigger_t for r in rows], 0.01, atol=1e-9)
    scan = lrf.get_output_port().Eval(lrf.GetMyContextFromRoot(sim.get_context()))
    assert scan.stamp == pytest.approx(0.95)          # acquisition, not release time
    assert index.calls[0] == (pytest.approx(0.3), pytest.approx(0.0), 30.0, 0.6)
    assert scan.ranges[540] == pytest.approx(4.7)     # wall at 5 m, sensor at 0.3 m
    # The pedestrian is 3 m ahead of and 3 m left of the sensor: bearing 45 deg.
    i = int(np.argmin(scan.ranges))
    assert scan.angles()[i] == pytest.approx(math.pi / 4, abs=math.radians(0.25))
    assert scan.ranges[i] == pytest.approx(3.0 * math.sqrt(2) - 0.25, abs=0.01)


def test_laser_scanner_without_crowd_and_deterministic_by_seed():
    index = FakeIndex(*_random_scene(np.random.default_rng(9)))
    scans = []
    for seed in (3, 3, 4):
        lrf = LaserScanner(config=LrfConfig(), footprints=index, seed=seed)
        state = ConstantVectorSource([1.0, -2.0, 0.4, 0.0, 0.0, 0.0])
        sim = _simulate([state, lrf], [(state.get_output_port(),
                                        lrf.GetInputPort("robot_state"))], 0.12)
        scans.append(lrf.get_output_port().Eval(
            lrf.GetMyContextFromRoot(sim.get_context())).ranges)
    np.testing.assert_array_equal(scans[0], scans[1])
    assert not np.array_equal(scans[0], scans[2])


def test_imu_sensor_rate_and_reading():
    trace = TimingTrace()
    imu = ImuSensor(config=ImuConfig(), trace=trace, seed=1)
    state = ConstantVectorSource([2.0, 1.0, 3.1, -0.5, 0.05, 0.1])
    sim = _simulate([state, imu], [(state.get_output_port(),
                                    imu.GetInputPort("robot_state"))], 1.0)
    rows = trace.released("imu")
    np.testing.assert_allclose([r.trigger_t for r in rows], np.arange(50) * 0.02, atol=1e-9)
    reading = imu.get_output_port().Eval(imu.GetMyContextFromRoot(sim.get_context()))
    assert reading.stamp == pytest.approx(0.98)
    cfg = ImuConfig()
    assert abs(wrap_angle(reading.heading - 3.1 - cfg.heading_bias)) < 5 * cfg.heading_noise_std
    assert abs(reading.yaw_rate - 0.1 - cfg.gyro_bias) < 5 * cfg.gyro_noise_std
    # Constant velocity: the planar acceleration is noise only.
    assert np.all(np.abs(reading.accel[:2]) < 5 * cfg.accel_noise_std)


def test_wheel_encoders_read_on_demand():
    enc = WheelEncoders(config=EncoderConfig(scale_error_std=0.0))
    angles = ConstantVectorSource([10.3, -4.1])
    b = DiagramBuilder()
    b.AddSystem(enc)
    b.AddSystem(angles)
    b.Connect(angles.get_output_port(), enc.GetInputPort("wheel_angles"))
    diagram = b.Build()
    ctx = diagram.CreateDefaultContext()
    port = enc.GetOutputPort("wheel_encoders")
    r0 = port.Eval(enc.GetMyContextFromRoot(ctx))
    assert (r0.left_ticks, r0.right_ticks) == (angle_to_ticks(10.3, 4096),
                                               angle_to_ticks(-4.1, 4096))
    ctx.SetTime(2.5)
    assert port.Eval(enc.GetMyContextFromRoot(ctx)).stamp == 2.5


def test_camera_sampler_renders_the_box():
    b = DiagramBuilder()
    sg = b.AddSystem(SceneGraph())
    light = LightParameter(type="directional", direction=[1.0, 0.3, -0.5], intensity=1.0,
                           frame="world")
    sg.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams(backend="EGL",
                                                                   lights=[light])))
    source = sg.RegisterSource("scene")
    box = GeometryInstance(RigidTransform([4.0, 0.0, 0.0]), Box(1.0, 1.0, 1.0), "box")
    props = PerceptionProperties()
    props.AddProperty("phong", "diffuse", Rgba(0.9, 0.1, 0.1, 1.0))
    props.AddProperty("label", "id", RenderLabel(1))
    box.set_perception_properties(props)
    sg.RegisterAnchoredGeometry(source, box)
    cfg = CameraConfig()
    X_PC = RigidTransform(RollPitchYaw(-np.pi / 2, 0.0, -np.pi / 2), [0.0, 0.0, 0.0])
    rgbd = AddCamera(b, sg, sg.world_frame_id(), X_PC, cfg, "vtk")
    trace = TimingTrace()
    sampler = b.AddSystem(CameraSampler(config=cfg, trace=trace))
    b.Connect(rgbd.color_image_output_port(), sampler.GetInputPort("color_image"))
    sim = Simulator(b.Build())
    sim.AdvanceTo(0.2)
    np.testing.assert_allclose([r.trigger_t for r in trace.released("camera")],
                               np.arange(6) / 30.0, atol=1e-9)
    img = sampler.get_output_port().Eval(sampler.GetMyContextFromRoot(sim.get_context()))
    assert img.stamp == pytest.approx(5 / 30.0)
    assert img.rgb.shape == (240, 320, 3) and img.rgb.dtype == np.uint8
    assert img.rgb.flags["C_CONTIGUOUS"]
    centre, corner = img.rgb[120, 160].astype(int), img.rgb[5, 5].astype(int)
    assert centre[0] > centre[1] + 50 and centre[0] > centre[2] + 50   # the red box
    assert np.abs(centre - corner).sum() > 100                         # not background


def test_cast_rays_from_many_matches_one_origin_at_a_time() -> None:
    rng = np.random.default_rng(0)
    boxes = np.c_[rng.uniform(-20, 20, (15, 2)), rng.uniform(-3, 3, 15),
                  rng.uniform(0.5, 5, (15, 2))]
    origins = np.vstack([rng.uniform(-3, 3, (40, 2)), boxes[0, :2]])  # the last one inside
    angles = np.linspace(-2.3, 2.3, 135)[None, :] + rng.uniform(-3, 3, (41, 1))
    many = cast_rays_from_many(origins, angles, boxes, 20.0)
    one = np.stack([cast_rays(o, a, boxes, np.zeros((0, 3)), 20.0)
                    for o, a in zip(origins, angles, strict=True)])
    assert np.array_equal(np.isfinite(many), np.isfinite(one))
    assert np.allclose(many[np.isfinite(one)], one[np.isfinite(one)], atol=1e-9)
    assert np.all(many[-1] == 0.0)
