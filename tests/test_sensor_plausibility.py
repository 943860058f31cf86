"""Sensor plausibility in the safety layer (issue 14, part 2): hardware and sim alike.

Each case is data that decodes fine but that no real sensor can produce. Before
the declared bounds (``beobot_drake/hardware/plausibility.py``) the watchdog
stayed OK and the robot kept driving; now the data is dropped, counted in
STATUS, and when it persists the sensor is stale and the motors stop. The
hardware loop runs on ``memq://`` with a constant brain command.
"""

import math
import tracemalloc
import zlib

import numpy as np
import pytest
from drake import lcmt_image_array
from pydrake.common.value import AbstractValue
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import ConstantValueSource

from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.hardware.converters import (
    MessageRejected,
    decode_motor_command,
    encode_imu,
    encode_laser_scan,
    encode_wheel_encoders,
)
from beobot_drake.hardware.image_codec import ImageArrayEncoder, check_image_array
from beobot_drake.hardware.inbox import Received, admit
from beobot_drake.hardware.plausibility import EncoderBounds, Implausible, ImuBounds
from beobot_drake.hardware.safety import safe_command, watchdog_state
from beobot_drake.hardware.safety_messages import STATE_DEGRADED, STATE_OK, STATE_STALE
from beobot_drake.hardware.station_clock import StationClock
from beobot_drake.hardware.status_codec import decode_status
from beobot_drake.messages import EncoderReading, ImuReading, LaserScan, MotorCommand
from beobot_drake.navigation.scan_validation import ScanError, check_scan_bounds
from beobot_drake.scenario_loading import load_scenario

ORIGIN = 1_700_000_000_000_000
OVERLAYS = ["station.camera.enabled=false", "station.low_lrf.enabled=false"]
STEP = 0.01
BAD_FROM = 1.0


def _scan(n: int = 1081, value: float = 5.0) -> LaserScan:
    ranges = np.full(n, value)
    return LaserScan(0.0, -math.radians(135), math.radians(0.25), ranges, 0.1, 30.0)


def _good(channel: str, k: int) -> bytes | None:
    """The healthy stream: scans at 20 Hz, IMU and encoders at 50 Hz (k = 10 ms steps)."""
    if channel == "LASER_SCAN":
        return _scan() if k % 5 == 0 else None
    if k % 2:
        return None
    if channel == "IMU":
        return ImuReading(0.0, 0.3, 0.0)
    return EncoderReading(0.0, 10 * k, 10 * k)


BAD = {  # channel -> message sent instead of the good one from BAD_FROM on
    "blind_laser": ("LASER_SCAN", lambda k: _scan(value=0.0), "no usable range"),
    "five_beams": ("LASER_SCAN", lambda k: _scan(n=5), "expected 1081 beams, got 5"),
    "gyro_1e300": ("IMU", lambda k: ImuReading(0.0, 0.3, 1e300), "yaw_rate = 1e+300"),
    "heading_1e20": ("IMU", lambda k: ImuReading(0.0, 1e20, 0.0), "heading = 1e+20"),
    "counter_jump": ("WHEEL_ENCODERS", lambda k: EncoderReading(0.0, 10 * k + 10**6, 10 * k),
                     "ticks/s"),
}
_ENCODE = {"LASER_SCAN": encode_laser_scan, "IMU": encode_imu,
           "WHEEL_ENCODERS": encode_wheel_encoders}


class _Loop:
    """The hardware loop with a brain asking for ``v``; ``run`` feeds it the streams."""

    def __init__(self, overlays: list[str] = OVERLAYS, v: float = 0.5) -> None:
        self.bus = DrakeLcm("memq://")
        self.clock = StationClock(ORIGIN)
        scenario = load_scenario(None, overlays)
        self.camera = ImageArrayEncoder(320, 240) if scenario.station.camera.enabled else None
        self.config = scenario.hardware

        def brain(builder, scenario, world, trace):
            cmd = AbstractValue.Make(MotorCommand(0.0, v, 0.0))
            return {}, builder.AddSystem(ConstantValueSource(cmd)).get_output_port()

        station = MakeStation(scenario, hardware=True, lcm=self.bus, clock=self.clock)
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

    def run(self, t_end: float, bad_channel: str = "", bad=None,
            frames_until: float = math.inf) -> None:
        t = self.sim.get_context().get_time()
        while t < t_end - 1e-9:
            k = round(t / STEP)
            utime = self.clock.to_utime(t)
            if self.camera is not None and k % 3 == 0 and t < frames_until:
                rgb = np.random.default_rng(k).integers(0, 255, (240, 320, 3), np.uint8)
                self.bus.Publish("CAMERA", self.camera.encode(rgb, utime=utime, seq=k))
            for channel in _ENCODE:
                msg = _good(channel, k)
                if msg is None:
                    continue
                if channel == bad_channel and t >= BAD_FROM:
                    msg = bad(k)
                self.bus.Publish(channel, _ENCODE[channel](msg, utime=utime, seq=k))
            t = (k + 1) * STEP
            self.sim.AdvanceTo(t)


