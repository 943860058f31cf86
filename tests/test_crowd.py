"""Crowd model and CrowdSource: Table I densities, recycling, late step-aside (§4.2), rendering."""

import math

import numpy as np
import pytest
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    LightParameter,
    MakeRenderEngineVtk,
    RenderCameraCore,
    RenderEngineVtkParams,
    SceneGraph,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from beobot_drake.systems.crowd import CrowdSource
from beobot_drake.world.crowd import (
    CrowdModel,
    table1_density,
)
from beobot_drake.world.crowd_state import (
    P_ACTIVE,
    P_LEADER,
    P_MODE,
    P_SPEED,
    P_X,
    P_Y,
    PERSON_RADIUS_M,
    ROBOT_RADIUS_M,
    V_ACTIVE,
    V_SPEED,
    V_X,
    V_Y,
    V_YAW,
    VEHICLE_HALF_LENGTH_M,
)
from beobot_drake.world.world_config import CrowdConfig

DT = 1.0 / 30.0
# A long east-west road crossed by a north-south one at the origin.
CROSSROADS = [(np.array([[-300.0, 0.0], [300.0, 0.0]]), 7.0),
              (np.array([[0.0, -150.0], [0.0, 150.0]]), 6.0)]
STRAIGHT = [(np.array([[-100.0, 0.0], [100.0, 0.0]]), 7.0)]


def drive(model, state, steps, origin=(-60.0, 0.0), speed=0.7):
    """Drive the robot east from ``origin`` at ``speed``; yield (state, robot_xy) per step."""
    xy = np.array(origin, dtype=float)
    for _ in range(steps):
        state = model.step(state, DT, xy, 0.0, speed)
        yield state, xy.copy()
        xy = xy + np.array([speed * DT, 0.0])


def test_table1_density_and_bad_input():
    assert table1_density("LIBR", "high") == 0.97
    assert table1_density("ATHL", "low") == 0.04
    with pytest.raises(ValueError, match="route = 'MAIN'"):
        table1_density("MAIN", "low")
    with pytest.raises(ValueError, match=r"roads\[1\] width"):
        CrowdModel([STRAIGHT[0], (np.zeros((2, 2)) + [[0, 0], [1, 0]], 0.0)], density_per_m=0.1)
    with pytest.raises(ValueError, match="crowd_model.pool_size"):
        CrowdModel(STRAIGHT, CrowdConfig(pool_size=-1), density_per_m=0.1)


@pytest.mark.parametrize("route,crowd", [("LIBR", "low"), ("PROF", "high"), ("LIBR", "high")])
def test_active_count_follows_density(route, crowd):
    model = CrowdModel(CROSSROADS, density_per_m=table1_density(route, crowd))
    start = model.initial_state(np.random.default_rng(7))
    counts, expected = [], []
    for state, xy in drive(model, start, 1800):
        counts.append(model.people(state)[:, P_ACTIVE].sum())
        expected.append(min(model.pool_size, model.density_per_m
                            * model.roads.length_within(xy, model.config.spawn_radius_m)))
    # The robot crosses the junction: the expected count doubles and falls again.
    assert max(expected) > 1.5 * min(expected) or max(expected) == model.pool_size
    assert np.mean(counts) == pytest.approx(np.mean(expected), rel=0.08, abs=0.5)


def test_same_seed_same_run_other_seed_differs():
    model = CrowdModel(CROSSROADS, density_per_m=0.36)

    def run(seed, peek):
        state = start = model.initial_state(np.random.default_rng(seed))
        for state, _ in drive(model, start, 300):
            if peek:
                model.snapshot(state)
        return state

    a = run(1, peek=False)
    assert np.array_equal(a, run(1, peek=True))
    assert not np.allclose(model.people(a), model.people(run(2, peek=False)))


