"""Device drivers against stand-ins: a SCIP 2.0 responder on 127.0.0.1, an MP4, a pseudo-tty."""

import math
import os
import select
import socket
import threading
from functools import reduce

import cv2
import numpy as np
import pytest
from drake import lcmt_image_array
from pydrake.lcm import DrakeLcm

from beobot_drake.cli import main as beobot
from beobot_drake.datasets.shared_data import shared_data_dir
from beobot_drake.hardware.converters import (
    decode_imu,
    decode_laser_scan,
    decode_wheel_encoders,
    encode_motor_command,
)
from beobot_drake.hardware.drivers.beobot_board import BeobotBoardProtocol
from beobot_drake.hardware.drivers.camera import CameraDriver
from beobot_drake.hardware.drivers.hokuyo import HokuyoDriver
from beobot_drake.hardware.drivers.scip2 import ScipError, decode_values, parse_reply
from beobot_drake.hardware.drivers.serial_driver import SerialDriver
from beobot_drake.hardware.drivers.serial_port import open_serial
from beobot_drake.hardware.hardware_config import HokuyoConfig
from beobot_drake.hardware.image_codec import check_image_array
from beobot_drake.hardware.station_clock import StationClock
from beobot_drake.messages import MotorCommand

DATA = shared_data_dir()
VIDEO = DATA / "images" / "udacity_lanelines" / "test_videos" / "solidWhiteRight.mp4"
CLOCK0 = StationClock(0)


def _collect(bus: DrakeLcm, channel: str) -> list[bytes]:
    got: list[bytes] = []
    bus.Subscribe(channel, got.append)
    return got


# ---- SCIP 2.0 responder, written from the protocol description ---------------------------
def _sum(b: bytes) -> bytes:
    return bytes([(sum(b) & 0x3F) + 0x30])


def _chars(value: int, n: int) -> bytes:
    return bytes(((value >> (6 * (n - 1 - i))) & 0x3F) + 0x30 for i in range(n))


def _data_reply(echo: bytes, status: bytes, stamp_ms: int, mm: list[int],
                corrupt: bool = False) -> bytes:
    out = echo + b"\n" + status + _sum(status) + b"\n"
    stamp = _chars(stamp_ms, 4)
    out += stamp + _sum(stamp) + b"\n"
    blob = b"".join(_chars(v, 3) for v in mm)
    for i in range(0, len(blob), 64):
        block = blob[i:i + 64]
        check = _sum(block)
        if corrupt and i == 128:
            check = bytes([check[0] ^ 0x01])
        out += block + check + b"\n"
    return out + b"\n"


def _ranges_mm(k: int) -> list[int]:
    mm = [1000 + 10 * i + k for i in range(1081)]
    mm[0], mm[1], mm[2] = 5, 50, 60000  # error code, too close, beyond range_max
    return mm


class ScipResponder(threading.Thread):
    """Answers BM, MD (continuous, ``scans`` of them, the third with a bad checksum), GD, QT."""

    def __init__(self, scans: int) -> None:
        super().__init__(daemon=True)
        self.server = socket.create_server(("127.0.0.1", 0))
        self.port = self.server.getsockname()[1]
        self.scans = scans
        self.commands: list[bytes] = []

    def run(self) -> None:
        conn, _ = self.server.accept()
        buf = b""
        with conn:
            while True:
                chunk = conn.recv(4096)
                if not chunk:
                    return
                buf += chunk
                while b"\n" in buf:
                    line, buf = buf.split(b"\n", 1)
                    self.commands.append(line)
                    if line in (b"BM", b"QT"):
                        conn.sendall(line + b"\n00P\n\n")
                        if line == b"QT":
                            return
                    elif line.startswith(b"MD"):
                        conn.sendall(line + b"\n00P\n\n")
                        for k in range(self.scans):
                            conn.sendall(_data_reply(line, b"99", 1000 + 25 * k, _ranges_mm(k),
                                                     corrupt=k == 2))
                    elif line.startswith(b"GD"):
                        conn.sendall(_data_reply(line, b"00", 7, _ranges_mm(0)))
                    else:
                        conn.sendall(line + b"\n0Ee\n\n")


