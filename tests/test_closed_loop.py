"""The station + manual driver closed loop in one multi-rate Drake diagram."""

import numpy as np
import pytest

from beobot_drake.apps.simulate_job import make_simulator, run_loop
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.station_ports import STATION_PORTS

# These tests exercise the station and the manual driver alone.
STATION_ONLY = "manual_driver.localize=false"


def _run(world, overlays, progress=False):
    scenario = load_scenario(None, [*overlays, STATION_ONLY])
    loop = MakeLoop(MakeStation(scenario, world=world), scenario=scenario, world=world)
    facts = run_loop(loop, scenario, progress)
    return scenario, loop, facts


@pytest.fixture(scope="module")
def athl_run(world):
    return _run(world, ["route=ATHL", "crowd=high", "duration=8", "random_seed=4"])


def test_station_exports_the_port_contract(athl_run):
    _, loop, _ = athl_run
    st = loop.station_system
    outputs = {st.get_output_port(i).get_name() for i in range(st.num_output_ports())}
    inputs = {st.get_input_port(i).get_name() for i in range(st.num_input_ports())}
    assert set(STATION_PORTS) - {"motor_command"} <= outputs
    assert "ground_truth" in outputs
    assert inputs == {"motor_command"}


def test_modules_run_at_their_declared_rates(athl_run):
    scenario, loop, facts = athl_run
    assert facts["sim_time_s"] == pytest.approx(8.0)
    for module, timing in (("camera", scenario.station.camera.timing),
                           ("lrf", scenario.station.lrf.timing),
                           ("imu", scenario.station.imu.timing)):
        rel = loop.trace.released(module)
        # Triggers at offset + k * period for t < 8 (updates due at t_final do not run).
        assert len(rel) == int(np.ceil((8.0 - timing.offset) / timing.period - 1e-9)), module
        assert np.allclose(np.diff([r.trigger_t for r in rel]), timing.period, atol=1e-9)


def test_driver_reads_each_scan_one_hop_after_it(athl_run):
    _, loop, _ = athl_run
    rows = [r for r in loop.trace.released("manual_driver") if "laser_scan" in r.inputs]
    assert len(rows) > 100
    age = np.array([r.trigger_t - r.inputs["laser_scan"] for r in rows])
    assert np.allclose(age, 0.001, atol=1e-9)
    chain = np.array([r.release_t - r.sources["laser_scan"] for r in rows])
    assert np.allclose(chain, 0.001, atol=1e-9)


def test_robot_drives_along_the_route_without_collisions(athl_run):
    scenario, loop, _ = athl_run
    log = loop.station.ground_truth_log.array()
    s, lateral, _, _ = loop.route.project(log[:, 1:3])
    assert s[-1] > 0.5 * scenario.manual_driver.cruise_speed * 8.0
    assert np.all(np.diff(s) > -1e-3)  # never backs up
    assert np.max(np.abs(lateral)) < 0.5
    assert loop.station.collision_log.count(robot_at_fault=True) == 0


def test_camera_frames_show_road_and_sky(world):
    scenario = load_scenario(None, ["route=PROF", "duration=1", STATION_ONLY])
    loop = MakeLoop(MakeStation(scenario, world=world), scenario=scenario, world=world)
    sim = make_simulator(loop, scenario)
    sim.AdvanceTo(0.5)
    st = loop.station_system
    img = st.GetOutputPort("camera_image").Eval(st.GetMyContextFromRoot(sim.get_context()))
    assert img.rgb.shape == (240, 320, 3) and img.rgb.dtype == np.uint8
    assert img.stamp == pytest.approx(14 / 30)  # the last frame acquired before t = 0.5
    road = img.rgb[200:240, 140:180].reshape(-1, 3).mean(axis=0)
    sky = img.rgb[0:20, 140:180].reshape(-1, 3).mean(axis=0)
    assert np.abs(road - sky).sum() > 60
    assert img.rgb.std() > 20


def _final_outputs(world, seed):
    scenario = load_scenario(None, ["route=LIBR", "crowd=high", f"random_seed={seed}",
                                    "station.camera.enabled=false", "duration=3",
                                    STATION_ONLY])
    loop = MakeLoop(MakeStation(scenario, world=world), scenario=scenario, world=world)
    sim = make_simulator(loop, scenario)
    sim.AdvanceTo(3.0)
    st = loop.station_system
    ctx = st.GetMyContextFromRoot(sim.get_context())
    return (loop.station.ground_truth_log.array(),
            st.GetOutputPort("laser_scan").Eval(ctx).ranges,
            st.GetOutputPort("crowd").Eval(ctx).people,
            st.GetOutputPort("imu").Eval(ctx).heading)


def test_same_seed_same_run_and_other_seed_differs(world):
    a, b, c = (_final_outputs(world, seed) for seed in (5, 5, 6))
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x, y, equal_nan=True)  # LRF dropouts read NaN (REP-117)
    assert not np.array_equal(a[2], c[2])  # other people
    assert not np.array_equal(a[1], c[1])  # other scan noise
    assert a[3] != c[3]  # other IMU noise


def test_stops_at_the_finish(world):
    route = world.route("ATHL")
    scenario = load_scenario(None, ["route=ATHL", "station.camera.enabled=false",
                                    f"start_offset_m={route.length - 6.0}"])
    loop = MakeLoop(MakeStation(scenario, world=world), scenario=scenario, world=world)
    facts = run_loop(loop, scenario, progress=False)
    assert facts["stop_reason"] == "finished"
    log = loop.station.ground_truth_log.array()
    s = loop.route.project(log[-1, 1:3])[0]
    assert loop.route.length - s < 0.6
    assert abs(log[-1, 4]) < 0.05