@pytest.mark.parametrize("case", sorted(BAD))
def test_implausible_data_is_dropped_counted_and_stops_the_robot(case):
    channel, bad, why = BAD[case]
    rig = _Loop()
    rig.run(BAD_FROM)
    assert rig.commands[-1].v == 0.5 and rig.status[-1].state == STATE_OK
    rig.run(BAD_FROM + 1.0, channel, bad)
    wd = rig.config.watchdog
    # Stated bound: the staleness window (3 x the sensor's period, 0.15 s for the
    # LRF) + the watchdog's look + one command period.
    stopped = [c.stamp for c in rig.commands if c.stamp > BAD_FROM and c.v == 0.0]
    assert stopped and stopped[0] <= BAD_FROM + 0.15 + wd.period + rig.config.command_period
    assert all(c.v == 0.0 for c in rig.commands if c.stamp > stopped[0])
    status = rig.status[-1]
    health = {c.channel: c for c in status.channels}
    port = {"LASER_SCAN": "laser_scan", "IMU": "imu", "WHEEL_ENCODERS": "wheel_encoders"}[
        channel]
    assert status.state == STATE_STALE and port in status.stale
    assert health[channel].rejected > 0 and why in status.last_error
    rig.run(BAD_FROM + 1.5)  # good data again: the robot may go on
    assert rig.status[-1].state == STATE_OK and rig.commands[-1].v == 0.5


def test_a_lost_camera_reads_as_missing_and_caps_the_speed():
    rig = _Loop(["station.low_lrf.enabled=false"], v=0.8)
    rig.run(BAD_FROM)
    assert rig.commands[-1].v == 0.8 and rig.status[-1].state == STATE_OK
    rig.run(BAD_FROM + 0.5, frames_until=BAD_FROM)
    st = rig.loop.station_system
    ctx = st.GetMyContextFromRoot(rig.sim.get_context())
    assert st.GetOutputPort("camera_image").Eval(ctx) is None  # the brain falls back
    status = rig.status[-1]
    assert status.state == STATE_DEGRADED and status.stale == ("camera_image",)
    cap = rig.config.watchdog.degraded_max_speed
    assert rig.commands[-1].v == cap == 0.5 and (status.command_v, status.output_v) == (0.8, cap)
    rig.run(BAD_FROM + 1.0)  # frames again
    assert rig.commands[-1].v == 0.8 and rig.status[-1].state == STATE_OK


def _zlib_bomb(size: int) -> bytes:
    """``size`` zero bytes zlib-compressed, without holding them in memory."""
    z, chunk = zlib.compressobj(9), bytes(1 << 20)
    return b"".join(z.compress(chunk) for _ in range(size >> 20)) + z.flush()


def test_a_zlib_bomb_frame_is_refused_before_it_inflates():
    bomb = _zlib_bomb(1 << 28)  # 256 MB of pixels in about 250 kB
    rgb = (np.random.default_rng(0).random((240, 320, 3)) * 255).astype(np.uint8)
    msg = lcmt_image_array.decode(ImageArrayEncoder(320, 240, compress=True).encode(
        rgb, utime=10, seq=1))
    msg.images[0].data, msg.images[0].size = bomb, len(bomb)
    tracemalloc.start()
    try:
        with pytest.raises(MessageRejected, match="inflate to more than the 230400 bytes"):
            check_image_array(msg.encode(), "CAMERA", StationClock(), width=320, height=240)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 16 << 20  # bounded by the frame size, not the 256 MB it would inflate to


def test_a_black_frame_is_refused_when_the_camera_declares_a_contrast():
    black = ImageArrayEncoder(320, 240).encode(np.zeros((240, 320, 3), np.uint8), utime=10,
                                               seq=1)
    check_image_array(black, "CAMERA", StationClock(), width=320, height=240)
    with pytest.raises(MessageRejected, match="blank frame"):
        check_image_array(black, "CAMERA", StationClock(), width=320, height=240,
                          min_contrast=8)


