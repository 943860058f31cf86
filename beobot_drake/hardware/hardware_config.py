"""Hardware deployment settings (DESIGN.md "Hardware deployment").

LCM bus (Drake's ``DrakeLcmParams``), channel names, the safety watchdog, the
robot's command limits and the drivers' device parameters. Sensor rates are not repeated here: the
watchdog reads each sensor's period from the scenario's station timing, so the
brain's schedule and the staleness limits come from one place.

No ``from __future__ import annotations`` here: ``yaml_load_typed`` needs
real types in the dataclass fields.
"""

import math
from dataclasses import dataclass, field

from pydrake.lcm import DrakeLcmParams

from beobot_drake.station_ports import SENSOR_PORTS

# ttl=0 keeps multicast on this machine; raise it to reach other hosts.
DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"


@dataclass
class ChannelNames:
    """LCM channel of each message; one bus carries them all."""

    camera: str = "CAMERA"
    laser_scan: str = "LASER_SCAN"
    # The low laser (issue 17) sends the same laser_scan_t on its own channel.
    low_laser_scan: str = "LOW_LASER_SCAN"
    imu: str = "IMU"
    wheel_encoders: str = "WHEEL_ENCODERS"
    motor_command: str = "MOTOR_COMMAND"
    estop: str = "ESTOP"
    status: str = "STATUS"

    def for_port(self, port: str) -> str:
        """The channel that feeds station output ``port`` (``camera_image`` -> ``camera``)."""
        return self.camera if port == "camera_image" else getattr(self, port)


@dataclass
class CommandLimits:
    """What the wheelchair base may be asked for (§4: 0.89 m/s top speed)."""

    max_speed: float = 0.89
    max_reverse_speed: float = 0.3
    # About the yaw rate of full opposite wheel speeds over a 0.52 m track, derated.
    max_yaw_rate: float = 1.5


@dataclass
class WatchdogConfig:
    """Zero velocity when a required sensor is stale or the e-stop is engaged; a speed
    cap when a sensor the brain can drive without is stale (§3.2.3, last paragraph)."""

    # A sensor is stale when its newest accepted message is older than
    # stale_factor x its period, and never later than max_stale (s): a sensor
    # configured slower than that cannot guard a moving robot.
    stale_factor: float = 3.0
    max_stale: float = 0.5
    # How often the watchdog looks at the sensors (s); detection lags by at most this.
    period: float = 0.01
    # Stale: zero velocity. The lasers guard against collisions; odometry
    # (encoders + IMU) carries every local map.
    required_sensors: list[str] = field(
        default_factory=lambda: [p for p in SENSOR_PORTS if p != "camera_image"])
    # A station without one of these never moves: the LRF is the only guard
    # against collisions (§3.2.2); the low laser may be off (the paper's robot).
    stop_if_absent: list[str] = field(default_factory=lambda: ["laser_scan"])
    # Stale: the brain drives on (road following and localization degrade to
    # odometry) but at most degraded_max_speed (m/s), the LRF still guarding.
    degraded_sensors: list[str] = field(default_factory=lambda: ["camera_image"])
    degraded_max_speed: float = 0.5
    # Heartbeat (STATUS channel) period, s.
    status_period: float = 0.1


@dataclass
class HokuyoConfig:
    """Hokuyo UTM-30LX over SCIP 2.0 (§3.2.2: 270 deg, 1081 steps, 30 m)."""

    host: str = "192.168.0.10"
    port: int = 10940
    first_step: int = 0
    last_step: int = 1080
    front_step: int = 540
    steps_per_rev: int = 1440
    cluster: int = 1
    # Readings below this many millimetres are device error codes, not ranges.
    error_below_mm: int = 20
    range_min: float = 0.1
    range_max: float = 30.0
    # Time from the start of a sweep to the reading's arrival; the stamp is
    # arrival minus this (one 25 ms sweep at 40 Hz, measured by Hokuyo).
    sweep_latency: float = 0.025
    socket_timeout: float = 2.0


@dataclass
class SerialConfig:
    """The IMU / motor controller board on a serial port."""

    device: str = "/dev/ttyUSB0"
    baud: int = 115200