def test_scip_value_decoding_matches_the_protocol_examples():
    assert decode_values(b"CB", 2).tolist() == [1234]
    assert decode_values(b"1Dh", 3).tolist() == [5432]
    assert decode_values(_chars(262143, 3) + _chars(0, 3), 3).tolist() == [262143, 0]
    with pytest.raises(ScipError, match="multiple of 3"):
        decode_values(b"1D", 3)
    reply = parse_reply(_data_reply(b"GD0000000201", b"00", 99, [1, 2, 3])[:-2])
    assert (reply.status, reply.timestamp_ms, reply.ranges_mm.tolist()) == (b"00", 99, [1, 2, 3])
    bad = _data_reply(b"GD0000000201", b"00", 99, [1, 2, 3]).replace(b"00P", b"00Q")[:-2]
    with pytest.raises(ScipError, match="status line"):
        parse_reply(bad)


def _check_scan(data: bytes, k: int, config: HokuyoConfig) -> None:
    scan, _ = decode_laser_scan(data, "LASER_SCAN", CLOCK0)
    mm = np.array(_ranges_mm(k))
    assert np.isnan(scan.ranges[0]) and scan.ranges[1] == -math.inf and scan.ranges[2] == math.inf
    np.testing.assert_allclose(scan.ranges[3:], mm[3:] * 1e-3, rtol=1e-6)
    assert scan.angle_min == pytest.approx(-math.radians(135), abs=1e-6)
    assert scan.angle_increment == pytest.approx(math.radians(0.25), rel=1e-6)
    assert (scan.range_min, scan.range_max) == pytest.approx((config.range_min, 30.0))


def test_hokuyo_md_stream_parses_scans_and_rejects_a_bad_checksum():
    server = ScipResponder(scans=5)
    server.start()
    bus = DrakeLcm("memq://")
    got = _collect(bus, "LASER_SCAN")
    config = HokuyoConfig(host="127.0.0.1", port=server.port)
    ticks = iter(range(10**6, 10**9, 50_000))
    driver = HokuyoDriver(config, bus, mode="md", clock=lambda: next(ticks))
    assert driver.run(max_scans=4) == 4
    server.join(timeout=5)
    assert server.commands[:2] == [b"BM", b"MD0000108001000"] and server.commands[-1] == b"QT"
    assert driver.rejected == 1 and "checksum" in driver.last_error
    bus.HandleSubscriptions(0)
    assert len(got) == 4
    for data, k in zip(got, (0, 1, 3, 4), strict=True):  # scan 2 failed its checksum
        _check_scan(data, k, config)
    # One clock reading per reply (every 50 ms here), minus the sweep latency.
    stamps = [decode_laser_scan(d, "LASER_SCAN", CLOCK0)[0].stamp for d in got]
    assert stamps == pytest.approx(np.array([1.0, 1.05, 1.15, 1.2]) - config.sweep_latency)


def test_hokuyo_gd_polls_one_scan_per_request():
    server = ScipResponder(scans=0)
    server.start()
    bus = DrakeLcm("memq://")
    got = _collect(bus, "LASER_SCAN")
    driver = HokuyoDriver(HokuyoConfig(host="127.0.0.1", port=server.port), bus, mode="gd")
    assert driver.run(max_scans=2) == 2
    server.join(timeout=5)
    assert server.commands == [b"BM", b"GD0000108001", b"GD0000108001", b"QT"]
    bus.HandleSubscriptions(0)
    assert len(got) == 2 and driver.rejected == 0


def test_hokuyo_driver_low_runs_the_low_laser_on_its_channel(capsys):
    """Issue 17: ``beobot driver hokuyo --low`` reads ``hardware.low_hokuyo`` and publishes
    on ``LOW_LASER_SCAN`` (the default is the LRF's ``hardware.hokuyo``, ``LASER_SCAN``)."""
    server = ScipResponder(scans=0)
    server.start()
    assert beobot(["driver", "hokuyo", "--low", "--set", "hardware.low_hokuyo.host=127.0.0.1",
                   "--set", f"hardware.low_hokuyo.port={server.port}", "--mode", "gd",
                   "--scans", "2", "--lcm-url", "memq://"]) == 0
    server.join(timeout=5)
    assert server.commands == [b"BM", b"GD0000108001", b"GD0000108001", b"QT"]
    assert "published 2 scans on LOW_LASER_SCAN" in capsys.readouterr().out


