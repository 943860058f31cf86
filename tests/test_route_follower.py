"""The manual driver's pure pursuit and its clearance rule (no Drake)."""

import numpy as np
import pytest

from beobot_drake.driver.driver_config import ManualDriverConfig
from beobot_drake.driver.route_follower import RouteFollower


@pytest.fixture(scope="module")
def route(world):
    return world.route("ATHL")


def _at(route, s, lateral=0.0):
    xy, h = route.point_at(s)
    xy = xy + lateral * np.array([-np.sin(h), np.cos(h)])
    return float(xy[0]), float(xy[1]), float(h)


def test_cruises_straight_on_the_centre_line(route):
    d = RouteFollower(route, ManualDriverConfig(), 0.89).decide(*_at(route, 10.0))
    assert d.v == pytest.approx(ManualDriverConfig().cruise_speed)
    assert abs(d.omega) < 1e-6 and not d.finished and not d.blocked


def test_steers_back_towards_the_centre(route):
    f = RouteFollower(route, ManualDriverConfig(), 0.89)
    left = f.decide(*_at(route, 10.0, lateral=1.0))
    right = f.decide(*_at(route, 10.0, lateral=-1.0))
    assert left.omega < 0 < right.omega  # yaw CCW positive: turn right when left of the line


def test_keeps_the_requested_lateral_offset(route):
    f = RouteFollower(route, ManualDriverConfig(lateral_offset_m=1.5), 0.89)
    assert abs(f.decide(*_at(route, 10.0, lateral=1.5)).omega) < 1e-6


def test_slows_and_stops_for_what_is_in_its_path(route):
    f = RouteFollower(route, ManualDriverConfig(), 0.89)
    pose = _at(route, 10.0)
    far = f.decide(*pose, obstacle_xy=np.array([[4.0, 0.1]]))
    near = f.decide(*pose, obstacle_xy=np.array([[1.3, 0.1]]))
    stop = f.decide(*pose, obstacle_xy=np.array([[0.7, -0.2]]))
    beside = f.decide(*pose, obstacle_xy=np.array([[1.5, 0.8]]))
    clear = f.decide(*pose, obstacle_xy=np.array([[1.0, 2.5], [-3.0, 0.0]]))
    assert far.v == pytest.approx(ManualDriverConfig().cruise_speed)
    assert 0.0 < near.v < far.v
    assert stop.v == 0.0 and stop.blocked
    assert 0.0 < beside.v <= 0.35
    assert clear.v == far.v


def test_finishes_at_the_destination(route):
    f = RouteFollower(route, ManualDriverConfig(), 0.89)
    assert f.decide(*_at(route, route.length - 0.1)).finished
    approach = f.decide(*_at(route, route.length - 1.0))
    assert not approach.finished and approach.v < ManualDriverConfig().cruise_speed
