"""What the crowd looks like at one instant (DESIGN.md "World").

The crowd source system publishes this; the LRF ray cast and the collision
attribution read it, so the renderer, the LRF and the ground truth all see the
same people (one geometry source).
"""

from dataclasses import dataclass, field

import numpy as np

from beobot_drake.messages import Immutable


@dataclass(frozen=True)
class CrowdSnapshot(Immutable):
    """Active pedestrians as circles and service vehicles as oriented boxes.

    ``people``: (P, 3) rows of (x, y, radius); ``people_vel``: (P, 2).
    ``vehicles``: (V, 5) rows of (cx, cy, yaw, half_length, half_width);
    ``vehicles_vel``: (V, 2). Only active members are listed.
    """

    stamp: float
    people: np.ndarray = field(repr=False)
    people_vel: np.ndarray = field(repr=False)
    vehicles: np.ndarray = field(repr=False)
    vehicles_vel: np.ndarray = field(repr=False)

    @staticmethod
    def empty(stamp: float = 0.0) -> "CrowdSnapshot":
        return CrowdSnapshot(stamp, np.zeros((0, 3)), np.zeros((0, 2)),
                             np.zeros((0, 5)), np.zeros((0, 2)))
