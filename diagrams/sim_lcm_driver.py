"""The sim station behind LCM: what ``beobot driver sim`` runs (DESIGN.md "Hardware deployment").

The sim station (``diagrams/sim_station.py``) publishes its camera, scans (LRF
and low laser), IMU and encoder messages on the hardware channels and drives from the motor
commands it receives, so the hardware station plus the brain can be rehearsed
with no robot. Each sensor sample is published once, one transport hop
(``timing.transport_delay``) after its release; the encoders, which have no
rate of their own, every ``encoder_period``. Like a real motor controller it
stops when its newest command is older than ``motor_command_timeout``.
"""

from collections.abc import Callable
from dataclasses import dataclass

from pydrake.lcm import DrakeLcmInterface
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem

from beobot_drake.config import Scenario
from beobot_drake.diagrams.sim_station import MakeSimStation, SimStation
from beobot_drake.hardware.converters import (
    decode_motor_command,
    encode_imu,
    encode_laser_scan,
    encode_wheel_encoders,
)
from beobot_drake.hardware.hardware_config import HardwareConfig, validate_hardware
from beobot_drake.hardware.image_codec import ImageArrayEncoder
from beobot_drake.hardware.inbox import ChannelInbox
from beobot_drake.hardware.station_clock import StationClock, periodic_seq
from beobot_drake.messages import MotorCommand
from beobot_drake.systems.lcm_converters import MessageEncoder, ReceivedMessage
from beobot_drake.systems.lcm_serializers import BytesSerializer, InboxSerializer
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.loaded_world import LoadedWorld
from beobot_drake.world.topological_map import Route


@dataclass
class SimDriver:
    """The bridged sim station; ``diagram``/``station``/``route`` fit ``make_simulator``."""

    diagram: Diagram
    station: SimStation
    route: Route
    lcm: DrakeLcmInterface
    clock: StationClock
    motor_inbox: ChannelInbox


def MakeSimDriver(scenario: Scenario, world: LoadedWorld, lcm: DrakeLcmInterface, *,
                  config: HardwareConfig | None = None, clock: StationClock | None = None,
                  trace: TimingTrace | None = None) -> SimDriver:
    """The sim station with LCM publishers for its sensors and a motor command subscriber.

    ``config`` defaults to the scenario's ``hardware`` settings.
    """
    config = config or scenario.hardware
    validate_hardware(config)
    clock = clock or StationClock()
    station = MakeSimStation(scenario, world, trace=trace)
    b = DiagramBuilder()
    st = b.AddSystem(station.diagram)
    iface = b.AddNamedSystem("lcm", LcmInterfaceSystem(lcm))
    ch = config.channels

    inbox = ChannelInbox(ch.motor_command, decode_motor_command, clock, config.max_message_bytes)
    sub = b.AddNamedSystem("motor_command_subscriber",
                           LcmSubscriberSystem(ch.motor_command, InboxSerializer(inbox, lcm),
                                               iface))
    stop = MotorCommand(0.0, 0.0, 0.0)
    cmd = b.AddSystem(ReceivedMessage(output_name="motor_command", model_value=stop,
                                      default=stop, max_age=config.motor_command_timeout))
    b.Connect(sub.get_output_port(), cmd.get_input_port())
    b.Connect(cmd.get_output_port(), st.GetInputPort("motor_command"))

    def publish(port: str, channel: str, period: float, offset: float,
                encode: Callable[..., bytes]) -> None:
        enc = b.AddSystem(MessageEncoder(name=f"{port}_to_lcm", encode=lambda msg, t: encode(
            msg, utime=clock.to_utime(msg.stamp), seq=periodic_seq(t, period, offset))))
        pub = b.AddNamedSystem(f"{port}_publisher", LcmPublisherSystem(
            channel=channel,
            serializer=BytesSerializer(), lcm=iface, publish_period=period,
            publish_offset=offset))
        b.Connect(st.GetOutputPort(port), enc.get_input_port())
        b.Connect(enc.get_output_port(), pub.get_input_port())

    s = scenario.station
    if s.camera.enabled:
        frames = ImageArrayEncoder(s.camera.width, s.camera.height)
        publish("camera_image", ch.camera, *_after_release(s.camera.timing),
                lambda img, utime, seq: frames.encode(img.rgb, utime=utime, seq=seq))
    for port, lrf in (("laser_scan", s.lrf), ("low_laser_scan", s.low_lrf)):
        if lrf.enabled:  # both lasers send laser_scan_t, each on its channel
            publish(port, ch.for_port(port), *_after_release(lrf.timing), encode_laser_scan)
    publish("imu", ch.imu, *_after_release(s.imu.timing), encode_imu)
    publish("wheel_encoders", ch.wheel_encoders, config.encoder_period, 0.0,
            encode_wheel_encoders)
    diagram = b.Build()
    diagram.set_name("sim_driver")
    return SimDriver(diagram, station, world.route(scenario.route), lcm, clock, inbox)


def _after_release(timing: Timing) -> tuple[float, float]:
    """(period, offset) that publishes each sample once, one hop after its release."""
    return timing.period, timing.offset + timing.latency.mean + timing.transport_delay
