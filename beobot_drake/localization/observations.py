"""Where a landmark match puts the robot along the route (§3.1, Eq. 4).

The vision front end's messages to MCL (``SegmentLikelihood``,
``LandmarkMatch``) are in ``messages.py``.
"""

from __future__ import annotations

import numpy as np

from beobot_drake.messages import LandmarkMatch
from beobot_drake.world.topological_map import Route


def match_arc_length(route: Route, match: LandmarkMatch) -> float | None:
    """Route arc length where ``match`` puts the robot when it is published, or None.

    The landmark's recording position projected onto the route (kept within
    its segment) plus the match's offset (§3.1). None when the landmark's
    segment is not on ``route``.
    """
    if match.segment_id not in route.segments:
        return None
    k = route.segments.index(match.segment_id)
    s, _, _, _ = route.project(np.array([match.x, match.y]))
    s = min(max(float(s), route.segment_s[k]), route.segment_s[k + 1])
    return float(np.clip(s + match.offset_m, 0.0, route.length))