def test_spawns_clear_of_robot_and_members_stay_in_radius():
    model = CrowdModel(CROSSROADS, density_per_m=0.97)
    start = model.initial_state(np.random.default_rng(3))
    prev = None
    spawns = 0
    for state, xy in drive(model, start, 900, origin=(-20.0, 1.0)):
        ppl = model.people(state)
        on = ppl[:, P_ACTIVE] > 0.5
        dist = np.hypot(ppl[:, P_X] - xy[0], ppl[:, P_Y] - xy[1])
        reach = model.config.spawn_radius_m + model.config.exit_hysteresis_m
        assert np.all(dist[on] <= reach + 0.1)
        if prev is not None:
            jumped = np.hypot(*(ppl[:, [P_X, P_Y]] - prev[:, [P_X, P_Y]]).T) > 0.5
            new = on & ((prev[:, P_ACTIVE] < 0.5) | jumped)
        else:
            new = on
        spawns += int(new.sum())
        assert np.all(dist[new] >= 3.0), dist[new].min()
        prev = ppl.copy()
    # The initial pool plus respawns of those who left.
    assert spawns > model.pool_size + 10


def test_groups_crossings_and_both_directions_occur():
    model = CrowdModel(CROSSROADS, density_per_m=0.36)
    start = model.initial_state(np.random.default_rng(5))
    followers = crossing = 0
    vx = []
    for state, _ in drive(model, start, 600):
        ppl = model.people(state)
        on = ppl[:, P_ACTIVE] > 0.5
        followers += int(np.sum(on & (ppl[:, P_LEADER] >= 0)))
        crossing += int(np.sum(on & (ppl[:, P_MODE] == 1.0)))
        vx.extend(model.snapshot(state).people_vel[:, 0])
    assert followers > 0 and crossing > 0
    vx = np.array(vx)
    assert np.mean(vx > 0.5) > 0.2 and np.mean(vx < -0.5) > 0.2
    walking = np.median(np.abs(vx[np.abs(vx) > 0.5]))
    assert walking > 1.0 and walking < 1.6


def test_walkers_turn_at_junctions_and_dead_ends_and_part_head_on():
    # An L: east along A to the corner at (20, 0), then north along B to its dead end.
    roads = [(np.array([[0.0, 0.0], [20.0, 0.0]]), 7.0),
             (np.array([[20.0, 0.0], [20.0, 30.0]]), 6.0)]
    model = CrowdModel(roads, CrowdConfig(vehicle_pool_size=0, cross_rate_per_s=0.0),
                       density_per_m=0.0)
    state = model.place_person(model.initial_state(np.random.default_rng(0)), 0, [15.0, 0.5],
                               [1.3, 0.0])
    track = []
    for _ in range(1200):
        state = model.step(state, DT, np.array([10.0, 10.0]), 0.0, 0.0)
        track.append(model.people(state)[0, [P_X, P_Y]].copy())
    track = np.array(track)
    # Keeps its lane 0.5 m left of travel: x = 19.5 going north, back on 20.5.
    assert track[:, 1].max() > 27.0 and np.all(track[:, 0] < 21.0)
    assert abs(track[450, 0] - 19.5) < 0.05 and abs(track[-1, 0] - 20.5) < 0.1
    assert track[-1, 1] < track[:, 1].max() - 5.0
    # Two people walking head-on along one line both step to their right.
    model = CrowdModel(STRAIGHT, CrowdConfig(vehicle_pool_size=0, cross_rate_per_s=0.0),
                       density_per_m=0.0)
    state = model.place_person(model.initial_state(np.random.default_rng(0)), 0, [5.0, 0.0],
                               [-1.3, 0.0])
    state = model.place_person(state, 1, [-5.0, 0.0], [1.3, 0.0])
    gap = []
    for _ in range(200):
        state = model.step(state, DT, np.array([0.0, -20.0]), 0.0, 0.0)
        ppl = model.people(state)
        gap.append(math.hypot(*(ppl[0, [P_X, P_Y]] - ppl[1, [P_X, P_Y]])))
    assert min(gap) > 1.8 * PERSON_RADIUS_M
    assert ppl[0, P_Y] > 0.2 and ppl[1, P_Y] < -0.2


