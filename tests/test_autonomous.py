"""The autonomous brain closed loop (§3.2.3): passing a walker, turning, stopping.

These runs isolate local navigation: the road heading and the route location
come from the named oracles (``oracles=[road,location]``) and the camera is
off, so each short run takes a few seconds. The vision modules are tested
closed loop in ``test_vision_loop.py``.
"""

import math

import numpy as np
import pytest

from beobot_drake.apps.simulate_job import make_simulator
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.world.topological_map import wrap_angle

BASE = ["driver=autonomous", "oracles=[road,location]", "station.camera.enabled=false",
        "route=ATHL", "crowd_model.density_per_m=1e-9", "crowd_model.vehicle_pool_size=0"]


def _loop(world, extra: list[str]):
    scenario = load_scenario(None, BASE + extra)
    loop = MakeLoop(MakeStation(scenario, world=world), scenario=scenario, world=world)
    return scenario, loop, make_simulator(loop, scenario)


def _truth(loop, sim):
    st = loop.station_system
    return st.GetOutputPort("ground_truth").Eval(st.GetMyContextFromRoot(sim.get_context()))


def _collisions(loop) -> tuple[int, int]:
    log = loop.station.collision_log
    return log.count(robot_at_fault=True), log.count(robot_at_fault=False)


def test_passes_a_pedestrian_walking_toward_it(world) -> None:
    start = 20.0
    _, loop, sim = _loop(world, [f"start_offset_m={start}"])
    crowd = loop.station_system.GetSubsystemByName("crowd")
    ctx = crowd.GetMyMutableContextFromRoot(sim.get_mutable_context())
    (x, y), h = loop.route.point_at(start + 12.0)
    walker_xy = np.array([x, y]) + 0.2 * np.array([-math.sin(h), math.cos(h)])
    state = crowd.model.place_person(ctx.get_discrete_state_vector().value(), 0, walker_xy,
                                     -1.2 * np.array([math.cos(h), math.sin(h)]))
    ctx.SetDiscreteState(state)
    gaps = []
    for t in np.arange(0.25, 16.0, 0.25):
        sim.AdvanceTo(t)
        truth = _truth(loop, sim)
        person = crowd.model.people(ctx.get_discrete_state_vector().value())[0]
        gaps.append(math.hypot(person[1] - truth.x, person[2] - truth.y))
    truth = _truth(loop, sim)
    s_end = loop.route.project([truth.x, truth.y])[0]
    assert _collisions(loop) == (0, 0)
    assert min(gaps) > 0.5, f"closest centre distance {min(gaps):.2f} m"
    # The walker was met and left behind: the robot went on down the road.
    assert s_end > start + 10.0
    assert gaps[-1] > 5.0


def test_turns_at_an_intersection(world) -> None:
    route = world.route("ATHL")
    turn = next(i for i in route.intersections if abs(i.turn_angle) > math.radians(45))
    _, loop, sim = _loop(world, [f"start_offset_m={turn.s - 8.0}"])
    sim.AdvanceTo(25.0)
    truth = _truth(loop, sim)
    s, lateral, _, _ = loop.route.project([truth.x, truth.y])
    goal = loop.brain.modules["goal_manager"]
    state = goal.state(goal.GetMyContextFromRoot(sim.get_context()))
    assert state.next_turn >= 1 and state.turn_target is None
    assert s > turn.s + 5.0, f"stopped at s = {s:.1f}, turn at {turn.s:.1f}"
    assert abs(lateral) < 1.0
    assert abs(wrap_angle(truth.yaw - turn.out_heading)) < math.radians(15.0)
    assert _collisions(loop) == (0, 0)


def test_stops_at_the_finish(world) -> None:
    route = world.route("ATHL")
    _, loop, sim = _loop(world, [f"start_offset_m={route.length - 10.0}"])
    sim.AdvanceTo(25.0)
    truth = _truth(loop, sim)
    s, _ = loop.progress(sim.get_context())
    assert loop.progress(sim.get_context())[1], "goal manager never declared the finish"
    assert abs(truth.v) < 0.02
    assert s == pytest.approx(route.length, abs=0.6)
