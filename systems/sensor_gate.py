"""SensorGate: the sim station's receive side of one sensor port (issue 14).

On the robot every sensor message passes the hardware station's inbox
(``beobot_drake/hardware/inbox.py``): validated against the sensor's
declared physical bounds (``beobot_drake/hardware/plausibility.py``),
counted, and only accepted data reaches the brain. The gate does the same
between a sim sensor (after its faults) and the station's output port, so
the brain and the ``SafetyWatchdog`` see what a real robot's would.

- ``received``: the channel's ``Received`` (counts, newest accepted message,
  last error), updated every ``period``: a new stamp on ``raw`` is a new
  message. The watchdog reads it (arrivals, rejections).
- ``<port>``: ``raw`` when it passes the checks, else the newest accepted
  message, computed on demand so the brain reads the sensor with no added
  delay. With a finite ``max_age`` (a sensor the brain can drive without, the
  camera) the port reads None once its message is older than that, as a
  missing sensor reads (§3.2.3, last paragraph: the modules that depend on it
  fall back).
"""

from __future__ import annotations

import math

from pydrake.common.value import Value
from pydrake.systems.framework import EventStatus, LeafSystem

from beobot_drake.config import StationConfig
from beobot_drake.hardware.inbox import Received, admit, check_reference
from beobot_drake.hardware.plausibility import (
    EncoderBounds,
    ImageBounds,
    ImuBounds,
    ScanBounds,
    SensorBounds,
    plausible,
)


def sensor_bounds(port: str, station: StationConfig) -> SensorBounds:
    """The declared physical bounds of station port ``port`` (issue 14), from its config."""
    if port == "camera_image":
        c = station.camera
        return ImageBounds(c.width, c.height, c.min_contrast)
    if port in ("laser_scan", "low_laser_scan"):
        lrf = station.lrf if port == "laser_scan" else station.low_lrf
        return ScanBounds(lrf.num_beams, lrf.range_min, lrf.range_max, lrf.max_invalid_fraction)
    if port == "imu":
        i = station.imu
        return ImuBounds(i.max_yaw_rate, i.max_abs_heading, i.max_heading_jump)
    if port == "wheel_encoders":
        return EncoderBounds(station.encoders.max_tick_rate)
    raise ValueError(f"sensor_bounds: no declared bounds for station port {port!r}")


class SensorGate(LeafSystem):
    """Plausibility check, counts and hold of one sensor port (the sim station's inbox).

    .. pydrake_system::

        name: SensorGate
        input_ports:
        - raw
        output_ports:
        - <port>
        - received
    """

    def __init__(self, *, port: str, bounds: SensorBounds, period: float,
                 model_value: object = None, max_age: float = math.inf) -> None:
        super().__init__()
        self.set_name(f"{port}_gate")
        self._bounds = bounds
        self._max_age = max_age
        self._raw = self.DeclareAbstractInputPort("raw", Value[object](model_value))
        # (Received, stamp of the newest message seen)
        self._seen = self.DeclareAbstractState(Value[object]((Received(port), math.nan)))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._look)
        self.DeclareAbstractOutputPort(
            "received", lambda: Value[object](Received(port)), self._calc_received,
            prerequisites_of_calc={self.abstract_state_ticket(self._seen)})
        prereqs = {self._raw.ticket(), self.abstract_state_ticket(self._seen)}
        if math.isfinite(max_age):
            prereqs.add(self.time_ticket())
        self.DeclareAbstractOutputPort(port, lambda: Value[object](model_value), self._calc,
                                       prerequisites_of_calc=prereqs)

    def _look(self, context, state) -> EventStatus:
        raw = self._raw.Eval(context)
        received, last_stamp = state.get_abstract_state(self._seen).get_value()
        if raw is not None and raw.stamp != last_stamp:
            state.get_mutable_abstract_state(self._seen).set_value(
                (admit(received, raw, self._bounds), raw.stamp))
        return EventStatus.Succeeded()

    def _calc_received(self, context, output) -> None:
        output.set_value(context.get_abstract_state(self._seen).get_value()[0])

    def _calc(self, context, output) -> None:
        raw = self._raw.Eval(context)
        received = context.get_abstract_state(self._seen).get_value()[0]
        ok = raw is not None and plausible(self._bounds, raw, check_reference(received))
        msg = raw if ok else received.message
        if msg is not None and context.get_time() - msg.stamp > self._max_age:
            msg = None
        output.set_value(msg)
