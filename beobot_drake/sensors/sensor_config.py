"""Station sensor parameters: camera, LRF, IMU and wheel encoders (§3, §4).

Defaults are the paper's robot. Each ``validate_*`` raises ``ValueError``
naming ``source``, the key and the value; ``config.py`` puts these records in
the ``Scenario`` tree (``station.camera``, ``station.lrf``, ...). No ``from
__future__ import annotations``: ``yaml_load_typed`` needs real types.
"""

import math
from dataclasses import dataclass, field

from beobot_drake.timing_config import Timing, periodic


@dataclass
class CameraConfig:
    """Front camera, 320x240, 60 deg lens, 30 Hz (§3.2.1, §4).

    ``timing.latency`` is the camera's own delay from exposure to delivery. A
    real USB/FireWire camera of the Beobot class has about one frame (e.g.
    ``latency.mean=0.03``), and with a latency the frame renders in a worker
    process while the simulator advances (``sim.executor: parallel``). The
    default stays the ideal camera (0, rendered at the trigger): the brain was
    tuned with it, and with 30 ms it drove off the road on ATHL in both seeds
    tried (README "Parallel execution").
    """

    enabled: bool = True
    width: int = 320
    height: int = 240
    fov_deg: float = 60.0
    timing: Timing = field(default_factory=lambda: periodic(30.0))
    # Plausibility (issue 14): width x height is the declared size; a frame whose
    # pixels span fewer grey levels than this is blank (black, covered lens) and dropped.
    min_contrast: int = 8


@dataclass
class LrfConfig:
    """Hokuyo UTM-30LX class LRF: 270 deg, 1081 beams, 30 m, 20 Hz (§3.2.2, §4)."""

    enabled: bool = True
    fov_deg: float = 270.0
    num_beams: int = 1081
    range_min: float = 0.1
    range_max: float = 30.0
    range_noise_std: float = 0.01
    dropout_prob: float = 0.002
    timing: Timing = field(default_factory=lambda: periodic(20.0))
    # Plausibility (issue 14): num_beams and range_min/range_max are the declared
    # bounds; a scan with more beams than this fraction without a usable range
    # (NaN, -inf, 0, below range_min) is a blind or covered laser and is dropped.
    max_invalid_fraction: float = 0.5


@dataclass
class ImuConfig:
    """Compass + gyro at 50 Hz (§3, MicroStrain 3DM-GX2 class)."""

    heading_noise_std: float = math.radians(0.5)
    heading_bias: float = math.radians(1.0)
    gyro_noise_std: float = math.radians(0.2)
    gyro_bias: float = math.radians(0.05)
    accel_noise_std: float = 0.05
    timing: Timing = field(default_factory=lambda: periodic(50.0))
    # Plausibility (issue 14): gyro range (rad/s), compass range (rad), and the
    # largest step of the compass against the integrated gyro between samples (rad).
    max_yaw_rate: float = 5.0
    max_abs_heading: float = 2.0 * math.pi
    max_heading_jump: float = math.radians(15.0)


@dataclass
class EncoderConfig:
    """Quadrature wheel encoders, cumulative ticks (§3.1)."""

    ticks_per_rev: int = 4096
    # Per-wheel tick-to-distance scale error (wheel radius calibration), drawn
    # once per run; ground slip itself is station.drive.wheel_slip_std.
    scale_error_std: float = 0.01
    # Plausibility (issue 14): the fastest a wheel counter can count (ticks/s);
    # the 0.89 m/s top speed on 0.17 m wheels is about 3,400.
    max_tick_rate: float = 12000.0


def validate_camera_config(config: CameraConfig, source: str = "camera") -> None:
    """Raise ``ValueError`` naming ``source``, the key and the value of a bad setting."""
    if config.width < 2 or config.height < 2:
        raise ValueError(f"{source}.width/height = {(config.width, config.height)!r}: "
                         "must be >= 2")
    if not 1.0 < config.fov_deg < 170.0:
        raise ValueError(f"{source}.fov_deg = {config.fov_deg!r}: must be in (1, 170)")


def validate_lrf_config(config: LrfConfig, source: str = "lrf") -> None:
    """Raise ``ValueError`` naming ``source``, the key and the value of a bad setting."""
    checks = [
        ("num_beams", config.num_beams, config.num_beams >= 2, "must be >= 2"),
        ("fov_deg", config.fov_deg, 0.0 < config.fov_deg <= 360.0, "must be in (0, 360]"),
        ("range_min", config.range_min, 0 < config.range_min < config.range_max,
         "need 0 < range_min < range_max"),
        ("range_noise_std", config.range_noise_std, config.range_noise_std >= 0.0,
         "must be >= 0"),
        ("dropout_prob", config.dropout_prob, 0.0 <= config.dropout_prob <= 1.0,
         "must be in [0, 1]"),
    ]
    for name, value, ok, rule in checks:
        if not ok:
            raise ValueError(f"{source}.{name} = {value!r}: {rule}")
