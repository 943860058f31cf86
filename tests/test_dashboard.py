"""Fig. 16 dashboard frames, their recorder in a closed loop, and the Meshcat nav view."""

import math

import numpy as np
import pytest
from matplotlib.collections import PathCollection
from pydrake.geometry import StartMeshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from beobot_drake.analysis.dashboard import (
    PANEL_TITLES,
    DashboardSnapshot,
    LandmarkThumb,
    TopoView,
    draw_dashboard,
    segment_mass,
)
from beobot_drake.diagrams.brain import MakeBrain
from beobot_drake.diagrams.module_registry import scenario_schedule
from beobot_drake.diagrams.robot import set_start_pose
from beobot_drake.diagrams.sim_station import MakeSimStation
from beobot_drake.diagrams.visualization import AddNavigationVisuals
from beobot_drake.messages import GroundTruth, LocationEstimate, RoadEstimate, SegmentLikelihood
from beobot_drake.navigation.local_map import UNKNOWN, LocalMap
from beobot_drake.navigation.path_planner import PlanDebug
from beobot_drake.perception.road.road_messages import RoadLines
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.station_ports import SENSOR_PORTS
from beobot_drake.systems.dashboard_recorder import DashboardRecorder
from beobot_drake.timing_trace import TimingTrace

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
NAV_PATHS = ("/nav/local/map", "/nav/local/astar", "/nav/local/smoothed", "/nav/local/dwa",
             "/nav/estimate")


def _local_map() -> LocalMap:
    occ = np.zeros((64, 64), dtype=np.float32)
    occ[20:24, 10:30] = 1.0
    occ[60:, :] = UNKNOWN
    return LocalMap(stamp=4.95, occupancy=occ, cost=np.clip(occ, 0.0, 1.0), cell=0.15,
                    robot_row=48, robot_col=32, frame_heading=0.3, robot_heading=0.05,
                    offset=(0.02, -0.01), obstacles=np.array([[3.9, 1.5], [3.9, 2.0]]))


def _plan() -> PlanDebug:
    rows = np.arange(48, 2, -1)
    astar = np.stack([rows, np.full(len(rows), 32)], axis=1)
    f = np.linspace(0.0, 6.5, 30)
    arc_f = np.linspace(0.0, 1.2, 12)
    return PlanDebug(mode="path", astar_path=astar,
                     smoothed=np.stack([f, 0.3 * np.sin(f)], axis=1),
                     arc=np.stack([arc_f, 0.05 * arc_f, 0.1 * arc_f], axis=1),
                     goal_cell=(3, 32), target_speed=0.8, dwa_kind="window")


def _snapshot(world, **overrides) -> DashboardSnapshot:
    route = world.route("ATHL")
    rng = np.random.default_rng(3)
    s = np.clip(40.0 + rng.normal(0.0, 2.0, 100), 0.0, route.length)
    w = rng.random(100)
    w /= w.sum()
    xy, heading = route.point_at(40.0)
    k, frac = route.segment_at(40.0)
    rgb = np.full((240, 320, 3), 90, dtype=np.uint8)
    values = dict(
        t=5.0, topo=TopoView.of(world.topo, route), camera_rgb=rgb,
        road_lines=RoadLines(stamp=4.9, vp=(170.0, 120.0),
                             lines=np.array([[10.0, 239.0, 120.0, 150.0],
                                             [310.0, 239.0, 215.0, 150.0]]),
                             scores=np.ones(2), ids=np.arange(2), horizon_row=120.0,
                             width=320, height=240),
        road=RoadEstimate(stamp=4.9, heading=heading, road_direction=heading, lateral=0.2,
                          valid=True),
        local_map=_local_map(), plan=_plan(),
        location=LocationEstimate(stamp=4.9, segment=k, fraction=frac, s=40.0, x=xy[0],
                                  y=xy[1], spread=2.0, valid=True),
        particles_xy=route.point_at(s)[0], particle_w=w, particle_mass=segment_mass(route, s, w),
        segments=SegmentLikelihood(stamp=4.8, segment_ids=route.segments,
                                   probs=np.full(len(route.segments), 1.0 / len(route.segments))),
        landmark=LandmarkThumb(image=np.full((120, 160, 3), 120, dtype=np.uint8),
                               box=(20, 30, 70, 80), landmark_id=17,
                               segment_id=route.segments[k], score=0.82, age_s=2.9),
        truth=GroundTruth(stamp=5.0, x=xy[0] + 1.0, y=xy[1] - 0.5, yaw=heading, v=0.8,
                          omega=0.0))
    values.update(overrides)
    return DashboardSnapshot(**values)


