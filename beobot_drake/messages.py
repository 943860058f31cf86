"""Station <-> brain messages (DESIGN.md "Station and brain ports").

Small frozen dataclasses carried in ``Value[object]`` ports; their arrays are
made read-only so a value can be shared instead of deep-copied. ``stamp`` is
always the acquisition time of the sensor data the value comes from, not the
time it was published (§3.1 odometry offset, §3.2.1 forward projection both
rely on it). Messages never hold histories: Drake deep-copies abstract state on
every event.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

IMAGE_HEIGHT = 240
IMAGE_WIDTH = 320


class Immutable:
    """Frozen message whose arrays are read-only, so Drake's deep copies can share it.

    Drake deep-copies ``Value[object]`` state two to four times per event
    (DESIGN.md "Speed"); for a value nobody can modify, the copy is the value.
    """

    def __post_init__(self) -> None:
        for v in vars(self).values():
            if isinstance(v, np.ndarray):
                v.flags.writeable = False

    def __copy__(self):
        return self

    def __deepcopy__(self, memo: dict):
        return self


@dataclass(frozen=True)
class Image(Immutable):
    """Camera frame: ``rgb`` is uint8 (240, 320, 3) (§4: 320x240 camera)."""

    stamp: float
    rgb: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class LaserScan(Immutable):
    """Planar laser scan, REP-103 angles (counter-clockwise from x forward)."""

    stamp: float
    angle_min: float
    angle_increment: float
    ranges: np.ndarray = field(repr=False)
    range_min: float
    range_max: float

    def angles(self) -> np.ndarray:
        """Beam angles in radians, one per range."""
        return self.angle_min + self.angle_increment * np.arange(len(self.ranges))


@dataclass(frozen=True)
class ImuReading(Immutable):
    """Compass heading (rad, yaw CCW from world x), gyro yaw rate, accel (3,)."""

    stamp: float
    heading: float
    yaw_rate: float
    accel: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class EncoderReading(Immutable):
    """Cumulative wheel encoder ticks, read when the consumer runs (§3.1)."""

    stamp: float
    left_ticks: int
    right_ticks: int


@dataclass(frozen=True)
class MotorCommand(Immutable):
    """Body-frame forward speed (m/s) and yaw rate (rad/s)."""

    stamp: float
    v: float
    omega: float


@dataclass(frozen=True)
class GroundTruth(Immutable):
    """Sim-only robot pose and velocity, for evaluation; never wired to the brain."""

    stamp: float
    x: float
    y: float
    yaw: float
    v: float
    omega: float


@dataclass(frozen=True)
class Odometry(Immutable):
    """Fused odometry (§3.1): absolute heading and distance travelled.

    ``heading`` is the filtered absolute heading θ (rad, world frame, from the
    compass and gyro); ``distance`` is the cumulative path length d (m);
    ``x``, ``y`` the dead-reckoned position in the odometry frame (start at
    0, 0); ``v``, ``omega`` the current speed and yaw rate estimates.
    """

    stamp: float
    heading: float
    distance: float
    x: float
    y: float
    v: float
    omega: float


@dataclass(frozen=True)
class RoadEstimate(Immutable):
    """Road heading estimate (§3.2.1, Eq. 7).

    ``heading`` is the absolute heading (rad, world frame) the robot should
    drive to stay on the road; ``road_direction`` the absolute direction of the
    road itself (θψ plus the VP offset); ``lateral`` the robot's lateral offset
    from the locked road position (m, positive = robot left of it); ``valid``
    False while the histogram filter has no stable estimate.
    """

    stamp: float
    heading: float
    road_direction: float
    lateral: float
    valid: bool
    confidence: float = 0.0


@dataclass(frozen=True)
class LocationEstimate(Immutable):
    """MCL location on the topological map (§3.1).

    ``segment`` is the route segment index k and ``fraction`` the fraction l
    along it; ``s`` the arc length along the route (m); ``x``, ``y`` the map
    position; ``spread`` the particle spread (m); ``valid`` False before the
    filter has converged.
    """

    stamp: float
    segment: int
    fraction: float
    s: float
    x: float
    y: float
    spread: float
    valid: bool


@dataclass(frozen=True)
class SegmentLikelihood(Immutable):
    """Gist segment classifier output (§3.1, Eq. 1); MCL weighs particles by it.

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


@dataclass(frozen=True)
class Stamped(Immutable):
    """A brain-internal value with its lineage.

    ``sources`` maps each station source port (``camera_image``,
    ``laser_scan``, ...) to the acquisition time of the newest sample of that
    source that contributed to ``value``. The timing analysis computes the
    end-to-end chains (camera -> motor, LRF -> motor) from it.
    """

    value: Any
    stamp: float
    sources: tuple[tuple[str, float], ...] = ()

    def source_dict(self) -> dict[str, float]:
        return dict(self.sources)


def merge_sources(*lineages: dict[str, float]) -> dict[str, float]:
    """Per source, keep the newest acquisition time among ``lineages``."""
    out: dict[str, float] = {}
    for lin in lineages:
        for k, t in lin.items():
            if k not in out or t > out[k]:
                out[k] = t
    return out
