"""The station's IMU (compass + gyro + accelerometer) as a TimedModule (§3, §3.1).

``robot_state`` is ``[x, y, yaw, vx, vy, wz]`` with world-frame velocities.
At 50 Hz it publishes an ``ImuReading`` stamped with the trigger
(acquisition) time, or ``None`` before the first release. The planar
acceleration is the velocity difference since the previous trigger (zero at
the first), kept in the module memory as ``(t, vx, vy)``.
"""

from __future__ import annotations

import numpy as np

from beobot_drake.messages import ImuReading
from beobot_drake.sensors.imu_model import ImuModel, body_accel
from beobot_drake.sensors.sensor_config import ImuConfig
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_trace import TimingTrace


class ImuSensor(TimedModule):
    """Biased, noisy heading / yaw rate / accel of the chassis at 50 Hz.

    .. pydrake_system::

        name: ImuSensor
        input_ports:
        - robot_state
        output_ports:
        - imu
    """

    NAME = "imu"
    SUBSYSTEM = "station"
    OUTPUT = "imu"

    def __init__(self, *, config: ImuConfig, trace: TimingTrace | None = None,
                 seed: int = 0) -> None:
        super().__init__(timing=config.timing, model_value=None, stamped_output=False, trace=trace,
                         seed=seed)
        self._model = ImuModel(config)
        self.DeclareTimedVectorInput("robot_state", 6)

    USES_RNG = True

    def compute(self, t: float, inputs: dict[str, object], memory: tuple | None,
                rng: np.random.Generator) -> tuple[ImuReading, tuple]:
        state = inputs["robot_state"]
        yaw, v, wz = float(state[2]), state[3:5], float(state[5])
        prev = memory
        accel = np.zeros(2) if prev is None else body_accel(prev[1:], v, yaw, t - prev[0])
        return (self._model.measure(t, yaw, wz, accel, rng),
                (t, float(v[0]), float(v[1])))
