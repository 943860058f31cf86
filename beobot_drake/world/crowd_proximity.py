"""Side log of the people near the robot after each crowd step (issue 12 crowd metrics).

The crowd-navigation metrics of social-navigation benchmarks (closest
approach, time near a person) need the people around the robot over the
whole run. ``CrowdModel.step`` already has the robot pose and the new crowd,
so it appends here: the body-frame positions (x forward, y left, REP-103) of
the active people within ``NEAR_M`` of the robot centre. Never read back by
the simulation; ``analysis/crowd_metrics.py`` turns it into metrics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# People farther than this from the robot centre are not logged.
NEAR_M = 4.0


@dataclass
class CrowdProximityLog:
    """(time, step dt, (K, 2) body-frame positions of the people within ``near_m``)."""

    near_m: float = NEAR_M
    times: list[float] = field(default_factory=list)
    dts: list[float] = field(default_factory=list)
    people: list[np.ndarray] = field(default_factory=list)

    def observe(self, t: float, dt: float, robot_xy: np.ndarray, robot_yaw: float,
                people_xy: np.ndarray) -> None:
        """Log the people of ``people_xy`` (world (P, 2)) near the robot at ``t``."""
        d = np.asarray(people_xy, dtype=float).reshape(-1, 2) - np.asarray(robot_xy, float)
        near = d[np.hypot(d[:, 0], d[:, 1]) < self.near_m]
        c, s = math.cos(robot_yaw), math.sin(robot_yaw)
        body = np.column_stack([c * near[:, 0] + s * near[:, 1],
                                -s * near[:, 0] + c * near[:, 1]])
        self.times.append(float(t))
        self.dts.append(float(dt))
        self.people.append(body)
