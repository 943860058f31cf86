"""Oracle baselines: road heading and route location read from the simulator's truth.

Explicitly named, non-default modes (``--oracle road,location``) that let the
planner be tested alone, before or against road recognition (§3.2.1) and
vision localization (§3.1). A run that uses one says so in its summary.
"""

from __future__ import annotations

import math

from beobot_drake.messages import GroundTruth, LocationEstimate, RoadEstimate
from beobot_drake.world.topological_map import Route

# The oracle modes a scenario may name (``oracles: [road, location]``).
ORACLES = ("road", "location")


def oracle_road(route: Route, truth: GroundTruth, long_g_m: float) -> RoadEstimate:
    """The road estimate a perfect road recognizer would give (§3.2.1, Eq. 7).

    ``long_g_m`` is Eq. 7's long(g), the road config's ``heading.long_g_m``: the
    lateral correction aims at the road centre that far ahead.
    """
    s, lateral, _, _ = route.project([truth.x, truth.y])
    direction = route.point_at(s)[1]
    return RoadEstimate(stamp=truth.stamp, heading=direction - math.atan(lateral / long_g_m),
                        road_direction=direction, lateral=lateral, valid=True, confidence=1.0)


def oracle_location(route: Route, truth: GroundTruth) -> LocationEstimate:
    """The location a perfect localizer would give on the route (§3.1)."""
    s, _, k, frac = route.project([truth.x, truth.y])
    return LocationEstimate(stamp=truth.stamp, segment=k, fraction=frac, s=s, x=truth.x,
                            y=truth.y, spread=0.0, valid=True)
