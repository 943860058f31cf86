"""Road line tracking module (§3.2.1, Fig. 6 bottom, Fig. 8; 5 ms in Fig. 10).

Triggered after each edge map (every frame). Tracks the live road lines into
the new edge map, and projects a newly released ``road_lines_full`` forward
through the edge maps that arrived since its frame (by stamp) before merging
it. Publishes the live lines and their VP as ``RoadLines`` stamped with the
frame's acquisition time. Memory: ``line_tracker.TrackerState`` (the tracks
and the last few edge maps, shared read-only arrays).
"""

from beobot_drake.perception.road.line_tracker import LineTracker, TrackerState
from beobot_drake.perception.road.road_config import RoadConfig, validate_road_config
from beobot_drake.perception.road.road_messages import EdgeMap, RoadLines
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace


class RoadTracking(TimedModule):
    """Road lines tracked from frame to frame (§3.2.1, Fig. 8).

    .. pydrake_system::

        name: RoadTracking
        input_ports:
        - edge_map
        - road_lines_full
        output_ports:
        - road_lines
    """

    NAME = "road_tracking"
    SUBSYSTEM = "road"
    OUTPUT = "road_lines"

    def __init__(self, *, timing: Timing, config: RoadConfig | None = None,
                 trace: TimingTrace | None = None, seed: int = 0) -> None:
        super().__init__(timing=timing, model_value=None, trace=trace, seed=seed,
                         release_event=False)
        cfg = config or RoadConfig()
        validate_road_config(cfg)
        self._tracker = LineTracker(cfg.geometry, cfg.tracking, cfg.full.lines)
        self.DeclareTimedAbstractInput("edge_map")
        self.DeclareTimedAbstractInput("road_lines_full")

    def initial_memory(self) -> TrackerState:
        return TrackerState()

    def compute(self, t: float, inputs: dict, memory: TrackerState,
                rng: None) -> tuple[RoadLines | None, TrackerState]:
        edge_map: EdgeMap | None = inputs["edge_map"]
        if edge_map is None:
            return None, memory
        memory, road = self._tracker.step(memory, edge_map, inputs["road_lines_full"])
        return road, memory