@dataclass
class HardwareConfig:
    """Everything the hardware station, the watchdog and the drivers need."""

    # The bus: Drake's DrakeLcmParams (lcm_url, channel_suffix, defer_initialization).
    lcm: DrakeLcmParams = field(default_factory=lambda: DrakeLcmParams(lcm_url=DEFAULT_LCM_URL))
    channels: ChannelNames = field(default_factory=ChannelNames)
    watchdog: WatchdogConfig = field(default_factory=WatchdogConfig)
    limits: CommandLimits = field(default_factory=CommandLimits)
    # Larger messages are rejected before decoding (a 320x240 RGB frame is 230 kB).
    max_message_bytes: int = 1 << 20
    # Motor commands go out at this period (s), after the watchdog.
    command_period: float = 0.02
    # Encoder counters are read and published at this period (s).
    encoder_period: float = 0.02
    # The motor controller (the serial board, or the sim driver standing in for
    # it) stops the motors when its newest command is older than this (s).
    motor_command_timeout: float = 0.25
    hokuyo: HokuyoConfig = field(default_factory=HokuyoConfig)
    # The low laser (issue 17): a Hokuyo UST-10LX (270 deg, 1081 steps, 10 m) on SCIP 2.0.
    low_hokuyo: HokuyoConfig = field(default_factory=lambda: HokuyoConfig(
        host="192.168.0.11", range_max=10.0))
    serial: SerialConfig = field(default_factory=SerialConfig)
    # The camera YAML from ``beobot calibrate-camera`` (README "Calibrate a new robot's
    # camera"), or "" for road.geometry.horizon_row as configured: its horizon row is the
    # road modules' on the hardware path (``beobot deploy --camera`` sets it).
    camera_calibration: str = ""


def validate_hardware(c: HardwareConfig, source: str = "hardware") -> None:
    """Raise ``ValueError`` naming ``source``, the key and the value of a bad setting."""

    def bad(key: str, value: object, why: str) -> ValueError:
        return ValueError(f"{source}: {key} = {value!r}: {why}")

    for key in ("command_period", "encoder_period", "motor_command_timeout"):
        v = getattr(c, key)
        if not (v > 0 and math.isfinite(v)):
            raise bad(key, v, "must be a finite number > 0")
    w = c.watchdog
    if not w.stale_factor >= 1.0:
        raise bad("watchdog.stale_factor", w.stale_factor, "must be >= 1")
    for key in ("period", "status_period"):
        if not getattr(w, key) > 0:
            raise bad(f"watchdog.{key}", getattr(w, key), "must be > 0")
    for key in ("required_sensors", "degraded_sensors", "stop_if_absent"):
        for s in getattr(w, key):
            if s not in SENSOR_PORTS:
                raise bad(f"watchdog.{key}", s, f"unknown sensor; valid: {SENSOR_PORTS}")
    both = set(w.required_sensors) & set(w.degraded_sensors)
    if both:
        raise bad("watchdog.degraded_sensors", sorted(both), "also in required_sensors")
    if not (w.max_stale > 0 and 0 <= w.degraded_max_speed <= c.limits.max_speed):
        raise bad("watchdog.max_stale/degraded_max_speed", (w.max_stale, w.degraded_max_speed),
                  "need max_stale > 0 and 0 <= degraded_max_speed <= limits.max_speed")
    lim = c.limits
    for key in ("max_speed", "max_reverse_speed", "max_yaw_rate"):
        v = getattr(lim, key)
        if not (v >= 0 and math.isfinite(v)):
            raise bad(f"limits.{key}", v, "must be a finite number >= 0")
    if c.max_message_bytes < 64:
        raise bad("max_message_bytes", c.max_message_bytes, "must be >= 64")
    names = [getattr(c.channels, f) for f in ChannelNames.__dataclass_fields__]
    if len(set(names)) != len(names) or not all(names):
        raise bad("channels", names, "channel names must be non-empty and distinct")
    for key in ("hokuyo", "low_hokuyo"):
        h = getattr(c, key)
        if not 0 <= h.first_step <= h.front_step <= h.last_step or h.cluster < 1:
            raise bad(f"{key}.first_step/front_step/last_step/cluster",
                      (h.first_step, h.front_step, h.last_step, h.cluster),
                      "need 0 <= first <= front <= last and cluster >= 1")
