"""Goal manager parameters (§3.2.3, last part). No ``from __future__``: yaml_load_typed."""

import math
from dataclasses import dataclass, field

from beobot_drake.timing_config import Timing, periodic


@dataclass
class GoalManagerConfig:
    """Where the intermediate goal goes and when turns start.

    ``goal_distance_m`` is the canonical straight-ahead goal: the top of the
    local map, 48 rows of 15 cm = 7.2 m ahead, the same long(g) as Eq. 7.
    A turn starts ``turn_lead_m`` before the intersection centre and ends when
    the robot heading is within ``turn_done_rad`` of the new direction (§3.2.3:
    "usually in less than 2 s"). Turns smaller than ``min_turn_rad`` and slow
    bends are absorbed by re-aligning the map once the road direction differs
    from the map heading by more than ``realign_rad``.

    While localized, a road estimate whose road direction is more than
    ``map_agree_rad`` from every direction the route takes between
    ``map_agree_behind_m`` behind and ``goal_distance_m`` ahead of the
    location is not followed (the goal follows the map's direction instead):
    road recognition that locks onto a plaza's paving or a parallel path
    would otherwise lead the robot off a road that bends below
    ``min_turn_rad``. 0 disables the check (§3.2.3 as written).
    """

    goal_distance_m: float = 7.2
    cruise_speed: float = 0.85
    turn_speed: float = 0.45
    turn_lead_m: float = 1.0
    turn_done_rad: float = math.radians(10.0)
    min_turn_rad: float = math.radians(25.0)
    realign_rad: float = math.radians(8.0)
    map_agree_rad: float = math.radians(6.0)
    map_agree_behind_m: float = 3.0
    # While steering by the road and localized, the goal carries the road as a
    # corridor (NavGoal.corridor): centred where the road estimate puts the
    # centre, as wide as the map's road width there less corridor_margin_m on
    # each side. False sends none (§3.2.3 as written).
    road_corridor: bool = True
    corridor_margin_m: float = 0.5
    stop_tolerance_m: float = 0.3
    # Beyond the paper (goal_manager.py): a map-lateral estimate older than
    # this is not used; the speed caps while the robot is off the road by the
    # map-lateral offset, and while it holds a heading with neither road nor
    # location (a robot that knows neither must not drive at cruise speed).
    map_lateral_max_age_s: float = 1.0
    # A road estimate whose newest frame is older than this is not followed: the
    # road module keeps publishing its last estimate when the camera is lost
    # (§3.2.3, end: without road recognition the robot goes by the map).
    road_max_age_s: float = 1.0
    off_road_speed: float = 0.5
    lost_speed: float = 0.4
    map_half_width_m: float = 4.8
    timing: Timing = field(default_factory=lambda: periodic(20.0, offset=0.002))
