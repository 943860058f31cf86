"""Map-lateral parameters (beyond the paper, README "Departures"). No ``from __future__``:
yaml_load_typed."""

import math
from dataclasses import dataclass, field

from beobot_drake.timing_config import Timing, periodic


@dataclass
class MapLateralConfig:
    """How the laser scan is matched to the map's buildings for the lateral offset.

    The robot's offset from the route centre line is searched over
    ``search_half_width_m`` (coarse ``coarse_step_m``, then ``fine_step_m``
    around the best) and the heading over ``heading_search_deg`` either side
    of the odometry heading. Every ``beam_stride``-th beam of the scan is
    used, up to ``max_range_m``. A beam is explained when its range is within
    ``tolerance_m`` of the range the map predicts, and contradicts the
    hypothesis when it reaches more than ``tolerance_m`` beyond a predicted
    wall (shorter ranges are people and street furniture in front of it).
    The estimate is valid when at least ``min_support`` beams are explained,
    the score beats every hypothesis ``unique_m`` or more away by
    ``min_margin`` beams, and the location's particle spread is at most
    ``max_spread_m`` (§3.1: the location picks the piece of map to match).

    The goal manager uses a valid estimate (younger than its
    ``map_lateral_max_age_s``) for Eq. 7's lateral correction and the road
    corridor, in place of the road lines' lateral lock (which is relative to
    wherever the lock was taken).
    ``enabled: false`` is the paper's robot (lateral from the road lines only).
    """

    enabled: bool = True
    search_half_width_m: float = 6.0
    coarse_step_m: float = 0.25
    fine_step_m: float = 0.05
    heading_search_deg: float = 3.0
    heading_steps: int = 5
    beam_stride: int = 8
    max_range_m: float = 20.0
    tolerance_m: float = 0.3
    contradiction_weight: float = 1.0
    min_support: int = 20
    min_margin: float = 4.0
    unique_m: float = 1.0
    max_spread_m: float = 3.0
    timing: Timing = field(default_factory=lambda: periodic(5.0, offset=0.012))

    def heading_offsets(self) -> list[float]:
        """The heading corrections tried (rad), symmetric about 0."""
        if self.heading_steps <= 1:
            return [0.0]
        h = math.radians(self.heading_search_deg)
        return [-h + 2.0 * h * i / (self.heading_steps - 1) for i in range(self.heading_steps)]


def validate_map_lateral_config(cfg: MapLateralConfig) -> None:
    """Raise ValueError naming the dotted key of the first bad value."""
    positive = ("search_half_width_m", "coarse_step_m", "fine_step_m", "max_range_m",
                "tolerance_m", "unique_m", "max_spread_m")
    for name in positive:
        value = getattr(cfg, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
            raise ValueError(f"navigation.map_lateral.{name}: must be a finite number > 0, "
                             f"got {value!r}")
    for name in ("beam_stride", "heading_steps", "min_support"):
        value = getattr(cfg, name)
        if not (isinstance(value, int) and value >= 1):
            raise ValueError(f"navigation.map_lateral.{name}: must be an integer >= 1, "
                             f"got {value!r}")
    for name in ("heading_search_deg", "contradiction_weight", "min_margin"):
        value = getattr(cfg, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
            raise ValueError(f"navigation.map_lateral.{name}: must be a finite number >= 0, "
                             f"got {value!r}")