def head_on(robot_speed, offset):
    """A lone person walking at the robot; (centre distances, lateral offsets) per step."""
    model = CrowdModel(STRAIGHT, CrowdConfig(vehicle_pool_size=0, cross_rate_per_s=0.0),
                       density_per_m=0.0)
    start = model.place_person(model.initial_state(np.random.default_rng(0)), 0,
                               [12.0, offset], [-1.3, 0.0])
    dist, lateral = [], []
    for state, xy in drive(model, start, 240, origin=(0.0, 0.0), speed=robot_speed):
        p = model.people(state)[0]
        dist.append(math.hypot(p[P_X] - xy[0], p[P_Y] - xy[1]))
        lateral.append(p[P_Y] - offset)
        if p[P_X] < xy[0] - 2.0:
            break
    return np.array(dist), np.abs(np.array(lateral))


def test_people_step_aside_late():
    dist, lateral = head_on(0.8, 0.1)
    closest = int(np.argmin(dist))
    approaching = np.arange(len(dist)) < closest
    assert np.all(lateral[approaching & (dist > 3.0)] < 1e-6)
    assert lateral[closest] > 0.2
    # Too late to clear a robot driving straight at them: the robot must avoid.
    assert dist[closest] < ROBOT_RADIUS_M + PERSON_RADIUS_M
    # A stopped robot they walk around.
    dist, _ = head_on(0.0, 0.1)
    assert dist.min() > ROBOT_RADIUS_M + PERSON_RADIUS_M


def test_service_vehicle_keeps_edge_and_yields_to_a_waiting_robot():
    model = CrowdModel(STRAIGHT, CrowdConfig(vehicle_density_per_m=0.05, vehicle_pool_size=1),
                       density_per_m=0.0)
    state = model.initial_state(np.random.default_rng(0), robot_xy=np.zeros(2))
    veh = model.vehicles(state)
    # A 7 m road: the 1.2 m wide cart keeps 0.3 m from the edge.
    assert veh[0, V_ACTIVE] == 1.0 and abs(abs(veh[0, V_Y]) - 2.6) < 1e-9
    # Put the robot in the cart's lane, 12 m ahead of it.
    robot = veh[0, [V_X, V_Y]] + np.array([12.0 * math.cos(veh[0, V_YAW]), 0.0])
    gaps = []
    for _ in range(300):
        state = model.step(state, DT, robot, 0.0, 0.0)
        veh = model.vehicles(state)
        gaps.append(abs(robot[0] - veh[0, V_X]) - VEHICLE_HALF_LENGTH_M)
    # It stops short of the waiting robot, then backs off so the robot can pass.
    assert min(gaps) > 0.5
    assert veh[0, V_SPEED] <= 0.0
    assert gaps[-1] > min(gaps) + 1.0 and gaps[-1] < 4.5 + model.config.vehicle_yield_extra_m + 0.5


def camera_diagram(model):
    builder = DiagramBuilder()
    scene_graph = builder.AddSystem(SceneGraph())
    light = LightParameter(type="directional", direction=[1.0, 0.3, -0.6], frame="world")
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams(
        backend="EGL", lights=[light])))
    crowd = CrowdSource.AddToBuilder(builder, scene_graph=scene_graph, model=model,
                                     config=CrowdConfig(), seed=4)
    robot = builder.AddSystem(ConstantVectorSource(np.zeros(6)))
    builder.Connect(robot.get_output_port(), crowd.GetInputPort("robot_state"))
    core = RenderCameraCore("vtk", CameraInfo(320, 240, math.radians(60.0)),
                            ClippingRange(0.1, 100.0), RigidTransform())
    camera = builder.AddSystem(RgbdSensor(
        parent_id=scene_graph.world_frame_id(),
        X_PB=RigidTransform(RollPitchYaw(-math.pi / 2, 0.0, -math.pi / 2), [0.0, 0.0, 1.17]),
        color_camera=ColorRenderCamera(core, False),
        depth_camera=DepthRenderCamera(core, DepthRange(0.1, 50.0))))
    builder.Connect(scene_graph.get_query_output_port(), camera.query_object_input_port())
    return builder.Build(), crowd, camera


