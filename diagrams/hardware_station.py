"""The hardware station: the sim station's brain ports, fed by LCM (DESIGN.md "Hardware
deployment").

.. pydrake_system::

    name: HardwareStation
    input_ports:
    - motor_command
    output_ports:
    - camera_image
    - laser_scan
    - low_laser_scan
    - imu
    - wheel_encoders

Exactly the sim station's brain-facing ports, names and value types
(``beobot_drake/station_ports.py`` ``STATION_PORTS``; a disabled camera, LRF or low
laser drops its port in both), so the brain runs unchanged on the robot. No
``ground_truth``. Inside:

- per sensor channel, an ``LcmSubscriberSystem`` whose state is the channel
  inbox's ``Received`` (validated, counted; ``systems/lcm_serializers.py``)
  and a converter to the port's message (camera: through Drake's
  ``LcmImageArrayToImages``). A port holds None until its first valid message;
  its ``stamp`` is the acquisition time in diagram time (``StationClock``);
- the e-stop subscriber and the ``SafetyWatchdog`` between ``motor_command``
  and the ``MOTOR_COMMAND`` publisher (every ``command_period``);
- the ``STATUS`` heartbeat publisher (every ``watchdog.status_period``).

The ``LcmInterfaceSystem`` polls the bus at every simulator step, so run it
with ``target_realtime_rate = 1`` on a robot, or step it with ``lockstep`` /
``replay`` in tests.
"""

from dataclasses import dataclass
from functools import partial

from pydrake.lcm import DrakeLcm, DrakeLcmInterface
from pydrake.systems.framework import Diagram, DiagramBuilder, OutputPort
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.sensors import LcmImageArrayToImages

from beobot_drake.config import Scenario
from beobot_drake.hardware.converters import (
    decode_estop,
    decode_imu,
    decode_laser_scan,
    decode_wheel_encoders,
    encode_motor_command,
)
from beobot_drake.hardware.hardware_config import HardwareConfig, validate_hardware
from beobot_drake.hardware.image_codec import check_image_array
from beobot_drake.hardware.inbox import ChannelInbox, Decoder
from beobot_drake.hardware.plausibility import SensorBounds
from beobot_drake.hardware.safety import missing_after
from beobot_drake.hardware.station_clock import StationClock, periodic_seq
from beobot_drake.hardware.status_codec import encode_status
from beobot_drake.messages import EncoderReading
from beobot_drake.systems.lcm_converters import MessageEncoder, ReceivedMessage
from beobot_drake.systems.lcm_images import ColorImageToMessage, ImageArrayFromBytes
from beobot_drake.systems.lcm_serializers import BytesSerializer, InboxSerializer
from beobot_drake.systems.sensor_gate import sensor_bounds
from beobot_drake.systems.watchdog import ESTOP, SafetyWatchdog

# Both lasers send ``laser_scan_t`` (the low one on its own channel, issue 17).
_DECODERS = {"laser_scan": decode_laser_scan, "low_laser_scan": decode_laser_scan,
             "imu": decode_imu, "wheel_encoders": decode_wheel_encoders}
# Model values as in the sim station: TimedModule sensors start at None, encoders
# are a plain LeafSystem port with an EncoderReading model.
_MODELS = {"laser_scan": None, "low_laser_scan": None, "imu": None,
           "wheel_encoders": EncoderReading(0.0, 0, 0)}


@dataclass
class HardwareStation:
    """The station diagram and what a runner needs to drive and inspect it."""

    diagram: Diagram
    lcm: DrakeLcmInterface
    clock: StationClock
    # Per station port (and ``estop``): the channel's validation and counts.
    inboxes: dict[str, ChannelInbox]
    config: HardwareConfig


def sensor_periods(scenario: Scenario, config: HardwareConfig) -> dict[str, float]:
    """Nominal period of each enabled sensor port, in port order (the watchdog's basis)."""
    st = scenario.station
    periods = {}
    if st.camera.enabled:
        periods["camera_image"] = st.camera.timing.period
    if st.lrf.enabled:
        periods["laser_scan"] = st.lrf.timing.period
    if st.low_lrf.enabled:
        periods["low_laser_scan"] = st.low_lrf.timing.period
    periods["imu"] = st.imu.timing.period
    periods["wheel_encoders"] = config.encoder_period
    return periods


