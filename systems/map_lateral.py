"""Map-lateral module: the offset from the road centre, laser scan against the map's buildings.

Beyond the paper (README "Departures"; ``navigation/map_lateral.py`` says why).
Runs at 5 Hz. It reads the latest LRF scan, the location (which piece of
the route, §3.1) and the fused odometry heading, and publishes a
``MapLateral``; nothing before the location is valid or while its particle
spread is above ``max_spread_m``. The goal manager reads it. Memory: none.
"""

import math

import numpy as np

from beobot_drake.messages import LaserScan, LocationEstimate, Odometry
from beobot_drake.navigation.map_lateral import MapLateral, MapLateralMatcher
from beobot_drake.navigation.map_lateral_config import (
    MapLateralConfig,
    validate_map_lateral_config,
)
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.topological_map import Route


class MapLateralSystem(TimedModule):
    """The robot's offset from the route centre line, from the LRF and the map's buildings.

    .. pydrake_system::

        name: MapLateralSystem
        input_ports:
        - laser_scan
        - location
        - odometry
        output_ports:
        - map_lateral
    """

    NAME = "map_lateral"
    SUBSYSTEM = "navigation"
    OUTPUT = "map_lateral"

    def __init__(self, *, route: Route, buildings: np.ndarray, config: MapLateralConfig,
                 timing: Timing, lrf_mount_x: float = 0.30, trace: TimingTrace | None = None,
                 seed: int = 0) -> None:
        validate_map_lateral_config(config)
        self._route = route
        self._matcher = MapLateralMatcher(buildings, config, lrf_mount_x)
        super().__init__(timing=timing, model_value=None, trace=trace, seed=seed,
                         release_event=False)  # read only by the goal manager
        for name in ("laser_scan", "location", "odometry"):
            self.DeclareTimedAbstractInput(name)

    def compute(self, t: float, inputs: dict, memory: None,
                rng: None) -> tuple[MapLateral | None, None]:
        scan: LaserScan | None = inputs["laser_scan"]
        loc: LocationEstimate | None = inputs["location"]
        odom: Odometry | None = inputs["odometry"]
        if scan is None or odom is None or loc is None or not loc.valid:
            return None, None
        if not (loc.spread <= self._matcher.config.max_spread_m
                and math.isfinite(odom.heading)):
            return None, None
        xy, direction = self._route.point_at(loc.s)
        return self._matcher.estimate(scan, odom.heading, (float(xy[0]), float(xy[1])),
                                      float(direction)), None
