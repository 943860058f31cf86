"""Map lateral (beyond the paper): the LRF matched to the map's buildings gives the robot's
offset from the route centre; the goal manager steers and slows by it."""

import math

import numpy as np
import pytest

from beobot_drake.messages import LaserScan, LocationEstimate, Odometry, RoadEstimate
from beobot_drake.navigation.goal_config import GoalManagerConfig
from beobot_drake.navigation.goal_manager import GoalManager, GoalState
from beobot_drake.navigation.map_lateral import MapLateral, MapLateralMatcher
from beobot_drake.navigation.map_lateral_config import (
    MapLateralConfig,
    validate_map_lateral_config,
)
from beobot_drake.sensors.lrf_model import LrfModel
from beobot_drake.sensors.sensor_config import LrfConfig

LRF = LrfConfig()
NO_PEOPLE = np.zeros((0, 3))


def _scan(world, xy, yaw, rng, extra_circles=NO_PEOPLE, mount_x=0.30) -> LaserScan:
    """A simulated LRF scan (the station's model) from the robot pose."""
    boxes, circles = world.campus.footprint_arrays()
    model = LrfModel(LRF)
    origin = np.asarray(xy) + mount_x * np.array([math.cos(yaw), math.sin(yaw)])
    ranges = model.scan(origin, yaw, boxes[:, :5], np.vstack([circles[:, :3], extra_circles]),
                        rng)
    return LaserScan(0.0, model.angle_min, model.angle_increment, ranges, LRF.range_min,
                     LRF.range_max)


def _offset_pose(route, s, d):
    (x, y), h = route.point_at(s)
    return np.array([x - d * math.sin(h), y + d * math.cos(h)]), float(h), (float(x), float(y))


@pytest.mark.parametrize("route_name", ["LIBR", "PROF", "ATHL"])
def test_recovers_the_offset_from_the_route_centre(world, route_name) -> None:
    route = world.route(route_name)
    matcher = MapLateralMatcher(world.campus.building_boxes(), MapLateralConfig())
    rng = np.random.default_rng(3)
    errors, valid = [], 0
    stations = np.linspace(15.0, route.length - 15.0, 8)
    for s in stations:
        for d in (-3.0, 0.0, 2.0):
            pos, h, centre = _offset_pose(route, s, d)
            yaw = h + rng.normal(0.0, 0.03)
            est = matcher.estimate(_scan(world, pos, yaw, rng), yaw + rng.normal(0.0, 0.01),
                                   centre, h)
            if est.valid:
                valid += 1
                errors.append(abs(est.lateral - d))
    assert valid >= 0.85 * 3 * len(stations)
    assert np.median(errors) <= 0.15 and max(errors) <= 0.5


def test_people_in_front_of_the_walls_do_not_move_the_estimate(world) -> None:
    route = world.route("LIBR")
    pos, h, centre = _offset_pose(route, 60.0, -2.5)
    rng = np.random.default_rng(4)
    # A dozen people around the robot, 1.5-6 m away.
    ang = rng.uniform(-math.pi, math.pi, 12)
    dist = rng.uniform(1.5, 6.0, 12)
    people = np.stack([pos[0] + dist * np.cos(ang), pos[1] + dist * np.sin(ang),
                       np.full(12, 0.25)], axis=1)
    matcher = MapLateralMatcher(world.campus.building_boxes(), MapLateralConfig())
    est = matcher.estimate(_scan(world, pos, h, rng, people), h, centre, h)
    assert est.valid and est.lateral == pytest.approx(-2.5, abs=0.2)


def test_no_buildings_in_range_is_no_estimate(world) -> None:
    route = world.route("ATHL")
    pos, h, centre = _offset_pose(route, 50.0, 0.0)
    rng = np.random.default_rng(5)
    matcher = MapLateralMatcher(np.zeros((0, 5)), MapLateralConfig())
    est = matcher.estimate(_scan(world, pos, h, rng), h, centre, h)
    assert not est.valid and math.isnan(est.lateral)
    # A blind laser (every beam invalid) is no estimate either.
    blind = LaserScan(0.0, -2.0, 0.004, np.full(1081, np.nan), 0.1, 30.0)
    full = MapLateralMatcher(world.campus.building_boxes(), MapLateralConfig())
    assert not full.estimate(blind, h, centre, h).valid


@pytest.mark.parametrize(("field", "value"), [("tolerance_m", 0.0), ("beam_stride", 0),
                                              ("min_margin", -1.0)])
def test_bad_config_names_the_dotted_key(field, value) -> None:
    with pytest.raises(ValueError, match=f"navigation.map_lateral.{field}"):
        validate_map_lateral_config(MapLateralConfig(**{field: value}))


def _loc(route, s):
    (x, y), _ = route.point_at(s)
    k, frac = route.segment_at(s)
    return LocationEstimate(0.0, k, frac, s, float(x), float(y), 0.5, True)


def _odo(h):
    return Odometry(0.0, h, 0.0, 0.0, 0.0, 0.8, 0.0)


def test_goal_manager_steers_and_centres_the_corridor_by_the_map_lateral(world) -> None:
    route = world.route("ATHL")
    gm, cfg = GoalManager(route, GoalManagerConfig()), GoalManagerConfig()
    h = route.point_at(20.0)[1]
    # The road lines' lock says centred (lateral 0); the map says 2 m left of the centre.
    road = RoadEstimate(0.9, h, h, 0.0, True)
    lateral = MapLateral(0.9, 2.0, 0.0, 60, 20.0, True)
    _, goal = gm.step(GoalState(), 1.0, location=_loc(route, 20.0), road=road,
                      odometry=_odo(h), imu_heading=None, map_lateral=lateral)
    half = 0.5 * float(route.width_at(20.0)) - cfg.corridor_margin_m
    assert goal.mode == "road" and goal.corridor == pytest.approx((-2.0, half))
    assert goal.goal[1] == pytest.approx(-2.0, abs=1e-6)  # Eq. 7: steer 2 m right
    assert goal.speed == pytest.approx(cfg.cruise_speed)
    # Without it (or stale, or invalid) the road lines' lock decides, as in the paper.
    for est in (None, MapLateral(0.0, 2.0, 0.0, 60, 20.0, True),
                MapLateral(0.9, 2.0, 0.0, 5, 0.0, False)):
        _, goal = gm.step(GoalState(), 1.5, location=_loc(route, 20.0), road=road,
                          odometry=_odo(h), imu_heading=None, map_lateral=est)
        assert goal.goal[1] == pytest.approx(0.0, abs=1e-6)
        assert goal.corridor == pytest.approx((0.0, half))


def test_off_the_road_or_lost_the_robot_slows_down(world) -> None:
    route = world.route("ATHL")
    cfg = GoalManagerConfig()
    gm = GoalManager(route, cfg)
    h = route.point_at(20.0)[1]
    outside = 0.5 * float(route.width_at(20.0)) + 0.5
    _, goal = gm.step(GoalState(), 1.0, location=_loc(route, 20.0), road=None,
                      odometry=_odo(h), imu_heading=None,
                      map_lateral=MapLateral(0.9, -outside, 0.0, 60, 20.0, True))
    assert goal.mode == "route" and goal.speed == pytest.approx(cfg.off_road_speed)
    assert goal.corridor is not None and goal.corridor[0] == pytest.approx(outside)
    # Neither road nor location: holding a heading blind, at lost_speed.
    _, goal = gm.step(GoalState(), 0.0, location=None, road=None, odometry=None,
                      imu_heading=1.0)
    assert goal.mode == "heading_hold" and goal.speed == pytest.approx(cfg.lost_speed)