def MakeHardwareStation(scenario: Scenario, lcm: DrakeLcmInterface | None = None, *,
                        config: HardwareConfig | None = None,
                        clock: StationClock | None = None) -> HardwareStation:
    """Build the hardware station on ``lcm`` (default: ``DrakeLcm(config.lcm)``).

    ``config`` defaults to the scenario's ``hardware`` settings.
    """
    config = config or scenario.hardware
    validate_hardware(config)
    lcm = lcm if lcm is not None else DrakeLcm(config.lcm)
    clock = clock or StationClock()
    b = DiagramBuilder()
    iface = b.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    inboxes: dict[str, ChannelInbox] = {}

    def subscribe(name: str, channel: str, decode: Decoder,
                  bounds: SensorBounds | None = None) -> OutputPort:
        inbox = ChannelInbox(channel, decode, clock, config.max_message_bytes, bounds)
        inboxes[name] = inbox
        sub = b.AddNamedSystem(f"{name}_subscriber",
                               LcmSubscriberSystem(channel, InboxSerializer(inbox, lcm), iface))
        return sub.get_output_port()

    periods = sensor_periods(scenario, config)
    watchdog = b.AddSystem(SafetyWatchdog(config=config.watchdog, limits=config.limits,
                                          periods=periods))
    for port in periods:
        channel = config.channels.for_port(port)
        if port == "camera_image":
            cam = scenario.station.camera
            received = subscribe(port, channel, partial(check_image_array, width=cam.width,
                                                        height=cam.height,
                                                        min_contrast=cam.min_contrast))
            # A stale camera reads as missing: the brain falls back (issue 14, §3.2.3).
            out = _add_image_chain(b, received, channel, cam.width, cam.height,
                                   missing_after(port, periods[port], config.watchdog))
        else:
            # Issue 14: data outside the sensor's declared bounds is dropped and counted.
            received = subscribe(port, channel, _DECODERS[port],
                                 sensor_bounds(port, scenario.station))
            conv = b.AddSystem(ReceivedMessage(output_name=port, model_value=_MODELS[port]))
            b.Connect(received, conv.get_input_port())
            out = conv.get_output_port()
        b.ExportOutput(out, port)
        b.Connect(received, watchdog.GetInputPort(port))
    b.Connect(subscribe(ESTOP, config.channels.estop, decode_estop),
              watchdog.GetInputPort(ESTOP))
    b.ExportInput(watchdog.GetInputPort("motor_command"), "motor_command")

    period = config.command_period
    _publish(b, iface, watchdog.GetOutputPort("motor_command"), config.channels.motor_command,
             period, lambda cmd, t: encode_motor_command(
                 cmd, utime=clock.to_utime(t), seq=periodic_seq(t, period)))
    status_period = config.watchdog.status_period
    _publish(b, iface, watchdog.GetOutputPort("status"), config.channels.status, status_period,
             lambda status, t: encode_status(status, utime=clock.to_utime(t),
                                             seq=periodic_seq(t, status_period),
                                             origin_utime=clock.origin_utime))
    diagram = b.Build()
    diagram.set_name("hardware_station")
    return HardwareStation(diagram, lcm, clock, inboxes, config)


def _add_image_chain(b: DiagramBuilder, received: OutputPort, channel: str, width: int,
                     height: int, max_age: float) -> OutputPort:
    raw = b.AddSystem(ImageArrayFromBytes(channel))
    drake_conv = b.AddNamedSystem("camera_lcm_image_array_to_images", LcmImageArrayToImages())
    msg = b.AddSystem(ColorImageToMessage(channel, width, height, max_age))
    b.Connect(received, raw.get_input_port())
    b.Connect(raw.get_output_port(), drake_conv.image_array_t_input_port())
    b.Connect(drake_conv.color_image_output_port(), msg.GetInputPort("color_image"))
    b.Connect(received, msg.GetInputPort("received"))
    return msg.get_output_port()


def _publish(b: DiagramBuilder, iface: LcmInterfaceSystem, source: OutputPort, channel: str,
             period: float, encode) -> None:
    enc = b.AddSystem(MessageEncoder(name=f"{channel}_encoder", encode=encode))
    pub = b.AddNamedSystem(f"{channel}_publisher", LcmPublisherSystem(
        channel=channel, serializer=BytesSerializer(), lcm=iface, publish_period=period))
    b.Connect(source, enc.get_input_port())
    b.Connect(enc.get_output_port(), pub.get_input_port())
