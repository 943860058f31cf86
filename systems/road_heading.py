"""Road heading module: VP angle + IMU, histogram filter, lateral lock, Eq. 7 (§3.2.1).

Triggered by the IMU (50 Hz, Fig. 10: "the final road heading estimation
itself is triggered by the IMU output"). Each new ``road_lines`` (by stamp)
adds one absolute heading to the histogram filter and updates the lateral
lock; every trigger publishes a ``messages.RoadEstimate`` (``valid`` False
until the filter has been stable), stamped with the acquisition time of the
newest frame used, or nothing before the first IMU reading. Memory:
``road_heading.RoadHeadingState`` (at most 100 + 60 floats and the lock).
"""

from beobot_drake.messages import ImuReading, RoadEstimate
from beobot_drake.perception.road.road_config import RoadConfig, validate_road_config
from beobot_drake.perception.road.road_heading import RoadHeadingEstimator, RoadHeadingState
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace


class RoadHeading(TimedModule):
    """The road heading from the vanishing point and the IMU, Eq. 7 (§3.2.1).

    .. pydrake_system::

        name: RoadHeading
        input_ports:
        - imu
        - road_lines
        output_ports:
        - road_estimate
    """

    NAME = "road_heading"
    SUBSYSTEM = "road"
    OUTPUT = "road_estimate"

    def __init__(self, *, timing: Timing, camera_fov_deg: float,
                 config: RoadConfig | None = None, trace: TimingTrace | None = None,
                 seed: int = 0) -> None:
        super().__init__(timing=timing, model_value=None, trace=trace, seed=seed,
                         release_event=False)
        cfg = config or RoadConfig()
        validate_road_config(cfg)
        self._estimator = RoadHeadingEstimator(cfg.heading, camera_fov_deg)
        self.DeclareTimedAbstractInput("imu")
        self.DeclareTimedAbstractInput("road_lines")

    def initial_memory(self) -> RoadHeadingState:
        return RoadHeadingState()

    def compute(self, t: float, inputs: dict, memory: RoadHeadingState,
                rng: None) -> tuple[RoadEstimate | None, RoadHeadingState]:
        imu: ImuReading | None = inputs["imu"]
        if imu is None:
            return None, memory
        memory, estimate = self._estimator.step(memory, imu, inputs["road_lines"])
        return estimate, memory
