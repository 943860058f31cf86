"""Issue 17: obstacles below the 0.60 m LRF plane (§4.2, before Fig. 27), closed loop.

A bench seat with no backrest (0.45 m), a planter (0.5 m) and a short thin post
(a 5 cm bollard, 0.45 m) stand on ATHL's centre line, 5, 11 and 17 m ahead of
the start. The paper's single-LRF robot (``station.low_lrf.enabled=false``)
does not see them and drives into all three; the default robot, whose low
laser marks them in the grid map, passes around them. As in
``test_autonomous.py`` the road and the location come from the oracles and the
camera is off: the obstacles are in the collision geometry and the footprints
the lasers read, not in the rendered meshes.
"""

import dataclasses
import math

import pytest

from beobot_drake.apps.simulate_job import make_simulator
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.world.campus_spec import Obstacle
from beobot_drake.world.footprint_index import FootprintIndex
from beobot_drake.world.loaded_world import LoadedWorld

START = 20.0  # ATHL runs straight along +x from s = 0 to its first turn at s = 110
BASE = ["driver=autonomous", "oracles=[road,location]", "station.camera.enabled=false",
        "route=ATHL", "crowd_model.density_per_m=1e-9", "crowd_model.vehicle_pool_size=0",
        f"start_offset_m={START}"]
DURATION = 30.0
# id, kind, metres ahead of the start, yaw from the road heading, sizes
LOW_OBSTACLES = (
    ("low_bench", "bench", 5.0, math.pi / 2, {"length": 1.8, "depth": 0.6, "seat_h": 0.45,
                                               "back_h": 0.0}),
    ("low_planter", "planter", 11.0, 0.0, {"length": 2.4, "depth": 1.0, "h": 0.5}),
    ("thin_post", "bollard", 17.0, 0.0, {"r": 0.05, "h": 0.45}),
)


def _with_low_obstacles(world: LoadedWorld) -> LoadedWorld:
    route = world.route("ATHL")
    look = next(iter(world.campus.looks))
    added = []
    for oid, kind, ahead, yaw, params in LOW_OBSTACLES:
        (x, y), heading = route.point_at(START + ahead)
        added.append(Obstacle(oid, kind, look, float(x), float(y), heading + yaw, params))
    campus = dataclasses.replace(world.campus, obstacles=[*world.campus.obstacles, *added])
    return LoadedWorld(campus, world.topo, FootprintIndex.from_campus(campus), world.campus_path)


def _run(world: LoadedWorld, extra: list[str]):
    """(collision events, metres driven along the route) after DURATION s."""
    scenario = load_scenario(None, [*BASE, *extra])
    loop = MakeLoop(MakeStation(scenario, world=world), scenario=scenario, world=world)
    sim = make_simulator(loop, scenario)
    sim.AdvanceTo(DURATION)
    st = loop.station_system
    truth = st.GetOutputPort("ground_truth").Eval(st.GetMyContextFromRoot(sim.get_context()))
    return loop.station.collision_log.events, loop.route.project([truth.x, truth.y])[0] - START


@pytest.fixture(scope="module")
def low_world(world) -> LoadedWorld:
    return _with_low_obstacles(world)


def test_the_obstacles_are_below_the_lrf_plane_and_cut_the_low_one(low_world):
    for oid, *_ in LOW_OBSTACLES:
        x, y = next((o.x, o.y) for o in low_world.campus.obstacles if o.id == oid)
        high = low_world.footprints.query(x, y, 0.01, 0.60)
        low = low_world.footprints.query(x, y, 0.01, 0.25)
        assert sum(len(a) for a in high) == 0, oid
        assert sum(len(a) for a in low) == 1, oid


def test_the_paper_robot_drives_into_all_three(low_world):
    events, driven = _run(low_world, ["station.low_lrf.enabled=false"])
    hit = {e.other.split("/")[1] for e in events if e.robot_at_fault and e.kind == "static"}
    assert hit == {oid for oid, *_ in LOW_OBSTACLES}
    assert all(e.robot_speed > 0.5 for e in events)  # at cruise speed: never seen
    assert driven > LOW_OBSTACLES[-1][2]


def test_the_default_robot_passes_around_them(low_world):
    events, driven = _run(low_world, [])
    assert events == []
    assert driven > LOW_OBSTACLES[-1][2] + 2.0  # went on past the post, not stopped
