"""The hardware station: the sim station's port contract, rejection of bad messages, safety.

Everything runs on an in-process ``memq://`` bus; nothing touches the network.
"""

import dataclasses
import math

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import ConstantValueSource

from beobot_drake.diagrams.hardware_station import MakeHardwareStation
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.hardware.beobot_lcm import laser_scan_t
from beobot_drake.hardware.converters import (
    decode_motor_command,
    encode_estop,
    encode_imu,
    encode_laser_scan,
    encode_wheel_encoders,
)
from beobot_drake.hardware.hardware_config import HardwareConfig
from beobot_drake.hardware.image_codec import ImageArrayEncoder
from beobot_drake.hardware.safety_messages import STATE_ESTOP, STATE_OK, STATE_STALE, EStop
from beobot_drake.hardware.station_clock import StationClock
from beobot_drake.hardware.status_codec import decode_status
from beobot_drake.messages import EncoderReading, ImuReading, LaserScan, MotorCommand
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.station_ports import STATION_PORTS

NO_CAMERA = ["station.camera.enabled=false"]
SIM_ONLY = {"ground_truth", "robot_state", "crowd", "collision_counts", "safety_status"}
ORIGIN = 1_700_000_000_000_000


def _ports(diagram) -> dict[str, tuple]:
    """name -> (direction, data type, AbstractValue class, model value class)."""
    out = {}
    for kind, n, get in (("out", diagram.num_output_ports(), diagram.get_output_port),
                         ("in", diagram.num_input_ports(), diagram.get_input_port)):
        for i in range(n):
            p = get(i)
            value = p.Allocate()
            model = value.get_value() if p.get_data_type().name == "kAbstractValued" else None
            out[p.get_name()] = (kind, p.get_data_type(), type(value), type(model))
    return out


@pytest.fixture(scope="module")
def sim_station(world):
    scenario = load_scenario(None, NO_CAMERA)
    return scenario, MakeStation(scenario, world=world)


def test_hardware_ports_are_the_sim_station_brain_ports(sim_station):
    scenario, sim = sim_station
    hw = MakeStation(scenario, hardware=True, lcm=DrakeLcm("memq://"))
    sim_ports, hw_ports = _ports(sim.diagram), _ports(hw.diagram)
    assert set(hw_ports) == set(STATION_PORTS) - {"camera_image"}
    assert set(sim_ports) - set(hw_ports) == SIM_ONLY
    for name in hw_ports:
        assert hw_ports[name] == sim_ports[name], name
    full = MakeHardwareStation(load_scenario(None, []), DrakeLcm("memq://"))
    assert set(_ports(full.diagram)) == set(STATION_PORTS)


def test_the_low_laser_port_is_the_sim_one_and_goes_with_its_setting(sim_station, world):
    """Issue 17: ``low_laser_scan`` has the sim station's name and type on the hardware
    station, and ``station.low_lrf.enabled=false`` (the paper's robot) drops it in both."""
    scenario, sim = sim_station
    hw = _ports(MakeStation(scenario, hardware=True, lcm=DrakeLcm("memq://")).diagram)
    assert hw["low_laser_scan"] == _ports(sim.diagram)["low_laser_scan"] == hw["laser_scan"]
    paper = load_scenario(None, [*NO_CAMERA, "station.low_lrf.enabled=false"])
    for hardware in (True, False):
        station = MakeStation(paper, world=world, hardware=hardware, lcm=DrakeLcm("memq://"))
        ports = _ports(station.diagram)
        assert "low_laser_scan" not in ports and "laser_scan" in ports


def test_runtime_values_have_the_sim_types(sim_station):
    _, sim = sim_station
    context = sim.diagram.CreateDefaultContext()
    sim.diagram.GetInputPort("motor_command").FixValue(context, MotorCommand(0.0, 0.0, 0.0))
    simulator = Simulator(sim.diagram, context)
    simulator.AdvanceTo(0.03)
    sim_values = {p: sim.diagram.GetOutputPort(p).Eval(context)
                  for p in ("laser_scan", "low_laser_scan", "imu", "wheel_encoders")}
    bus = DrakeLcm("memq://")
    station = MakeHardwareStation(load_scenario(None, NO_CAMERA), bus,
                                  clock=StationClock(ORIGIN))
    hsim = Simulator(station.diagram)
    hsim.Initialize()
    hctx = hsim.get_context()
    assert station.diagram.GetOutputPort("laser_scan").Eval(hctx) is None  # before any message
    _publish_sensors(bus, station.config, ORIGIN + 10_000, seq=0)
    hsim.AdvanceTo(0.02)
    for port, value in sim_values.items():
        got = station.diagram.GetOutputPort(port).Eval(hctx)
        assert type(got) is type(value), port
        assert got.stamp == pytest.approx(0.01)  # acquisition time, in diagram time
    assert len(station.diagram.GetOutputPort("laser_scan").Eval(hctx).ranges) == \
        len(sim_values["laser_scan"].ranges)


