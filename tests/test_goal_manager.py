"""Goal manager (§3.2.3, last part): canonical goal, turns, stop, degraded modes."""

import math

import pytest

from beobot_drake.messages import LocationEstimate, Odometry, RoadEstimate
from beobot_drake.navigation.goal_config import GoalManagerConfig
from beobot_drake.navigation.goal_manager import GoalManager, GoalState
from beobot_drake.world.topological_map import wrap_angle


@pytest.fixture(scope="module")
def route(world):
    return world.route("ATHL")


def _loc(route, s):
    (x, y), _ = route.point_at(s)
    k, frac = route.segment_at(s)
    return LocationEstimate(0.0, k, frac, s, float(x), float(y), 0.0, True)


def _odo(heading):
    return Odometry(0.0, heading, 0.0, 0.0, 0.0, 0.5, 0.0)


def _road(direction, lateral=0.0):
    return RoadEstimate(0.0, direction - math.atan(lateral / 7.2), direction, lateral, True)


def test_canonical_goal_straight_ahead_and_steers_back_to_centre(route) -> None:
    gm = GoalManager(route, GoalManagerConfig())
    h = route.point_at(20.0)[1]
    st, goal = gm.step(GoalState(), 0.0, location=_loc(route, 20.0), road=_road(h),
                       odometry=_odo(h), imu_heading=None)
    assert goal.goal == pytest.approx((7.2, 0.0), abs=1e-9)
    assert goal.map_heading == pytest.approx(h) and not goal.stop and goal.mode == "road"
    # Robot 1 m left of the centre: the goal moves right (negative l) by that metre.
    _, goal = gm.step(st, 0.05, location=_loc(route, 20.0), road=_road(h, lateral=1.0),
                      odometry=_odo(h), imu_heading=None)
    assert goal.goal[1] == pytest.approx(-1.0, abs=1e-6)


def test_turn_at_intersection_then_map_rotates(route) -> None:
    gm = GoalManager(route, GoalManagerConfig())
    turn = gm.turns[0]
    h_in = turn.in_heading
    st, goal = gm.step(GoalState(), 0.0, location=_loc(route, turn.s - 10.0), road=_road(h_in),
                       odometry=_odo(h_in), imu_heading=None)
    assert not goal.turning
    st, goal = gm.step(st, 0.1, location=_loc(route, turn.s - 0.5), road=_road(h_in),
                       odometry=_odo(h_in), imu_heading=None)
    assert goal.turning and goal.map_heading == pytest.approx(h_in)
    direction = math.atan2(goal.goal[1], goal.goal[0])
    assert direction == pytest.approx(turn.turn_angle, abs=1e-6)
    # Heading now aligned with the outgoing edge: the turn ends and the map rotates.
    st, goal = gm.step(st, 2.0, location=_loc(route, turn.s + 0.5), road=None,
                       odometry=_odo(h_in + turn.turn_angle), imu_heading=None)
    assert not goal.turning and st.next_turn == 1
    assert abs(wrap_angle(goal.map_heading - turn.out_heading)) < math.radians(1.0)
    assert goal.goal == pytest.approx((7.2, 0.0), abs=0.05)


def test_turn_done_before_the_estimate_reaches_the_node_keeps_the_new_heading(route) -> None:
    # The heading reaches the outgoing edge while MCL still puts the robot 0.7 m
    # before the node, and the road filter still reports the old road: the map
    # must stay on the new edge, not realign to the route direction at the estimate.
    gm = GoalManager(route, GoalManagerConfig())
    turn = gm.turns[0]
    h_in, h_out = turn.in_heading, turn.in_heading + turn.turn_angle
    st, _ = gm.step(GoalState(), 0.0, location=_loc(route, turn.s - 10.0), road=_road(h_in),
                    odometry=_odo(h_in), imu_heading=None)
    st, goal = gm.step(st, 0.1, location=_loc(route, turn.s - 0.9), road=_road(h_in),
                       odometry=_odo(h_in), imu_heading=None)
    assert goal.turning
    for k, s in enumerate((turn.s - 0.7, turn.s - 0.6, turn.s - 0.5)):
        st, goal = gm.step(st, 2.0 + 0.05 * k, location=_loc(route, s), road=_road(h_in),
                           odometry=_odo(h_out), imu_heading=None)
        assert not goal.turning and st.next_turn == 1
        assert abs(wrap_angle(goal.map_heading - turn.out_heading)) < math.radians(1.0)


