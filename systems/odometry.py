"""Fused odometry module (§3.1): Kalman filter of wheel encoders and IMU at 15 Hz.

At each trigger it reads the cumulative encoder ticks (the station computes
them at the read time, DESIGN.md "Station and brain ports") and the latest
IMU reading, and publishes ``messages.Odometry``; the algorithm is
``beobot_drake.localization.odometry_filter``. The filter state is the module
memory. Nothing is published before the first encoder reading; without an
IMU (unconnected, not yet published or stale) the filter runs on the
encoders alone.

The road direction θψ of §3.1's u_t = d_t cos(θ_t − θψ) is not an input
here: ``messages.Odometry`` has no field for u_t, so MCL applies
``longitudinal_motion`` itself with the map's road direction per particle.
"""

from beobot_drake.localization.localization_config import OdometryConfig
from beobot_drake.localization.odometry_filter import OdometryFilter, OdometryState
from beobot_drake.messages import Odometry
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace


class FusedOdometry(TimedModule):
    """Encoders + compass + gyro → heading θ, distance d, x, y, v, ω.

    .. pydrake_system::

        name: FusedOdometry
        input_ports:
        - wheel_encoders
        - imu
        output_ports:
        - odometry
    """

    NAME = "odometry"
    SUBSYSTEM = "localization"
    OUTPUT = "odometry"

    def __init__(self, *, config: OdometryConfig, timing: Timing | None = None,
                 trace: TimingTrace | None = None, seed: int = 0) -> None:
        self._filter = OdometryFilter(config)
        super().__init__(timing=timing or config.timing, model_value=None, trace=trace, seed=seed)
        self.DeclareTimedAbstractInput("wheel_encoders")
        self.DeclareTimedAbstractInput("imu")

    def initial_memory(self) -> OdometryState:
        return OdometryState()

    def compute(self, t: float, inputs: dict, memory: OdometryState,
                rng: None) -> tuple[Odometry | None, OdometryState]:
        enc = inputs["wheel_encoders"]
        if enc is None:
            return None, memory
        memory = self._filter.update(memory, enc, inputs["imu"])
        return memory.odometry(), memory
