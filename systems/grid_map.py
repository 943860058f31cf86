"""GridMap: the grid occupancy map of §3.2.2 (Eq. 8, Figs. 11, 12) as a TimedModule.

Runs after every LRF scan (20 Hz, under 1 ms, Fig. 12). First it turns the
map if ``nav_goal.map_heading`` changed (before the first goal, the first
odometry heading holds). Then it shifts the map by the odometry displacement
and traces the scan. A low-laser scan (``low_laser_scan``, issue 17) not
traced before is validated on its own and traced into the map's low layer;
its beams and refusals are counted apart (``low_scan_stats``); unconnected,
the map is the paper's single-LRF one. It publishes D, B and the scan
endpoints as a ``LocalMap``. The algorithms are in ``beobot_drake.navigation``.
A refused LRF scan (``ScanError``) publishes nothing, so the previous map
stays on the port. Missing odometry means no shift.
"""

import math
from dataclasses import dataclass, field, replace

import numpy as np

from beobot_drake.messages import Immutable, LaserScan, Odometry
from beobot_drake.navigation.grid_config import GridMapConfig
from beobot_drake.navigation.grid_map import GridMapper, map_motion
from beobot_drake.navigation.local_map import LocalMap
from beobot_drake.navigation.scan_validation import ScanError, ValidBeams, validate_scan
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace


@dataclass(frozen=True)
class GridMemory(Immutable):
    """D and the low layer (read-only), sub-cell offset, map heading (NaN = unset), last
    odometry, the last low scan's stamp, counts."""

    occupancy: np.ndarray = field(repr=False)
    low: np.ndarray = field(repr=False)
    offset: tuple[float, float] = (0.0, 0.0)
    map_heading: float = math.nan
    last_odometry: Odometry | None = None
    low_stamp: float = -math.inf
    dropped_beams: int = 0
    refused_scans: int = 0
    dropped_low_beams: int = 0
    refused_low_scans: int = 0


class GridMap(TimedModule):
    """The grid occupancy map around the robot, from each laser scan (§3.2.2, Eq. 8).

    .. pydrake_system::

        name: GridMap
        input_ports:
        - laser_scan
        - low_laser_scan
        - odometry
        - nav_goal
        output_ports:
        - local_map
    """

    NAME = "grid_map"
    SUBSYSTEM = "navigation"
    OUTPUT = "local_map"

    def __init__(self, *, config: GridMapConfig, timing: Timing,
                 trace: TimingTrace | None = None, seed: int = 0) -> None:
        self._mapper = GridMapper(config)  # workspace; the map itself lives in memory
        super().__init__(timing=timing, model_value=None, trace=trace, seed=seed,
                         release_event=False)  # read only by discrete modules
        for name in ("laser_scan", "low_laser_scan", "odometry", "nav_goal"):
            self.DeclareTimedAbstractInput(name)

    def initial_memory(self) -> GridMemory:
        return GridMemory(occupancy=self._mapper.occupancy.copy(), low=self._mapper.low.copy())

    def compute(self, t: float, inputs: dict, memory: GridMemory,
                rng: None) -> tuple[LocalMap | None, GridMemory]:
        scan, odom, goal = inputs["laser_scan"], inputs["odometry"], inputs["nav_goal"]
        # The mapper is a workspace reset from the memory on every call; a module
        # has one compute in flight at a time, so one workspace serves all.
        mem, m, cfg = memory, self._mapper, self._mapper.config
        if scan is None:
            return None, mem
        try:
            beams = validate_scan(scan, expected_beams=cfg.expected_beams,
                                  max_range=cfg.max_valid_range)
        except ScanError:
            return None, replace(mem, refused_scans=mem.refused_scans + 1)
        low, mem = self._new_low_beams(inputs["low_laser_scan"], mem)
        if odom is not None and not all(map(math.isfinite, (odom.x, odom.y, odom.heading))):
            odom = None                                      # unusable: no shift
        heading = goal.map_heading if goal is not None else math.nan
        if not math.isfinite(heading):   # no usable goal yet: keep the map's, else the robot's
            heading = mem.map_heading if math.isfinite(mem.map_heading) else (
                odom.heading if odom is not None else math.nan)
        m.set_state(mem.occupancy, mem.offset, mem.low)
        if math.isfinite(mem.map_heading) and math.isfinite(heading):
            m.rotate(math.remainder(heading - mem.map_heading, 2 * math.pi))
        df, dl, psi = map_motion(mem.last_odometry, odom, heading) if odom else (0.0, 0.0, 0.0)
        m.move(df, dl)
        mount = (cfg.lrf_mount_x, 0.0)
        obstacles = m.update(beams.points + mount,
                             beams.clear_dirs if cfg.clear_no_return else (), mount, psi)
        if low is not None:
            low_mount = (cfg.low_lrf_mount_x, 0.0)
            obstacles = np.vstack([obstacles, m.update(
                low.points + low_mount, low.clear_dirs if cfg.clear_no_return else (),
                low_mount, psi, low=True)])
        mem = replace(mem, occupancy=m.occupancy, low=m.low, offset=m.offset,
                      map_heading=heading, last_odometry=odom or mem.last_odometry,
                      dropped_beams=mem.dropped_beams + beams.dropped)
        return (m.snapshot(scan.stamp, heading if math.isfinite(heading) else 0.0, psi,
                           obstacles), mem)

    def _new_low_beams(self, scan: LaserScan | None,
                       mem: GridMemory) -> tuple[ValidBeams | None, GridMemory]:
        """The low scan's valid beams if it was not traced before, and the counts."""
        if scan is None or not scan.stamp > mem.low_stamp:
            return None, mem
        try:
            beams = validate_scan(scan, expected_beams=self._mapper.config.low_expected_beams)
        except ScanError:
            return None, replace(mem, low_stamp=scan.stamp,
                                 refused_low_scans=mem.refused_low_scans + 1)
        return beams, replace(mem, low_stamp=scan.stamp,
                              dropped_low_beams=mem.dropped_low_beams + beams.dropped)

    def scan_stats(self, context) -> tuple[int, int]:
        """(dropped beams, refused scans) so far, from this system's context."""
        mem = self.memory_in(context)
        return mem.dropped_beams, mem.refused_scans

    def low_scan_stats(self, context) -> tuple[int, int]:
        """(dropped beams, refused scans) of the low laser so far."""
        mem = self.memory_in(context)
        return mem.dropped_low_beams, mem.refused_low_scans