def test_stops_at_destination(route) -> None:
    gm = GoalManager(route, GoalManagerConfig())
    h = route.point_at(route.length)[1]
    st, goal = gm.step(GoalState(next_turn=len(gm.turns)), 0.0,
                       location=_loc(route, route.length - 1.2), road=_road(h),
                       odometry=_odo(h), imu_heading=None)
    assert not goal.stop and goal.goal[0] == pytest.approx(1.2) and goal.speed < 0.85
    st, goal = gm.step(st, 1.0, location=_loc(route, route.length - 0.1), road=_road(h),
                       odometry=_odo(h), imu_heading=None)
    assert goal.stop and goal.speed == 0.0
    # Once stopped it stays stopped even if the location wobbles back.
    _, goal = gm.step(st, 1.1, location=_loc(route, route.length - 1.0), road=_road(h),
                      odometry=_odo(h), imu_heading=None)
    assert goal.stop


def test_degraded_modes(route) -> None:
    gm = GoalManager(route, GoalManagerConfig())
    h = route.point_at(20.0)[1]
    # No localization: keep to the road; no stop even at the route's length.
    _, goal = gm.step(GoalState(), 0.0, location=None, road=_road(h + 0.05), odometry=_odo(h),
                      imu_heading=None)
    assert goal.mode == "road" and not goal.stop
    # Neither: hold the heading the robot had when the system started.
    st, goal = gm.step(GoalState(), 0.0, location=None, road=None, odometry=None,
                       imu_heading=1.0)
    assert goal.mode == "heading_hold" and goal.goal == pytest.approx((7.2, 0.0))
    _, goal = gm.step(st, 1.0, location=None, road=None, odometry=None, imu_heading=1.3)
    assert st.hold_heading == 1.0 and goal.goal[1] == pytest.approx(0.0, abs=1e-9)
    # No heading at all: no goal.
    assert gm.step(GoalState(), 0.0, location=None, road=None, odometry=None,
                   imu_heading=None)[1] is None


def test_stale_road_estimate_after_turn_is_ignored(route) -> None:
    gm = GoalManager(route, GoalManagerConfig())
    h = route.point_at(20.0)[1]
    st, _ = gm.step(GoalState(), 0.0, location=_loc(route, 20.0), road=_road(h),
                    odometry=_odo(h), imu_heading=None)
    _, goal = gm.step(st, 0.1, location=_loc(route, 20.0), road=_road(h + math.radians(80)),
                      odometry=_odo(h), imu_heading=None)
    assert goal.mode == "route" and goal.map_heading == pytest.approx(h)


def test_a_road_estimate_that_misses_a_small_bend_is_not_followed(world) -> None:
    # PROF bends by -15 deg at s = 405 m (below min_turn_rad, so no turn). Past
    # the bend a road estimate still on the old direction (a plaza's paving, as
    # in the high-crowd PROF run) would lead the robot off the road: the map's
    # direction is followed instead. Road estimates that agree are followed.
    prof = world.route("PROF")
    h_old, h_new = prof.point_at(400.0)[1], prof.point_at(410.0)[1]
    assert abs(math.degrees(wrap_angle(h_new - h_old))) == pytest.approx(15.0, abs=1.0)
    gm = GoalManager(prof, GoalManagerConfig())
    st, goal = gm.step(GoalState(next_turn=3), 0.0, location=_loc(prof, 395.0),
                       road=_road(h_old), odometry=_odo(h_old), imu_heading=None)
    assert goal.mode == "road"
    # Just before the bend the old direction is still the road's: followed.
    st, goal = gm.step(st, 0.1, location=_loc(prof, 404.0), road=_road(h_old, lateral=0.5),
                       odometry=_odo(h_old), imu_heading=None)
    assert goal.mode == "road"
    past = _loc(prof, 412.0)
    _, goal = gm.step(st, 0.2, location=past, road=_road(h_old, lateral=0.5),
                      odometry=_odo(h_old), imu_heading=None)
    assert goal.mode == "route"
    direction = goal.map_heading + math.atan2(goal.goal[1], goal.goal[0])
    assert abs(wrap_angle(direction - h_new)) < math.radians(1.0)
    _, goal = gm.step(st, 0.2, location=past, road=_road(h_new + math.radians(3.0)),
                      odometry=_odo(h_old), imu_heading=None)
    assert goal.mode == "road"
    # map_agree_rad = 0 is §3.2.3 as written: the road estimate is followed.
    paper = GoalManager(prof, GoalManagerConfig(map_agree_rad=0.0))
    _, goal = paper.step(st, 0.2, location=past, road=_road(h_old, lateral=0.5),
                         odometry=_odo(h_old), imu_heading=None)
    assert goal.mode == "road"