def _scan(stamp: float, front: float = 5.0) -> LaserScan:
    ranges = np.full(1081, front)
    ranges[::97] = math.inf  # REP-117 no-return codes pass through
    return LaserScan(stamp, -math.radians(135), math.radians(0.25), ranges, 0.1, 30.0)


def _publish_sensors(bus, config: HardwareConfig, utime: int, seq: int, scan: bool = True,
                     imu: bool = True, encoders: bool = True) -> None:
    ch = config.channels
    if scan:  # both lasers, each within its device's range
        bus.Publish(ch.laser_scan, encode_laser_scan(_scan(0.0), utime=utime, seq=seq))
        low = dataclasses.replace(_scan(0.0), range_max=config.low_hokuyo.range_max)
        bus.Publish(ch.low_laser_scan, encode_laser_scan(low, utime=utime, seq=seq))
    if imu:
        bus.Publish(ch.imu, encode_imu(ImuReading(0.0, 0.3, 0.0), utime=utime, seq=seq))
    if encoders:
        bus.Publish(ch.wheel_encoders, encode_wheel_encoders(EncoderReading(0.0, seq, seq),
                                                             utime=utime, seq=seq))


class Rig:
    """Hardware loop with a constant brain command, fed sensor messages by the test."""

    def __init__(self, command: MotorCommand, overlays=NO_CAMERA) -> None:
        self.bus = DrakeLcm("memq://")
        self.clock = StationClock(ORIGIN)
        self.config = HardwareConfig()
        scenario = load_scenario(None, overlays)

        def brain(builder, scenario, world, trace):
            src = builder.AddSystem(ConstantValueSource(AbstractValue.Make(command)))
            return {}, src.get_output_port()

        station = MakeStation(scenario, hardware=True, lcm=self.bus,
                              hardware_config=self.config, clock=self.clock)
        self.loop = MakeLoop(station, brain, scenario=scenario, world=None)
        self.commands: list[MotorCommand] = []
        self.status = []
        ch = self.config.channels
        self.bus.Subscribe(ch.motor_command, lambda d: self.commands.append(
            decode_motor_command(d, ch.motor_command, self.clock)[0]))
        self.bus.Subscribe(ch.status, lambda d: self.status.append(
            decode_status(d, ch.status, self.clock)[0]))
        self.sim = Simulator(self.loop.diagram)
        self.sim.Initialize()

    def run(self, t_end: float, scans_until: float = math.inf, step: float = 0.01) -> None:
        """Advance to ``t_end``, publishing IMU and encoders at 50 Hz, scans at 20 Hz."""
        t = self.sim.get_context().get_time()
        while t < t_end - 1e-9:
            k = round(t / step)
            _publish_sensors(self.bus, self.config, self.clock.to_utime(t), seq=k,
                             scan=k % 5 == 0 and t < scans_until, encoders=k % 2 == 0,
                             imu=k % 2 == 0)
            t = (k + 1) * step
            self.sim.AdvanceTo(t)

    def output(self, port: str):
        st = self.loop.station_system
        return st.GetOutputPort(port).Eval(st.GetMyContextFromRoot(self.sim.get_context()))


def test_commands_are_clamped_and_stop_within_the_stated_time_when_scans_stop():
    rig = Rig(MotorCommand(0.0, 2.0, -3.0))
    rig.run(1.0)
    lim = rig.config.limits
    live = [c for c in rig.commands if 0.2 < c.stamp < 1.0]
    assert live and all((c.v, c.omega) == (lim.max_speed, -lim.max_yaw_rate) for c in live)
    # The last scan goes out at t = 0.95; nothing after.
    last_scan = 0.95
    rig.run(1.6, scans_until=last_scan + 0.01)
    w = rig.config.watchdog
    stated = w.stale_factor * 0.05 + w.period  # watchdog docstring
    stopped = [c.stamp for c in rig.commands if c.stamp > last_scan and c.v == 0.0]
    assert stopped and stopped[0] <= last_scan + stated + rig.config.command_period
    assert all(c.v == lim.max_speed for c in rig.commands
               if last_scan < c.stamp < last_scan + w.stale_factor * 0.05 - w.period)
    assert all(c.v == 0.0 and c.omega == 0.0 for c in rig.commands if c.stamp > stopped[0])
    status = [s for s in rig.status if s.stamp > stopped[0]][-1]
    lasers = tuple(p for p in ("laser_scan", "low_laser_scan") if p in w.required_sensors)
    assert status.state == STATE_STALE and status.stale == lasers
    assert (status.command_v, status.output_v) == (2.0, 0.0)
    rig.run(2.0)  # scans again: the watchdog lets commands through
    assert rig.commands[-1].v == lim.max_speed and rig.status[-1].state == STATE_OK