def test_camera_sees_person_and_snapshot_lists_it():
    model = CrowdModel(STRAIGHT, density_per_m=0.0)
    diagram, crowd, camera = camera_diagram(model)
    context = diagram.CreateDefaultContext()
    crowd_ctx = crowd.GetMyContextFromRoot(context)
    cam_ctx = camera.GetMyContextFromRoot(context)
    empty = camera.color_image_output_port().Eval(cam_ctx).data[:, :, :3].copy()
    assert len(crowd.GetOutputPort("crowd").Eval(crowd_ctx).people) == 0
    state = model.place_person(crowd_ctx.get_discrete_state_vector().value(), 0, [4.0, 0.0],
                               [0.0, 0.0])
    crowd_ctx.SetDiscreteState(state)
    seen = camera.color_image_output_port().Eval(cam_ctx).data[:, :, :3]
    changed = np.any(seen != empty, axis=2)
    # 4 m ahead on the optical axis, fy = 208 px: the 0.5 m wide body spans columns
    # ~147-173 and rows ~92 (head top) to ~181 (feet).
    assert changed[110:175, 152:168].mean() > 0.9
    assert changed[:, :100].sum() == 0 and changed[:, 220:].sum() == 0
    people = crowd.GetOutputPort("crowd").Eval(crowd_ctx).people
    assert np.allclose(people, [[4.0, 0.0, PERSON_RADIUS_M]])


def test_simulated_crowd_is_repeatable_and_stamped():
    model = CrowdModel(CROSSROADS, density_per_m=0.36)

    def run(evaluate_often):
        builder = DiagramBuilder()
        scene_graph = builder.AddSystem(SceneGraph())
        crowd = CrowdSource.AddToBuilder(builder, scene_graph=scene_graph, model=model,
                                         config=CrowdConfig(), seed=11)
        robot = builder.AddSystem(ConstantVectorSource([-10.0, 0.0, 0.0, 0.5, 0.0, 0.0]))
        builder.Connect(robot.get_output_port(), crowd.GetInputPort("robot_state"))
        diagram = builder.Build()
        sim = Simulator(diagram)
        sim.Initialize()
        ctx = crowd.GetMyContextFromRoot(sim.get_context())
        assert crowd.GetOutputPort("crowd").Eval(ctx).people.shape[0] > 5
        for k in range(1, 31):
            sim.AdvanceTo(k * 0.05)
            if evaluate_often:
                crowd.GetOutputPort("crowd").Eval(ctx)
                crowd.GetOutputPort("geometry_pose").Eval(ctx)
        snap = crowd.GetOutputPort("crowd").Eval(ctx)
        return ctx.get_discrete_state_vector().value().copy(), snap, ctx.get_time()

    a, snap, t = run(False)
    b, _, _ = run(True)
    assert np.array_equal(a, b)
    # The snapshot carries the time of the last update, within one period of now.
    assert t - CrowdConfig().update_period - 1e-9 < snap.stamp <= t



def test_crowd_config_reaches_the_spawning():
    """``speed_max``, a module constant before, bounds the walking speed people spawn with."""

    def speeds(config: CrowdConfig) -> np.ndarray:
        model = CrowdModel(CROSSROADS, config, density_per_m=0.36)
        state = model.initial_state(np.random.default_rng(5), np.array([-60.0, 0.0]))
        ppl = model.people(state)
        return ppl[ppl[:, P_ACTIVE] > 0.5, P_SPEED]

    assert len(speeds(CrowdConfig())) > 5 and speeds(CrowdConfig()).max() > 0.9
    assert speeds(CrowdConfig(speed_max=0.9)).max() <= 0.9
