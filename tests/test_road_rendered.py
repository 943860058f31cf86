"""Road recognition on rendered campus frames with exact ground truth (§3.2.1, Figs. 6-10).

For a level pinhole camera the road's vanishing point is (cx + fx tan(yaw - road
direction), cy): a road pointing right of the camera (negative relative angle,
REP-103 yaw CCW) has its VP right of centre. Poses lie on straight stretches of
the three routes, at least 4 m past and 22 m before any intersection or bend,
with lateral offsets up to a quarter of the road width and yaw offsets up to
+-10 deg. Lighting: LIBR low crowd's late afternoon (Table I), the lowest-contrast
preset on these roads.
"""

import math

import cv2
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from beobot_drake.cli import main
from beobot_drake.diagrams.pose_renderer import PoseRenderer
from beobot_drake.messages import Image, ImuReading
from beobot_drake.perception.road.camera_calibration import load_camera_calibration
from beobot_drake.perception.road.edges import compute_edge_map
from beobot_drake.perception.road.line_tracker import track_sequence
from beobot_drake.perception.road.road_config import HeadingConfig, RoadConfig
from beobot_drake.perception.road.road_heading import RoadHeadingEstimator
from beobot_drake.perception.road.road_lines import recognize_road
from beobot_drake.schedule import ModuleTiming, build_schedule
from beobot_drake.sensors.sensor_config import CameraConfig, ImuConfig
from beobot_drake.systems.camera import camera_info
from beobot_drake.systems.road_canny import RoadCanny
from beobot_drake.systems.road_full import RoadFull
from beobot_drake.systems.road_heading import RoadHeading
from beobot_drake.systems.road_tracking import RoadTracking
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_trace import TimingTrace

INFO = camera_info(CameraConfig())
FX, CX, CY = INFO.focal_x(), INFO.center_x(), INFO.center_y()
CFG = RoadConfig()
# Bounds: VP median error, share of frames within 8 px, heading median error.
VP_MEDIAN_PX, VP_NEAR_PX, VP_NEAR_SHARE, HEADING_MEDIAN_DEG = 3.0, 8.0, 0.85, 0.6
FPS, SPEED = 30.0, 0.8


@pytest.fixture(scope="module")
def renderer(world) -> PoseRenderer:
    return PoseRenderer(world, lighting="late_afternoon")


def straight_stretches(route, before: float = 4.0, ahead: float = 22.0):
    """(s_start, s_end) ranges with no intersection or bend within ``before`` / ``ahead``."""
    events = sorted({i.s for i in route.intersections} | set(route.cum_s.tolist()))
    return [(a + before, b - ahead) for a, b in zip(events[:-1], events[1:], strict=True)
            if b - ahead > a + before]


def true_vp_u(yaw: float, road_dir: float) -> float:
    return CX + FX * math.tan(yaw - road_dir)


def pose(route, s: float, lateral: float, dyaw: float) -> tuple[float, float, float, float]:
    """Robot (x, y, yaw) ``lateral`` m left of the route at ``s``, yawed by dyaw; road dir."""
    (x, y), h = route.point_at(s)
    return (float(x - math.sin(h) * lateral), float(y + math.cos(h) * lateral), h + dyaw, h)


@pytest.fixture(scope="module")
def single_frames(world, renderer):
    """(rgb, yaw, road direction) at seeded poses, about 10 m apart on every straight stretch."""
    rng = np.random.default_rng(4)
    out = []
    for name in ("LIBR", "PROF", "ATHL"):
        route = world.route(name)
        for a, b in straight_stretches(route):
            for s in np.arange(a, b, 10.0):
                lat = rng.uniform(-0.25, 0.25) * route.width_at(float(s))
                x, y, yaw, road_dir = pose(route, float(s), lat,
                                           math.radians(rng.uniform(-10, 10)))
                out.append((renderer.render(x, y, yaw), yaw, road_dir))
    return out