def test_nothing_moves_before_every_required_sensor_has_reported():
    rig = Rig(MotorCommand(0.0, 0.5, 0.0))
    rig.sim.AdvanceTo(0.5)
    assert rig.commands and all(c.v == 0.0 for c in rig.commands)
    assert set(rig.status[-1].stale) == set(rig.config.watchdog.required_sensors) - {
        "camera_image"}


def test_estop_stops_until_released():
    rig = Rig(MotorCommand(0.0, 0.5, 0.1))
    rig.run(0.5)
    assert rig.commands[-1].v == 0.5
    estop = rig.config.channels.estop
    rig.bus.Publish(estop, encode_estop(EStop(0, True, "test"), utime=rig.clock.to_utime(0.5),
                                        seq=0))
    rig.run(0.8)
    after = [c for c in rig.commands if c.stamp > 0.52]
    assert after and all(c.v == 0.0 for c in after)
    assert rig.status[-1].state == STATE_ESTOP and rig.status[-1].estop
    rig.bus.Publish(estop, encode_estop(EStop(0, False, "test"), utime=rig.clock.to_utime(0.8),
                                        seq=1))
    rig.run(1.0)
    assert rig.commands[-1].v == 0.5 and rig.status[-1].state == STATE_OK


def test_bad_messages_are_rejected_counted_and_never_reach_the_brain():
    rig = Rig(MotorCommand(0.0, 0.3, 0.0))
    rig.run(0.3)
    good = rig.output("laser_scan")
    assert isinstance(good, LaserScan)
    channel = rig.config.channels.laser_scan
    data = encode_laser_scan(_scan(0.0, front=1.0), utime=rig.clock.to_utime(0.3), seq=99)
    nan = laser_scan_t.decode(data)
    nan.angle_min = math.nan
    for bad in (data[:-7], data + b"\0\0", nan.encode(), b"\0" * (2 << 20), b"junk"):
        rig.bus.Publish(channel, bad)
        rig.sim.AdvanceTo(rig.sim.get_context().get_time() + 0.002)
    assert rig.output("laser_scan") is good
    rig.sim.AdvanceTo(rig.sim.get_context().get_time() + 0.1)
    health = {c.channel: c for c in rig.status[-1].channels}[channel]
    assert (health.rejected, health.received) == (5, 5 + 6)  # 6 good scans in 0.3 s
    assert "LASER_SCAN: bytes = 'junk'" not in rig.status[-1].last_error  # values are summarized
    assert "LASER_SCAN: bytes = '4 bytes'" in rig.status[-1].last_error
    assert rig.loop.station.inboxes["laser_scan"].latest.rejected == 5


def test_camera_frames_go_through_drakes_image_converter():
    bus = DrakeLcm("memq://")
    scenario = load_scenario(None, [])
    station = MakeHardwareStation(scenario, bus, clock=StationClock(ORIGIN))
    sim = Simulator(station.diagram)
    sim.Initialize()
    port = station.diagram.GetOutputPort("camera_image")
    assert port.Eval(sim.get_context()) is None
    rgb = np.random.default_rng(3).integers(0, 256, (240, 320, 3), dtype=np.uint8)
    data = ImageArrayEncoder(320, 240).encode(rgb, utime=ORIGIN + 40_000, seq=0)
    bus.Publish(station.config.channels.camera, data)
    bus.Publish(station.config.channels.camera, data[:1000])  # truncated: rejected, no abort
    sim.AdvanceTo(0.05)
    img = port.Eval(sim.get_context())
    assert img.stamp == pytest.approx(0.04) and img.rgb.shape == (240, 320, 3)
    np.testing.assert_array_equal(img.rgb, rgb)
    latest = station.inboxes["camera_image"].latest
    assert (latest.received, latest.rejected) == (2, 1)
