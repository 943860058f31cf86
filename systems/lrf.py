"""The station's laser range finder as a TimedModule (§3.2.2, §4).

``robot_state`` is the planar pose and velocity ``[x, y, yaw, vx, vy, wz]``
(world frame). ``crowd`` is a ``CrowdSnapshot`` (people circles, vehicle
boxes); unconnected means an empty crowd. Static footprints come from the
world's spatial index, so the scan sees the same world the camera renders.
The output is a ``LaserScan`` stamped with the trigger (acquisition) time, or
``None`` before the first scan is released.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from beobot_drake.messages import LaserScan
from beobot_drake.sensors.lrf_model import LrfModel
from beobot_drake.sensors.sensor_config import LrfConfig
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.crowd_snapshot import CrowdSnapshot


class FootprintQuery(Protocol):
    """What the LRF needs from the world's footprint index."""

    def query(self, x: float, y: float, radius: float,
              z: float) -> tuple[np.ndarray, np.ndarray]: ...


class LaserScanner(TimedModule):
    """Hokuyo UTM-30LX class scan at 20 Hz from a 2-D ray cast (DESIGN.md "LRF").

    .. pydrake_system::

        name: LaserScanner
        input_ports:
        - robot_state
        - crowd
        output_ports:
        - laser_scan
    """

    NAME = "lrf"
    SUBSYSTEM = "station"
    OUTPUT = "laser_scan"

    def __init__(self, *, config: LrfConfig, footprints: FootprintQuery, mount_x: float = 0.30,
                 mount_z: float = 0.60, trace: TimingTrace | None = None, seed: int = 0) -> None:
        super().__init__(timing=config.timing, model_value=None, stamped_output=False, trace=trace,
                         seed=seed)
        self._model = LrfModel(config)
        self._footprints = footprints
        self._mount = (float(mount_x), float(mount_z))
        self.DeclareTimedVectorInput("robot_state", 6)
        self.DeclareTimedAbstractInput("crowd", CrowdSnapshot.empty())

    USES_RNG = True

    def compute(self, t: float, inputs: dict[str, object], memory: None,
                rng: np.random.Generator) -> tuple[LaserScan, None]:
        x, y, yaw = inputs["robot_state"][:3]
        mount_x, mount_z = self._mount
        origin = np.array([x + mount_x * np.cos(yaw), y + mount_x * np.sin(yaw)])
        cfg = self._model.config
        boxes, circles = self._footprints.query(origin[0], origin[1], cfg.range_max, mount_z)
        crowd = inputs["crowd"]
        if crowd is not None:
            boxes = np.vstack([np.reshape(boxes, (-1, 5)), crowd.vehicles])
            circles = np.vstack([np.reshape(circles, (-1, 3)), crowd.people])
        ranges = self._model.scan(origin, yaw, boxes, circles, rng)
        return LaserScan(stamp=t, angle_min=self._model.angle_min,
                         angle_increment=self._model.angle_increment, ranges=ranges,
                         range_min=cfg.range_min, range_max=cfg.range_max), None


class LowLaserScanner(LaserScanner):
    """The second, low planar laser (issue 17): the same ray cast, 0.25 m up.

    §4.2 (before Fig. 27): the 0.60 m plane misses "the seat of a bench" and
    other short objects. This scanner's plane cuts them; the grid map marks
    its hits beside the LRF's (``navigation/grid_map.py``). Mount height and
    range come from the robot's ``low_lrf`` frame and ``station.low_lrf``.

    .. pydrake_system::

        name: LowLaserScanner
        input_ports:
        - robot_state
        - crowd
        output_ports:
        - low_laser_scan
    """

    NAME = "low_lrf"
    OUTPUT = "low_laser_scan"