def test_full_pipeline_vp_and_heading_on_straight_roads(single_frames) -> None:
    intrinsics = RoadHeadingEstimator(HeadingConfig(), CameraConfig().fov_deg)
    paper = RoadHeadingEstimator(HeadingConfig(vp_angle_mode="paper"),
                                 CameraConfig().fov_deg)
    vp_err, heading_err, paper_err = [], [], []
    for rgb, yaw, road_dir in single_frames:
        road = recognize_road(compute_edge_map(rgb, 0.0, CFG.canny), CFG.geometry, CFG.full,
                              CFG.tracking)
        vp_err.append(abs(road.vp[0] - true_vp_u(yaw, road_dir)) if road.has_vp else math.inf)
        assert not road.has_vp or road.vp[1] == pytest.approx(CY)
        if road.has_vp:
            imu = ImuReading(stamp=0.0, heading=yaw, yaw_rate=0.0)
            for est, errs in ((intrinsics, heading_err), (paper, paper_err)):
                errs.append(abs(math.degrees(est.road_reading(imu, road) - road_dir)))
    vp_err = np.array(vp_err)
    print(f"\n{len(vp_err)} frames: VP error median {np.median(vp_err):.2f} px, "
          f"within {VP_NEAR_PX:g} px {np.mean(vp_err <= VP_NEAR_PX):.1%}; heading error "
          f"median {np.median(heading_err):.2f} deg (paper's 0.16875 deg/px: "
          f"{np.median(paper_err):.2f} deg)")
    assert len(vp_err) >= 60
    assert np.median(vp_err) <= VP_MEDIAN_PX
    assert np.mean(vp_err <= VP_NEAR_PX) >= VP_NEAR_SHARE
    assert np.median(heading_err) <= HEADING_MEDIAN_DEG
    # The paper's linear constant is off for a 60 deg lens away from the centre.
    assert np.median(paper_err) > np.median(heading_err)


@pytest.mark.parametrize("route_name, lateral, dyaw_deg", [("ATHL", 0.6, 6.0),
                                                            ("LIBR", -0.8, -4.0),
                                                            ("PROF", 0.0, 0.0)])
def test_tracking_holds_the_vp_over_60_frames_while_driving(world, renderer, route_name: str,
                                                            lateral: float,
                                                            dyaw_deg: float) -> None:
    route = world.route(route_name)
    s0 = straight_stretches(route)[0][0]
    x0, y0, yaw, road_dir = pose(route, s0, lateral, math.radians(dyaw_deg))
    warmup, n = 10, 60
    frames, stamps = [], []
    for k in range(warmup + n):  # driving straight along the robot's heading at 0.8 m/s
        d = SPEED * k / FPS
        frames.append(renderer.render(x0 + d * math.cos(yaw), y0 + d * math.sin(yaw), yaw))
        stamps.append(k / FPS)
    outs = list(track_sequence(zip(stamps, frames, strict=True), CFG))[warmup:]
    errs = np.array([abs(o.vp[0] - true_vp_u(yaw, road_dir)) if o.has_vp else math.inf
                     for o in outs])
    print(f"\n{route_name}: tracked VP error median {np.median(errs):.2f} px, "
          f"max {errs.max():.2f} px over {n} frames")
    assert errs.max() <= 5.0
    held = set.intersection(*(set(o.ids.tolist()) for o in outs))
    assert held, "no road line was tracked through all 60 frames"


# ---- the four TimedModules in a diagram (Fig. 10) ------------------------------------

class FrameSource(TimedModule):
    """Stands in for the camera: one fixed rendered frame, stamped with the trigger time."""

    def __init__(self, rgb: np.ndarray, timing) -> None:
        super().__init__(name="camera", timing=timing, subsystem="station",
                         output_name="camera_image", stamped_output=False)
        self._rgb = rgb

    def compute(self, t: float, inputs: dict, memory: None, rng: None) -> tuple[Image, None]:
        return Image(stamp=t, rgb=self._rgb), None


class HeadingSource(TimedModule):
    """Stands in for the IMU: a constant heading."""

    def __init__(self, heading: float, timing) -> None:
        super().__init__(name="imu", timing=timing, subsystem="station", output_name="imu",
                         stamped_output=False)
        self._heading = heading

    def compute(self, t: float, inputs: dict, memory: None,
                rng: None) -> tuple[ImuReading, None]:
        return ImuReading(stamp=t, heading=self._heading, yaw_rate=0.0), None