def test_scan_bounds_name_the_field_and_accept_open_space():
    kw = {"num_beams": 1081, "range_min": 0.1, "range_max": 30.0, "max_invalid_fraction": 0.5}
    check_scan_bounds(_scan(value=math.inf), **kw)  # nothing in range: data, not a fault
    with pytest.raises(ScanError, match="1081 of 1081 beams have no usable range"):
        check_scan_bounds(_scan(value=math.nan), **kw)
    with pytest.raises(ScanError, match="outside the device's"):
        check_scan_bounds(LaserScan(0.0, -2.0, 0.004, np.full(1081, 5.0), 0.1, 80.0), **kw)


def test_a_compass_jump_the_gyro_did_not_feel_is_refused_until_it_is_undone():
    bounds = ImuBounds(max_yaw_rate=5.0, max_abs_heading=2 * math.pi,
                       max_heading_jump=math.radians(15))
    r = Received("imu")
    for i in range(5):  # turning at 0.5 rad/s: consistent
        r = admit(r, ImuReading(0.02 * i, 0.01 * i, 0.5), bounds)
    assert r.rejected == 0
    jumped = [ImuReading(0.1 + 0.02 * i, 0.05 + 0.01 * i + math.radians(30), 0.5)
              for i in range(5)]
    for reading in jumped:
        r = admit(r, reading, bounds)
    assert r.rejected == 5 and "from the gyro's prediction" in r.last_error
    # Read again (the sim gate's port does), the refused reading is still refused.
    with pytest.raises(Implausible):
        bounds.check(jumped[-1], r.reference)
    r = admit(r, ImuReading(0.2, 0.1, 0.5), bounds)  # the bias is gone
    assert r.rejected == 5 and r.message.stamp == 0.2
    # A bias through a 1 rad turn: the refused readings still carry the reference
    # by the gyro, so the compass is taken back when the bias goes, after the turn.
    for i in range(1, 101):
        r = admit(r, ImuReading(0.2 + 0.02 * i, 0.1 + 0.01 * i + math.radians(30), 0.5), bounds)
    assert r.rejected == 105 and r.message.stamp == 0.2
    r = admit(r, ImuReading(2.22, 1.11, 0.5), bounds)
    assert r.rejected == 105 and r.message.stamp == 2.22
    # Stopped for 9 s after a slow turn (the watchdog held it): the rate at the last
    # accepted reading, carried over the gap, would predict the 30 deg step exactly.
    turning = ImuReading(0.2, 0.1, 2 * math.radians(30) / 9.0)
    standing = ImuReading(9.2, 0.1 + math.radians(30), 0.0)
    with pytest.raises(Implausible, match="from the gyro's prediction"):
        bounds.check(standing, turning)


def test_a_counter_reset_stays_implausible_however_long_ago_the_last_count():
    bounds = EncoderBounds(max_tick_rate=12000.0)
    bounds.check(EncoderReading(1.0, 11_000, 11_000), EncoderReading(0.99, 10_990, 10_990))
    with pytest.raises(Implausible, match="left_ticks"):
        bounds.check(EncoderReading(60.0, 5, 5), EncoderReading(1.0, 11_000, 11_000))


def test_a_stale_camera_caps_the_speed_and_a_stale_lrf_stops():
    lim = load_scenario(None, []).hardware.limits
    cmd = MotorCommand(0.0, 0.8, 0.2)
    assert watchdog_state((), False, ("camera_image",)) == STATE_DEGRADED
    assert safe_command(1.0, cmd, STATE_DEGRADED, lim, 0.5) == MotorCommand(1.0, 0.5, 0.2)
    assert watchdog_state(("laser_scan",), False, ("camera_image",)) == STATE_STALE
    assert safe_command(1.0, cmd, STATE_STALE, lim, 0.5) == MotorCommand(1.0, 0.0, 0.0)


def test_a_stuck_gyro_parts_from_a_turning_compass_and_is_refused():
    bounds = ImuBounds(max_yaw_rate=5.0, max_abs_heading=2 * math.pi,
                       max_heading_jump=math.radians(15))
    still = Received("imu")
    for i in range(100):  # a standing robot's constant stream is fine
        still = admit(still, ImuReading(0.02 * i, 0.3, 0.0), bounds)
    assert still.rejected == 0
    r = Received("imu")
    for i in range(100):  # the compass turns at 0.5 rad/s, the gyro repeats 0.0
        r = admit(r, ImuReading(0.02 * i, 0.01 * i, 0.0), bounds)
    first = 100 - r.rejected  # accepted until the two are 15 deg (0.26 rad) apart
    assert 25 <= first <= 28 and "from the gyro's prediction" in r.last_error
