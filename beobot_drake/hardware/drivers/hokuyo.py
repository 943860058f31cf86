"""``beobot driver hokuyo``: a Hokuyo UTM/UST laser over SCIP 2.0 on TCP -> ``LASER_SCAN``.

``--low`` runs the same driver for the low laser (issue 17: a UST-10LX 0.25 m
up, ``hardware.low_hokuyo``) on ``LOW_LASER_SCAN``, same ``laser_scan_t``.

Switches the laser on (``BM``), then either streams (``MD``, continuous) or
polls (``GD``, one scan per request). Each reply is checked line by line
(``scip2.parse_reply``); a reply with a bad checksum or layout is counted in
``rejected`` and not published. Readings become metres with REP-117 codes:
device error codes (below ``error_below_mm``) NaN, below ``range_min`` -inf,
above ``range_max`` +inf. Angles are REP-103: step ``front_step`` is straight
ahead and steps count counter-clockwise. The stamp is the arrival time minus
``sweep_latency`` on the shared clock.
"""

from __future__ import annotations

import math
import socket
from collections.abc import Callable

import numpy as np
from pydrake.lcm import DrakeLcmInterface

from beobot_drake.hardware.converters import encode_laser_scan
from beobot_drake.hardware.drivers.scip2 import (
    STATUS_LASER_ALREADY_ON,
    STATUS_OK,
    STATUS_SCAN_DATA,
    ScipError,
    ScipReply,
    parse_reply,
    scan_command,
)
from beobot_drake.hardware.hardware_config import HokuyoConfig
from beobot_drake.hardware.station_clock import wall_utime
from beobot_drake.messages import LaserScan

MODES = ("md", "gd")


def ranges_m(ranges_mm: np.ndarray, config: HokuyoConfig) -> np.ndarray:
    """Device millimetres -> metres with REP-117 codes for the invalid readings."""
    r = ranges_mm.astype(float) * 1e-3
    out = r.copy()
    out[r < config.range_min] = -math.inf
    out[r > config.range_max] = math.inf
    out[ranges_mm < config.error_below_mm] = math.nan
    return out


def scan_message(reply: ScipReply, config: HokuyoConfig, stamp: float) -> LaserScan:
    """A data reply as a ``LaserScan`` (stamp in the caller's time base)."""
    expected = (config.last_step - config.first_step) // config.cluster + 1
    if reply.ranges_mm is None or reply.ranges_mm.size != expected:
        n = None if reply.ranges_mm is None else reply.ranges_mm.size
        raise ScipError(f"SCIP reply {reply.echo!r}: {n} ranges, expected {expected}")
    res = 2.0 * math.pi / config.steps_per_rev
    # A cluster's reading belongs to the middle of its steps.
    first = config.first_step + 0.5 * (config.cluster - 1)
    return LaserScan(stamp=stamp, angle_min=(first - config.front_step) * res,
                     angle_increment=config.cluster * res,
                     ranges=ranges_m(reply.ranges_mm, config),
                     range_min=config.range_min, range_max=config.range_max)


class HokuyoDriver:
    """Reads scans from a SCIP 2.0 laser at ``config.host:port``, publishes on ``channel``."""

    def __init__(self, config: HokuyoConfig, bus: DrakeLcmInterface, *,
                 channel: str = "LASER_SCAN", mode: str = "md",
                 clock: Callable[[], int] = wall_utime) -> None:
        if mode not in MODES:
            raise ValueError(f"hokuyo driver: mode {mode!r}: expected one of {MODES}")
        self.config = config
        self._bus = bus
        self._channel = channel
        self._mode = mode
        self._clock = clock
        self._sock: socket.socket | None = None
        self._buffer = b""
        self.published = 0
        self.rejected = 0
        self.last_error = ""

    def connect(self) -> None:
        """Open the TCP link and switch the laser on; in ``md`` mode start streaming."""
        c = self.config
        try:
            self._sock = socket.create_connection((c.host, c.port), timeout=c.socket_timeout)
        except OSError as err:
            raise ConnectionError(f"hokuyo driver: cannot connect to {c.host}:{c.port}: "
                                  f"{err}") from None
        self._request(b"BM\n", (STATUS_OK, STATUS_LASER_ALREADY_ON))
        if self._mode == "md":
            self._request(self._scan_command(), (STATUS_OK,))

    def close(self) -> None:
        if self._sock is not None:
            try:
                self._sock.sendall(b"QT\n")
            except OSError:
                pass  # the link is already gone; nothing to stop
            self._sock.close()
            self._sock = None

    def step(self) -> bool:
        """Get one scan and publish it; False (and counted) if the reply was rejected."""
        if self._mode == "gd":
            self._send(self._scan_command())
        block = self._next_block()
        utime = self._clock()
        try:
            reply = parse_reply(block)
            if reply.status not in (STATUS_OK, STATUS_SCAN_DATA):
                raise ScipError(f"SCIP reply {reply.echo!r}: status {reply.status!r}")
            stamp_utime = utime - round(self.config.sweep_latency * 1e6)
            scan = scan_message(reply, self.config, stamp_utime * 1e-6)
        except ScipError as err:
            self.rejected += 1
            self.last_error = str(err)
            return False
        self._bus.Publish(self._channel, encode_laser_scan(scan, utime=stamp_utime,
                                                           seq=self.published))
        self.published += 1
        return True

    def run(self, max_scans: int = 0) -> int:
        """Publish scans until ``max_scans`` (0: until the link closes or Ctrl-C)."""
        self.connect()
        try:
            while max_scans == 0 or self.published < max_scans:
                self.step()
        except KeyboardInterrupt:
            pass
        finally:
            self.close()
        return self.published

    def _scan_command(self) -> bytes:
        c = self.config
        return scan_command(self._mode.upper(), c.first_step, c.last_step, c.cluster)

    def _send(self, data: bytes) -> None:
        if self._sock is None:
            raise ConnectionError("hokuyo driver: not connected (call connect first)")
        self._sock.sendall(data)

    def _request(self, command: bytes, ok: tuple[bytes, ...]) -> ScipReply:
        self._send(command)
        reply = parse_reply(self._next_block())
        if reply.echo != command.rstrip(b"\n") or reply.status not in ok:
            raise ConnectionError(f"hokuyo driver: {command!r} answered {reply.echo!r} with "
                                  f"status {reply.status!r}")
        return reply

    def _next_block(self) -> bytes:
        """The next reply block (up to the empty line) from the socket."""
        assert self._sock is not None
        while b"\n\n" not in self._buffer:
            chunk = self._sock.recv(65536)
            if not chunk:
                raise ConnectionError(f"hokuyo driver: {self.config.host}:{self.config.port} "
                                      "closed the connection")
            self._buffer += chunk
        block, self._buffer = self._buffer.split(b"\n\n", 1)
        return block
