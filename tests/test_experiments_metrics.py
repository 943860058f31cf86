"""Summary additions for the experiment report: crowd metrics, turns, 1 s samples (issue 12)."""

import math

import numpy as np
import pytest

from beobot_drake.analysis.crowd_metrics import crowd_metrics, footprint_gaps, path_length_ratio
from beobot_drake.analysis.evaluation_samples import avoiding_windows, evaluation_extras
from beobot_drake.analysis.localization_metrics import localization_error
from beobot_drake.analysis.turn_metrics import turn_records
from beobot_drake.config import Scenario
from beobot_drake.world.crowd import CrowdModel
from beobot_drake.world.crowd_proximity import CrowdProximityLog
from beobot_drake.world.crowd_state import P_ACTIVE, P_X, P_Y
from beobot_drake.world.loaded_world import load_world
from beobot_drake.world.world_config import CrowdConfig


@pytest.fixture(scope="module")
def world():
    return load_world(Scenario().world.campus)


def _drive(route, s0: float, s1: float, speed: float = 0.8) -> np.ndarray:
    """Ground-truth rows [t, x, y, yaw, v, omega] on the route centre from s0 to s1."""
    t = np.arange(0.0, (s1 - s0) / speed, 1.0 / 30.0)
    xy, heading = route.point_at(s0 + speed * t)
    return np.c_[t, xy, heading, np.full(len(t), speed), np.zeros(len(t))]


def test_footprint_gap_to_a_person_by_hand():
    gaps = footprint_gaps(np.array([[1.0, 0.0], [0.5, -0.5], [0.0, 0.0], [0.0, 0.4]]))
    assert gaps == pytest.approx([1.0 - 0.30 - 0.25, math.hypot(0.2, 0.2) - 0.25,
                                  -0.30 - 0.25, 0.10 - 0.25])


def test_crowd_metrics_from_a_hand_log():
    log = CrowdProximityLog()
    for t, people in [(0.1, [[2.0, 0.0]]), (0.2, [[0.9, 0.0], [3.0, 1.0]]), (0.3, []),
                      (0.4, [[0.0, -0.9]])]:
        log.times.append(t)
        log.dts.append(0.1)
        log.people.append(np.array(people, float).reshape(-1, 2))
    m = crowd_metrics(log)
    # gaps: 1.45; 0.35; none; 0.35 -> closest 0.35 m, two steps under 0.5 m
    assert m["crowd_min_clearance_m"] == pytest.approx(0.35)
    assert m["crowd_time_within_0p5m_s"] == pytest.approx(0.2)
    assert crowd_metrics(CrowdProximityLog())["crowd_min_clearance_m"] == 3.0


def test_crowd_step_logs_people_in_the_robot_body_frame():
    roads = [(np.array([[0.0, 0.0], [100.0, 0.0]]), 7.0)]
    model = CrowdModel(roads, CrowdConfig(pool_size=2, vehicle_pool_size=0), density_per_m=0.0)
    state = model.initial_state(np.random.default_rng(1), np.array([50.0, 0.0]))
    ppl = model.people(state)
    ppl[0, P_ACTIVE], ppl[0, P_X], ppl[0, P_Y] = 1.0, 50.0, 2.0
    model.step(state, 1.0 / 30.0, np.array([50.0, 0.0]), math.pi / 2, 0.0, now=0.5)
    assert model.proximity.times == [0.5]
    body = model.proximity.people[0]
    assert body.shape == (1, 2)
    # the robot faces +y, so a person 2 m north is ~2 m ahead (it moved a little in the step)
    assert body[0, 0] == pytest.approx(2.0, abs=0.1) and abs(body[0, 1]) < 0.1


def test_turns_on_the_centre_line_are_at_the_node(world):
    route = world.route("ATHL")
    log = _drive(route, 90.0, 130.0)
    turns = turn_records(log, route)
    assert [t["node"] for t in turns] == ["ATHL_n1"]
    t = turns[0]
    assert t["turn_angle_deg"] == pytest.approx(-60.0)
    assert abs(t["along_m"]) < 0.5 and abs(t["lateral_m"]) < 0.5
    assert abs(t["heading_error_deg"]) < 1.0


def test_turn_location_follows_a_shifted_path(world):
    route = world.route("LIBR")  # -90 deg at x = 152 m, heading east then south
    log = _drive(route, 130.0, 175.0)
    log[:, 2] += 1.0  # 1 m to the left of the centre before the turn...
    turns = turn_records(log, route)
    assert turns and turns[-1]["lateral_m"] == pytest.approx(1.0, abs=0.3)


def test_path_length_ratio_and_lateral_windows(world):
    route = world.route("ATHL")
    log = _drive(route, 0.0, 40.0)
    assert path_length_ratio(log, route) == pytest.approx(1.0, abs=1e-3)
    log[:, 2] += 0.5
    extras = evaluation_extras(log, route, None, [])
    assert len(extras["lateral_dev_samples_m"]) == len(log) // 30
    assert np.allclose(extras["lateral_dev_samples_m"], 0.5, atol=1e-3)
    assert "lateral_dev_samples_avoiding" not in extras  # no planner ran


def test_avoiding_windows_by_hand():
    rows = [(0.0, 0, 1, "", 0, 0, "follow"), (1.0, 0, 1, "", 0, 0, "avoid"),
            (2.0, 0, 1, "", 0, 0, "follow"), (3.0, 0, 1, "", 0, 0, "spin")]
    flags = avoiding_windows(np.array([0.0, 1.5, 2.5]), np.array([0.5, 2.4, 3.0]), rows)
    assert flags == [False, False, True]


def test_localization_windows_are_the_means_behind_the_median(world):
    route = world.route("ATHL")
    log = _drive(route, 0.0, 30.0)
    t = log[:, 0]
    s_true = 0.8 * t
    s_est = s_true + np.where(t < 15.0, 1.0, 2.0)
    err = localization_error(world.topo, route, t, s_est, log)
    assert len(err.window_means) == err.windows == len(t) // 30
    assert err.median_m == pytest.approx(float(np.median(err.window_means)))
    assert err.window_means[0] == pytest.approx(1.0, abs=0.01)
    assert err.window_means[-1] == pytest.approx(2.0, abs=0.01)
    assert err.window_t0[1] == pytest.approx(t[30])
