"""Grid occupancy map parameters (§3.2.2, Fig. 11). No ``from __future__``: yaml_load_typed."""

from dataclasses import dataclass, field

from beobot_drake.timing_config import Latency, Timing


@dataclass
class GridMapConfig:
    """The robot-centric, road-aligned local map of §3.2.2.

    ``size`` x ``size`` cells of ``cell`` metres (64 x 15 cm = 9.6 m); the
    robot sits in cell (``robot_row``, ``robot_col``), centre column and 3/4
    down so most of the map lies ahead. ``nsize`` is the Eq. 8 blur radius (4
    cells, "a full robot width"). ``border_goal_width`` cells at the map
    border form the goal layer the planner uses for goals beyond the grid.
    ``lrf_mount_x`` is the LRF position ahead of the robot centre (m), and
    ``low_lrf_mount_x`` the low laser's (issue 17: its hits fill the map's
    low layer, ``grid_map.py``); a low scan whose beam count is not
    ``low_expected_beams`` is refused and counted apart from the LRF's.
    Returns at or beyond ``max_valid_range`` count as no-return beams; 0 means
    the scan's own ``range_max``. A scan whose beam count is not
    ``expected_beams`` is refused (0 accepts any count). ``clear_no_return``
    lets no-return beams clear free space up to the map edge.
    Runs after every scan in under 1 ms (Fig. 12).
    """

    size: int = 64
    cell: float = 0.15
    robot_row: int = 48
    robot_col: int = 32
    nsize: int = 4
    border_goal_width: int = 1
    lrf_mount_x: float = 0.30
    low_lrf_mount_x: float = 0.30
    low_expected_beams: int = 1081
    max_valid_range: float = 0.0
    expected_beams: int = 1081
    clear_no_return: bool = True
    timing: Timing = field(default_factory=lambda: Timing(after="lrf",
                                                          latency=Latency(mean=0.001)))