def test_camera_driver_publishes_the_video_at_30_hz_as_320x240():
    assert VIDEO.is_file(), f"test data missing: {VIDEO} (see ../shared/data/README.md)"
    bus = DrakeLcm("memq://")
    got = _collect(bus, "CAMERA")
    driver = CameraDriver(str(VIDEO), bus, clock=lambda: 5_000_000)
    assert driver.run(max_frames=4, realtime=False) == 4
    bus.HandleSubscriptions(0)
    cap = cv2.VideoCapture(str(VIDEO))
    for k, data in enumerate(got):
        raw, seq = check_image_array(data, "CAMERA", CLOCK0, width=320, height=240)
        assert seq == k and raw.stamp == pytest.approx(5.0 + k * 0.033333, abs=1e-6)
        img = lcmt_image_array.decode(data).images[0]
        rgb = np.frombuffer(img.data, np.uint8).reshape(240, 320, 3)
        ok, frame = cap.read()
        assert ok
        expected = cv2.cvtColor(cv2.resize(frame, (320, 240), interpolation=cv2.INTER_AREA),
                                cv2.COLOR_BGR2RGB)
        np.testing.assert_array_equal(rgb, expected)
    assert len(got) == 4 and frame.shape[:2] == (540, 960)  # it really was resized


def test_camera_driver_rejects_a_missing_file():
    with pytest.raises(FileNotFoundError, match="no-such.mp4"):
        CameraDriver("no-such.mp4", DrakeLcm("memq://"))


def _nmea(body: str) -> bytes:
    check = reduce(lambda a, b: a ^ b, body.encode(), 0)
    return f"${body}*{check:02X}\r\n".encode()


def _read_line(fd: int, timeout: float = 1.0) -> bytes:
    out = b""
    while not out.endswith(b"\n"):
        ready, _, _ = select.select([fd], [], [], timeout)
        assert ready, f"no line from the driver (got {out!r})"
        out += os.read(fd, 256)
    return out


def test_serial_board_driver_over_a_pseudo_terminal():
    master, slave = os.openpty()
    fd = open_serial(os.ttyname(slave), 115200)
    bus = DrakeLcm("memq://")
    imu, enc = _collect(bus, "IMU"), _collect(bus, "WHEEL_ENCODERS")
    now = [2_000_000]
    driver = SerialDriver(fd, BeobotBoardProtocol(), bus, command_timeout=0.1,
                          clock=lambda: now[0])
    try:
        os.write(master, _nmea("IMU,0.5,-0.1,0.2,0.0,9.8") + _nmea("ENC,1200,-35")
                 + _nmea("IMU,0.6,-0.1,0.2,0.0,9.8").replace(b"0.6", b"0.7")  # bad checksum
                 + _nmea("IMU,nan,0,0,0,0") + b"$garbage\r\n")
        for _ in range(3):
            driver.step(timeout=0.05)
        bus.HandleSubscriptions(0)
        assert len(imu) == 1 and len(enc) == 1 and driver.rejected == 3
        reading, _ = decode_imu(imu[0], "IMU", CLOCK0)
        assert (reading.stamp, reading.heading, reading.yaw_rate, reading.accel) == (
            2.0, 0.5, -0.1, (0.2, 0.0, 9.8))
        ticks, _ = decode_wheel_encoders(enc[0], "WHEEL_ENCODERS", CLOCK0)
        assert (ticks.left_ticks, ticks.right_ticks) == (1200, -35)

        bus.Publish("MOTOR_COMMAND", encode_motor_command(MotorCommand(0, 0.5, -0.2),
                                                          utime=now[0], seq=0))
        driver.step(timeout=0.0)
        assert _read_line(master) == _nmea("CMD,0.500,-0.200")
        now[0] += 150_000  # no command for longer than the 0.1 s timeout
        driver.step(timeout=0.0)
        assert _read_line(master) == _nmea("CMD,0.000,0.000")
        driver.step(timeout=0.0)  # stopped once, not on every step
        assert not select.select([master], [], [], 0.05)[0]
    finally:
        os.close(fd)
        os.close(slave)
        os.close(master)