def test_road_modules_run_at_fig10_rates_and_estimate_the_road(world, renderer) -> None:
    route = world.route("ATHL")
    x, y, yaw, road_dir = pose(route, straight_stretches(route)[0][0] + 3.0, 0.3,
                               math.radians(-5.0))
    rgb = renderer.render(x, y, yaw)
    decl = [ModuleTiming("camera", CameraConfig().timing, "station", "camera_image"),
            ModuleTiming("imu", ImuConfig().timing, "station", "imu"),
            ModuleTiming("road_canny", CFG.canny.timing, "road", "edge_map"),
            ModuleTiming("road_full", CFG.full.timing, "road", "road_lines_full"),
            ModuleTiming("road_tracking", CFG.tracking.timing, "road", "road_lines"),
            ModuleTiming("road_heading", CFG.heading.timing, "road", "road_estimate")]
    timing = {e.name: e.resolved_timing(m.timing)
              for e, m in zip(build_schedule(decl), decl, strict=True)}
    trace = TimingTrace()
    b = DiagramBuilder()
    cam = b.AddSystem(FrameSource(rgb, timing["camera"]))
    imu = b.AddSystem(HeadingSource(yaw, timing["imu"]))
    canny = b.AddSystem(RoadCanny(timing=timing["road_canny"], config=CFG, trace=trace))
    full = b.AddSystem(RoadFull(timing=timing["road_full"], config=CFG, trace=trace))
    track = b.AddSystem(RoadTracking(timing=timing["road_tracking"], config=CFG,
                                           trace=trace))
    head = b.AddSystem(RoadHeading(timing=timing["road_heading"],
                                         camera_fov_deg=CameraConfig().fov_deg, config=CFG,
                                         trace=trace))
    b.Connect(cam.GetOutputPort("camera_image"), canny.GetInputPort("camera_image"))
    b.Connect(canny.GetOutputPort("edge_map"), full.GetInputPort("edge_map"))
    b.Connect(canny.GetOutputPort("edge_map"), track.GetInputPort("edge_map"))
    b.Connect(full.GetOutputPort("road_lines_full"), track.GetInputPort("road_lines_full"))
    b.Connect(imu.GetOutputPort("imu"), head.GetInputPort("imu"))
    b.Connect(track.GetOutputPort("road_lines"), head.GetInputPort("road_lines"))
    diagram = b.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(1.6)

    status = {m: [r.status for r in trace.rows if r.module == m]
              for m in ("road_canny", "road_full", "road_tracking", "road_heading")}
    n_frames = len(status["road_canny"])
    assert n_frames >= 47 and status["road_canny"].count("released") >= n_frames - 1
    # 40 ms > the 33 ms frame period: the full pipeline skips every other frame.
    assert status["road_full"][:6] == ["released", "dropped"] * 3
    assert status["road_tracking"].count("released") >= n_frames - 2
    assert len(status["road_heading"]) >= 79  # 50 Hz
    estimate = head.GetOutputPort("road_estimate").Eval(
        head.GetMyContextFromRoot(sim.get_context()))
    assert estimate.value.valid
    assert abs(math.degrees(estimate.value.road_direction - road_dir)) < 1.0
    assert estimate.source_dict().keys() == {"camera_image", "imu"}


# ---- beobot calibrate-camera on a rendered clip ---------------------------------------

# The sim camera is level at its §4 mount: its horizon is the principal row.
SIM_HORIZON_ROW = CY
# Measured 119.26 on 169 frames 6 m apart (MAD 0.69 px): Canny's 7x7 Sobel widens a
# thin far edge, which lifts the crossing a little (the synthetic clips show the same).
CALIBRATION_TOL_PX = 1.0


def test_calibrate_camera_recovers_the_sim_cameras_horizon(world, renderer, tmp_path) -> None:
    """``beobot calibrate-camera`` on a folder of campus frames from the straight stretches of
    all three routes (lateral and yaw wander as a driven clip has) writes a camera YAML whose
    horizon is the sim camera's and whose pitch is level."""
    clip = tmp_path / "clip"
    clip.mkdir()
    k = 0
    for name in ("LIBR", "PROF", "ATHL"):
        route = world.route(name)
        for a, b in straight_stretches(route):
            for s in np.arange(a, b, 12.0):
                lat = 0.15 * route.width_at(float(s)) * math.sin(k)
                x, y, yaw, _ = pose(route, float(s), lat, math.radians(4.0 * math.cos(k)))
                rgb = renderer.render(x, y, yaw)
                cv2.imwrite(str(clip / f"frame{k:03d}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
                k += 1
    assert k >= 60, f"only {k} frames on the straight stretches"
    out = tmp_path / "cam.yaml"
    assert main(["calibrate-camera", str(clip), "--out", str(out)]) == 0
    cal = load_camera_calibration(out)
    print(f"\n{k} rendered frames: horizon {cal.horizon_work():.2f} (true {SIM_HORIZON_ROW}), "
          f"pitch {cal.pitch():+.3f} deg, {cal.calibration['frames_used']} frames used, "
          f"MAD {cal.calibration['mad_px']} px")
    assert abs(cal.horizon_work() - SIM_HORIZON_ROW) <= CALIBRATION_TOL_PX
    assert abs(cal.pitch()) <= math.degrees(math.atan(CALIBRATION_TOL_PX / FX))
    assert cal.calibration["frames_used"] >= 0.5 * k
