"""Full road recognition pipeline module (§3.2.1, Fig. 6 top, Eqs. 5-6; 40 ms in Fig. 10).

Triggered after each edge map and skipped while busy (40 ms > the 33 ms
frame period, so it runs every other frame). Publishes the frame's
``RoadLines`` (Hough segments, VP voting with the previous VP as the Eq. 6
prior, road lines, refined VP), stamped with the frame's acquisition time.
Memory: the previous VP column.
"""

import math

from beobot_drake.perception.road.road_config import RoadConfig, validate_road_config
from beobot_drake.perception.road.road_lines import recognize_road
from beobot_drake.perception.road.road_messages import EdgeMap, RoadLines
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace


class RoadFull(TimedModule):
    """Full road recognition: segments, vanishing point, road lines (§3.2.1).

    .. pydrake_system::

        name: RoadFull
        input_ports:
        - edge_map
        output_ports:
        - road_lines_full
    """

    NAME = "road_full"
    SUBSYSTEM = "road"
    OUTPUT = "road_lines_full"

    def __init__(self, *, timing: Timing, config: RoadConfig | None = None,
                 trace: TimingTrace | None = None, seed: int = 0) -> None:
        super().__init__(timing=timing, model_value=None, trace=trace, seed=seed,
                         release_event=False)
        self._config = config or RoadConfig()
        validate_road_config(self._config)
        self.DeclareTimedAbstractInput("edge_map")

    def initial_memory(self) -> float:
        return math.nan

    def compute(self, t: float, inputs: dict, memory: float,
                rng: None) -> tuple[RoadLines | None, float]:
        edge_map: EdgeMap | None = inputs["edge_map"]
        if edge_map is None:
            return None, memory
        cfg = self._config
        road = recognize_road(edge_map, cfg.geometry, cfg.full, cfg.tracking, memory)
        return road, (road.vp[0] if road.has_vp else memory)
