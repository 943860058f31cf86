"""Canny edge map module of road recognition (§3.2.1, Fig. 6; 3 ms in Fig. 10).

Triggered after each camera frame; publishes the frame's
``perception.road.road_messages.EdgeMap`` (stamped with the frame's
acquisition time), or nothing before the first frame.
"""

from beobot_drake.messages import Image
from beobot_drake.perception.road.edges import compute_edge_map
from beobot_drake.perception.road.road_config import RoadConfig, validate_road_config
from beobot_drake.perception.road.road_messages import EdgeMap
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace


class RoadCanny(TimedModule):
    """The Canny edge map of each camera frame (§3.2.1).

    .. pydrake_system::

        name: RoadCanny
        input_ports:
        - camera_image
        output_ports:
        - edge_map
    """

    NAME = "road_canny"
    SUBSYSTEM = "road"
    OUTPUT = "edge_map"

    def __init__(self, *, timing: Timing, config: RoadConfig | None = None,
                 trace: TimingTrace | None = None, seed: int = 0) -> None:
        super().__init__(timing=timing, model_value=None, trace=trace, seed=seed,
                         release_event=False)
        self._config = config or RoadConfig()
        validate_road_config(self._config)
        self.DeclareTimedAbstractInput("camera_image")

    def compute(self, t: float, inputs: dict, memory: None,
                rng: None) -> tuple[EdgeMap | None, None]:
        image: Image | None = inputs["camera_image"]
        if image is None:
            return None, None
        return compute_edge_map(image.rgb, image.stamp, self._config.canny), None