def _panel(fig, title: str):
    (ax,) = [a for a in fig.axes if a.get_title().split("\n")[0] == title]
    return ax


def test_dashboard_draws_every_panel_to_a_png(world, tmp_path):
    snap = _snapshot(world)
    fig = draw_dashboard(snap)
    assert sorted(a.get_title().split("\n")[0] for a in fig.axes) == sorted(PANEL_TITLES)
    # The road overlay is drawn: the VP's green disk is in the camera panel's image.
    cam = _panel(fig, PANEL_TITLES[0]).get_images()[0].get_array()
    assert np.all(cam[120, 170] == (0, 220, 0))
    topo = _panel(fig, PANEL_TITLES[2])
    labels = topo.get_legend_handles_labels()[1]
    assert "truth (evaluation only)" in labels and "estimate" in labels
    (particles,) = [c for c in topo.collections if isinstance(c, PathCollection)]
    assert len(particles.get_offsets()) == len(snap.particles_xy)
    plan_labels = _panel(fig, PANEL_TITLES[5]).get_legend_handles_labels()[1]
    assert {"A*", "elastic band", "DWA"} <= set(plan_labels)
    out = tmp_path / "dashboard.png"
    fig.savefig(out, dpi=50)
    assert out.read_bytes()[:8] == PNG_MAGIC
    w, h = (int.from_bytes(out.read_bytes()[16 + 4 * i:20 + 4 * i], "big") for i in range(2))
    assert (w, h) == (round(fig.get_figwidth() * 50), round(fig.get_figheight() * 50))


def test_dashboard_without_inputs_says_what_is_missing(world):
    fig = draw_dashboard(DashboardSnapshot(t=0.0, topo=TopoView.of(world.topo,
                                                                    world.route("LIBR"))))
    assert len(fig.axes) == len(PANEL_TITLES)
    texts = {t.get_text() for ax in fig.axes for t in ax.texts}
    assert {"no camera frame", "no landmark match yet", "no local map yet",
            "no location estimate yet", "no segment likelihood or particles"} <= texts


def test_segment_mass_sums_particle_weight_per_route_segment(world):
    route = world.route("ATHL")
    mid = 0.5 * (route.segment_s[:-1] + route.segment_s[1:])
    s = np.array([mid[0], mid[0], mid[1], mid[-1]])
    mass = dict(segment_mass(route, s, np.array([0.1, 0.2, 0.3, 0.4])))
    assert list(mass) == list(route.segments)
    assert mass[route.segments[0]] == pytest.approx(0.3)
    assert mass[route.segments[1]] == pytest.approx(0.3)
    assert mass[route.segments[-1]] == pytest.approx(0.4)
    assert sum(mass.values()) == pytest.approx(1.0)


def test_recorder_rejects_a_bad_window_and_draws_what_is_connected(world, tmp_path):
    route = world.route("ATHL")
    with pytest.raises(ValueError, match="window"):
        DashboardRecorder(out_dir=tmp_path, window=(2.0, 1.0), topo=world.topo, route=route)
    recorder = DashboardRecorder(out_dir=tmp_path, window=(0.0, 1.0), topo=world.topo,
                                 route=route)
    # The planner's plan and MCL's particles are inputs like the others: unconnected, none.
    snap = recorder.snapshot(recorder.CreateDefaultContext())
    assert snap.plan is None and len(snap.particles_xy) == 0 and snap.camera_rgb is None