def test_road_guided_goal_carries_the_road_corridor(route) -> None:
    gm = GoalManager(route, GoalManagerConfig())
    h = route.point_at(20.0)[1]
    half = 0.5 * float(route.width_at(20.0)) - GoalManagerConfig().corridor_margin_m
    # Robot 1.2 m left of the centre: the corridor is centred 1.2 m to its right.
    _, goal = gm.step(GoalState(), 0.0, location=_loc(route, 20.0), road=_road(h, lateral=1.2),
                      odometry=_odo(h), imu_heading=None)
    assert goal.mode == "road" and goal.corridor == pytest.approx((-1.2, half))
    # Not localized (no road width) or not steering by the road: no corridor.
    _, goal = gm.step(GoalState(), 0.0, location=None, road=_road(h, lateral=1.2),
                      odometry=_odo(h), imu_heading=None)
    assert goal.corridor is None
    _, goal = gm.step(GoalState(), 0.0, location=_loc(route, 20.0), road=None,
                      odometry=_odo(h), imu_heading=None)
    assert goal.mode == "route" and goal.corridor is None
    off = GoalManager(route, GoalManagerConfig(road_corridor=False))
    _, goal = off.step(GoalState(), 0.0, location=_loc(route, 20.0), road=_road(h, 1.2),
                       odometry=_odo(h), imu_heading=None)
    assert goal.corridor is None


@pytest.mark.parametrize("field", ["map_agree_rad", "map_agree_behind_m", "corridor_margin_m"])
def test_bad_config_names_the_field(route, field) -> None:
    with pytest.raises(ValueError, match=f"navigation.goal.{field}.*-1.0"):
        GoalManager(route, GoalManagerConfig(**{field: -1.0}))


def test_stops_by_dead_reckoning_when_the_location_turns_invalid_near_the_goal(route) -> None:
    gm = GoalManager(route, GoalManagerConfig())
    h = route.point_at(route.length)[1]

    def odo(distance):
        return Odometry(0.0, h, distance, 0.0, 0.0, 0.5, 0.0)

    fix = _loc(route, route.length - 4.0)
    st, goal = gm.step(GoalState(next_turn=len(gm.turns)), 0.0, location=fix, road=_road(h),
                       odometry=odo(100.0), imu_heading=None)
    assert not goal.stop
    lost = LocationEstimate(1.0, fix.segment, fix.fraction, fix.s, fix.x, fix.y, 5.0, False)
    st, goal = gm.step(st, 2.0, location=lost, road=_road(h), odometry=odo(102.0),
                       imu_heading=None)
    assert not goal.stop  # 2 m to go
    st, goal = gm.step(st, 5.0, location=lost, road=_road(h), odometry=odo(103.9),
                       imu_heading=None)
    assert goal.stop  # 3.9 m driven of the 4 m: within the 0.3 m tolerance
    # Never localized: no stop, whatever the odometry says (§3.2.3 degraded mode).
    _, goal = gm.step(GoalState(next_turn=len(gm.turns)), 0.0, location=lost, road=_road(h),
                      odometry=odo(1e4), imu_heading=None)
    assert not goal.stop


def test_a_road_estimate_from_an_old_frame_is_not_followed(route) -> None:
    # A lost camera: road_heading keeps publishing the estimate of its last frame.
    gm, cfg = GoalManager(route, GoalManagerConfig()), GoalManagerConfig()
    h = route.point_at(20.0)[1]
    road = RoadEstimate(10.0, h + 0.1, h + 0.1, 0.0, True)
    _, fresh = gm.step(GoalState(), 10.5, location=_loc(route, 20.0), road=road,
                       odometry=_odo(h), imu_heading=None)
    _, old = gm.step(GoalState(), 10.0 + cfg.road_max_age_s + 0.1,
                     location=_loc(route, 20.0), road=road, odometry=_odo(h), imu_heading=None)
    assert fresh.mode == "road" and old.mode == "route"
