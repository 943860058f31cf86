"""The kidnap fault: the robot carried along its route, unseen by its odometry (issue 14).

A kidnapped robot (MCL's classic test, §3.1) is picked up and set down
``distance`` metres further along the route (back for a negative distance),
at rest, with the same lateral offset from the route centre and the same
heading relative to the road. The wheels do not turn, so the encoders and
the fused odometry see nothing; only localization can notice.
"""

from __future__ import annotations

import math

from beobot_drake.world.topological_map import Route


def kidnap_pose(route: Route, x: float, y: float, yaw: float,
                distance: float) -> tuple[float, float, float]:
    """(x, y, yaw) after carrying the robot at (x, y, yaw) ``distance`` m along ``route``."""
    s, lateral = (float(v) for v in route.project([x, y])[:2])
    _, road_heading = route.point_at(s)
    target = min(max(s + distance, 0.0), route.length)
    (tx, ty), heading = route.point_at(target)
    left = (-math.sin(heading), math.cos(heading))
    return (float(tx) + lateral * left[0], float(ty) + lateral * left[1],
            float(heading) + math.remainder(yaw - float(road_heading), 2.0 * math.pi))
