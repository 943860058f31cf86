"""The goal manager: intermediate goal, turns and the stop (§3.2.3, last part; §3.1).

It owns the topological path (the route: its endpoints and its edge list,
§3.1). Each step it places the intermediate goal in the local map:

- normally in the canonical straight-ahead position, 7.2 m up the map, in the
  direction of the road heading estimate θroad (Eq. 7), so road recognition
  steers the robot back to the road centre;
- at an intersection it starts a turn by the angle between the incoming and
  outgoing edges: the goal moves to the new direction, the robot turns, and
  once its heading is aligned the map heading is rotated so the goal is
  straight ahead again;
- at the destination it requests a stop;
- while it steers by the road and is localized, the goal carries the road
  as a corridor (the road estimate's centre, the map's road width) that the
  planner's A* prefers to stay in.

Beyond the paper, a valid map-lateral estimate (the LRF matched to the map's
buildings, ``map_lateral.py``) replaces the road lines' lateral lock: Eq. 7's
correction and the corridor's centre then come from the robot's offset from
the route centre, so a lock taken off the centre no longer carries the robot
along a parallel line (issue 17). It also keeps the corridor while the road
estimate is not followed. The robot slows to ``off_road_speed`` while that
offset puts it outside the road, and to ``lost_speed`` while it has neither
road nor location (holding a heading blind).

Degraded modes (§3.2.3, last paragraph): with no localization the robot keeps
to the road (no turns, no stop); with no road estimate either, it holds the
heading it had when the system started. While the location estimate is not
valid after having been, the stop uses the last valid location advanced by
the odometry since (a cloud that spread out near the destination would
otherwise drive the robot past it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from beobot_drake.messages import LocationEstimate, Odometry, RoadEstimate
from beobot_drake.navigation.goal_config import GoalManagerConfig
from beobot_drake.navigation.map_lateral import MapLateral
from beobot_drake.navigation.nav_goal import NavGoal
from beobot_drake.perception.road.road_heading import lateral_correction
from beobot_drake.world.topological_map import Intersection, Route, wrap_angle

# After a turn the road filter still reports the old road for ~2 s (its 100
# samples at 50 Hz); estimates this far from the map heading are stale (§3.2.1).
_STALE_ROAD_RAD = math.radians(30.0)
# A turn missed by more than this (e.g. a localization jump) is skipped.
_MISSED_TURN_M = 5.0
# After a turn the map's road direction is read at least this far past its node:
# the location estimate can still lag behind the node when the heading is done.
_PAST_TURN_M = 0.5


@dataclass(frozen=True)
class GoalState:
    """What the goal manager remembers between steps."""

    map_heading: float | None = None
    hold_heading: float | None = None
    next_turn: int = 0
    turn_target: float | None = None
    stopped: bool = False
    # Arc length of the last completed turn's node.
    turned_s: float = -math.inf
    # The last valid location's arc length and the odometry distance then.
    fix_s: float = math.nan
    fix_distance: float = math.nan


class GoalManager:
    """Turns the route, the location and the road estimate into ``NavGoal`` values."""

    def __init__(self, route: Route, config: GoalManagerConfig) -> None:
        for name in ("map_agree_rad", "map_agree_behind_m", "corridor_margin_m"):
            value = getattr(config, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"navigation.goal.{name}: must be a finite number >= 0, "
                                 f"got {value!r}")
        self.route = route
        self.config = config
        self.turns: tuple[Intersection, ...] = tuple(
            i for i in route.intersections if abs(i.turn_angle) >= config.min_turn_rad)

    def step(self, state: GoalState, t: float, *, location: LocationEstimate | None,
             road: RoadEstimate | None, odometry: Odometry | None,
             imu_heading: float | None,
             map_lateral: MapLateral | None = None) -> tuple[GoalState, NavGoal | None]:
        """One update; returns the new state and the goal (None while no heading is known)."""
        heading = odometry.heading if odometry is not None else imu_heading
        if heading is None:
            return state, None
        cfg = self.config
        loc = location if location is not None and location.valid else None
        if state.map_heading is None:
            start_dir = self._road_direction(road, loc, heading, None)
            state = replace(state, map_heading=start_dir, hold_heading=heading)
        if loc is not None and odometry is not None:
            state = replace(state, fix_s=loc.s, fix_distance=odometry.distance)
        if self._reached_goal(loc, odometry, state):
            state = replace(state, stopped=True)
        if state.stopped:
            return state, self._goal(t, state.map_heading, 0.0, 0.0, stop=True, mode="route")

        if loc is not None and state.turn_target is None:
            state = self._maybe_start_turn(state, loc.s)
        if state.turn_target is not None:
            if abs(wrap_angle(heading - state.turn_target)) < cfg.turn_done_rad:
                # Turn complete: rotate the local map so the goal is straight ahead.
                state = replace(state, map_heading=state.turn_target, turn_target=None,
                                next_turn=state.next_turn + 1,
                                turned_s=self.turns[state.next_turn].s)
            else:
                return state, self._goal(t, state.map_heading, state.turn_target,
                                         cfg.turn_speed, turning=True, mode="route")

        usable_road = road if self._road_ok(road, state, loc, t) else None
        road_dir = self._road_direction(usable_road, loc, None, state.map_heading,
                                        state.turned_s)
        if abs(wrap_angle(road_dir - state.map_heading)) > cfg.realign_rad:
            state = replace(state, map_heading=road_dir)
        lateral = self._map_lateral(map_lateral, t, loc)
        if usable_road is not None:
            desired, mode = usable_road.heading, "road"
            if lateral is not None:
                desired = lateral_correction(usable_road.road_direction, lateral,
                                             cfg.goal_distance_m)
        elif loc is not None:
            desired, mode = road_dir, "route"
            if lateral is not None:
                desired = lateral_correction(road_dir, lateral, cfg.goal_distance_m)
        else:
            desired, mode = state.hold_heading, "heading_hold"
        speed = cfg.cruise_speed if mode != "heading_hold" else min(cfg.cruise_speed,
                                                                     cfg.lost_speed)
        distance = cfg.goal_distance_m
        corridor = None
        if loc is not None:
            remaining = self.route.length - loc.s
            distance = float(np.clip(remaining, cfg.stop_tolerance_m, distance))
            speed = min(speed, max(0.2, 0.5 * remaining))
            road_half = 0.5 * float(self.route.width_at(loc.s))
            if lateral is not None and abs(lateral) > road_half:
                speed = min(speed, cfg.off_road_speed)
            centre = (-lateral if lateral is not None
                      else -float(usable_road.lateral) if mode == "road" else None)
            half = road_half - cfg.corridor_margin_m
            if cfg.road_corridor and centre is not None and half > 0.0:
                corridor = (centre, half)
        return state, self._goal(t, state.map_heading, desired, speed, distance=distance,
                                 mode=mode, corridor=corridor)

    def _map_lateral(self, estimate: MapLateral | None, t: float,
                     loc: LocationEstimate | None) -> float | None:
        """The map-lateral offset (m, + left of the route centre) if valid, fresh and
        localized; else None."""
        if estimate is None or loc is None or not estimate.valid:
            return None
        if not t - estimate.stamp <= self.config.map_lateral_max_age_s:
            return None
        return float(estimate.lateral)

    def _reached_goal(self, loc: LocationEstimate | None, odometry: Odometry | None,
                      state: GoalState) -> bool:
        """The location, or while it is not valid the last valid one advanced by the
        odometry since, is within ``stop_tolerance_m`` of the destination."""
        if loc is not None:
            s = loc.s
        elif odometry is not None and math.isfinite(state.fix_s):
            s = state.fix_s + odometry.distance - state.fix_distance
        else:
            return False
        return s >= self.route.length - self.config.stop_tolerance_m

    def _maybe_start_turn(self, state: GoalState, s: float) -> GoalState:
        idx = state.next_turn
        while idx < len(self.turns) and s > self.turns[idx].s + _MISSED_TURN_M:
            idx += 1
        state = replace(state, next_turn=idx)
        if idx < len(self.turns) and s >= self.turns[idx].s - self.config.turn_lead_m:
            target = float(wrap_angle(state.map_heading + self.turns[idx].turn_angle))
            state = replace(state, turn_target=target)
        return state

    def _road_ok(self, road: RoadEstimate | None, state: GoalState,
                 loc: LocationEstimate | None, t: float) -> bool:
        """A valid road estimate from a frame at most ``road_max_age_s`` old, not stale
        after a turn and, while localized, agreeing with the map's direction near the
        location."""
        return (road is not None and road.valid
                and t - road.stamp <= self.config.road_max_age_s
                and abs(wrap_angle(road.road_direction - state.map_heading)) < _STALE_ROAD_RAD
                and (loc is None or self._agrees_with_map(road, loc.s, state.turned_s)))

    def _agrees_with_map(self, road: RoadEstimate, s: float, turned_s: float) -> bool:
        """The road direction is within ``map_agree_rad`` of the route near ``s``."""
        cfg = self.config
        if cfg.map_agree_rad <= 0.0:
            return True
        start = max(s - cfg.map_agree_behind_m, turned_s + _PAST_TURN_M)
        stop = max(start, s + cfg.goal_distance_m)
        ss = np.clip(np.linspace(start, stop, 16), 0.0, self.route.length)
        off = np.abs(wrap_angle(road.road_direction - self.route.point_at(ss)[1]))
        return bool(np.min(off) <= cfg.map_agree_rad)

    def _road_direction(self, road: RoadEstimate | None, loc: LocationEstimate | None,
                        heading: float | None, fallback: float | None,
                        turned_s: float = -math.inf) -> float:
        """The road's direction: road recognition first, else the map at the location
        (but never before the node of the turn just completed)."""
        if road is not None and road.valid:
            return float(road.road_direction)
        if loc is not None:
            return float(self.route.point_at(max(loc.s, turned_s + _PAST_TURN_M))[1])
        return float(heading if heading is not None else fallback)

    def _goal(self, t: float, map_heading: float, direction: float, speed: float, *,
              distance: float | None = None, stop: bool = False, turning: bool = False,
              mode: str, corridor: tuple[float, float] | None = None) -> NavGoal:
        """The goal ``distance`` ahead in ``direction``, in the map metric frame."""
        d = self.config.goal_distance_m if distance is None else distance
        phi = float(wrap_angle(direction - map_heading))
        if turning or abs(phi) >= math.pi / 4:
            f, lat = d * math.cos(phi), d * math.sin(phi)
        else:
            # Canonical straight-ahead row, shifted sideways toward the direction.
            f = d
            lat = float(np.clip(d * math.tan(phi), -self.config.map_half_width_m,
                                self.config.map_half_width_m))
        return NavGoal(stamp=t, map_heading=float(map_heading), goal=(f, lat),
                       speed=float(speed), stop=stop, turning=turning, mode=mode,
                       corridor=corridor)
