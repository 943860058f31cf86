"""What the vision front end tells MCL (§3.1, Eqs. 1 and 4)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from beobot_drake.messages import Immutable
from beobot_drake.world.topological_map import Route


@dataclass(frozen=True)
class SegmentLikelihood(Immutable):
    """Gist segment classifier output (§3.1, Eq. 1).

    ``probs[i]`` is the likelihood that the frame acquired at ``stamp`` shows
    topological-map segment ``segment_ids[i]`` (graph segment ids, not route
    indices); the values sum to 1.
    """

    stamp: float
    segment_ids: tuple[str, ...]
    probs: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class LandmarkMatch(Immutable):
    """A salient-region landmark match (§3.1, Eqs. 2-4).

    ``stamp`` is the acquisition time of the query frame. ``x``, ``y`` is where
    the robot stood when the matched landmark was recorded (training drive)
    and ``segment_id`` its graph segment; ``offset_m`` is how far ahead of
    that spot the robot is when the match is published, to be added along
    the direction of travel (§3.1): the view offset measured from the SIFT
    scale change plus the odometry distance travelled while matching. ``score`` is the match quality
    (sfSim x sfProx, Eqs. 2-3).
    """

    stamp: float
    landmark_id: int
    segment_id: str
    x: float
    y: float
    offset_m: float
    score: float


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