def _run_loop(world, overlays: list[str], *, out_dir=None, window=None, meshcat=None):
    """Station + brain + navigation visuals, as MakeLoop wires them."""
    scenario = load_scenario(None, overlays)
    route = world.route(scenario.route)
    trace = TimingTrace()
    station = MakeSimStation(scenario, world, trace=trace)
    b = DiagramBuilder()
    st = b.AddSystem(station.diagram)
    brain = MakeBrain(scenario, route, scenario_schedule(scenario), artifacts=None, trace=trace,
                      sensors=tuple(p for p in SENSOR_PORTS if st.HasOutputPort(p)))
    br = b.AddSystem(brain.diagram)
    for name in brain.sensor_inputs:
        b.Connect(st.GetOutputPort(name), br.GetInputPort(name))
    b.Connect(br.GetOutputPort("motor_command"), st.GetInputPort("motor_command"))
    visuals = AddNavigationVisuals(b, brain, st, topo=world.topo, route=route, out_dir=out_dir,
                                   window=window, meshcat=meshcat,
                                   mm_per_px=scenario.road.heading.mm_per_px)
    sim = Simulator(b.Build())
    plant = station.handles.body.GetParentPlant()
    xy, heading = route.point_at(scenario.start_offset_m)
    set_start_pose(plant, plant.GetMyMutableContextFromRoot(sim.get_mutable_context()),
                   float(xy[0]), float(xy[1]), float(heading))
    sim.Initialize()
    sim.AdvanceTo(scenario.duration)
    return visuals, sim


@pytest.fixture(scope="module")
def meshcat():
    return StartMeshcat()


@pytest.fixture(scope="module")
def recorded(world, meshcat, tmp_path_factory):
    out = tmp_path_factory.mktemp("frames")
    visuals, sim = _run_loop(world, ["driver=autonomous", "oracles=[road,location]",
                                     "duration=3", "station.camera.enabled=true"],
                             out_dir=out, window=(1.0, 2.0), meshcat=meshcat)
    return out, visuals, sim


def test_recorder_writes_frames_only_inside_the_window(recorded):
    out, visuals, _ = recorded
    files = sorted(p.name for p in out.iterdir())
    times = ("0001.000", "0001.500", "0002.000")
    assert files == sorted([f"dashboard_{t}.png" for t in times]
                           + [f"local_map_{t}.png" for t in times])
    assert sorted(p.name for p in visuals.recorder.written) == files
    for p in out.iterdir():
        assert p.read_bytes()[:8] == PNG_MAGIC and p.stat().st_size > 10_000


def test_recorder_snapshot_reads_the_loop(recorded):
    _, visuals, sim = recorded
    rec = visuals.recorder
    snap = rec.snapshot(rec.GetMyContextFromRoot(sim.get_context()))
    assert snap.t == pytest.approx(3.0)
    assert snap.camera_rgb.shape == (240, 320, 3)
    assert snap.plan is not None and snap.plan.mode == "path"
    assert snap.local_map is not None and snap.location is not None and snap.road is not None
    assert snap.truth is not None
    assert math.hypot(snap.truth.x - snap.location.x, snap.truth.y - snap.location.y) < 1.0
    # The oracles bring no road lines, segment likelihood, landmarks or particles.
    assert snap.road_lines is None and snap.segments is None and snap.landmark is None
    assert len(snap.particles_xy) == 0


def test_meshcat_nav_publishes_the_local_map_paths_and_estimate(recorded, meshcat):
    for path in NAV_PATHS:
        assert meshcat.HasPath(path), path
    # The location oracle has no particles.
    assert not meshcat.HasPath("/nav/particles")


def test_meshcat_nav_shows_mcl_particles(world):
    meshcat = StartMeshcat()
    _run_loop(world, ["driver=autonomous", "oracles=[road]", "duration=1",
                      "station.camera.enabled=false"], meshcat=meshcat)
    assert meshcat.HasPath("/nav/particles")
    assert meshcat.HasPath("/nav/estimate")
