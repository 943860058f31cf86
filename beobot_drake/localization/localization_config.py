"""Fused odometry and MCL parameters (§3.1). No ``from __future__``: yaml_load_typed.

Defaults are the paper's values; where it is silent they are the original
implementation's (DESIGN.md "Defaults where the paper is silent", Localizer)
or, failing that, stated as choices in the field comments. Landmark and gist
configs live with their own modules.
"""

import math
from dataclasses import dataclass, field

from beobot_drake.timing_config import Timing, periodic


@dataclass
class OdometryConfig:
    """Kalman filter of wheel encoders and IMU, state (heading θ, distance d) (§3.1).

    The geometry defaults match the station's ``EncoderConfig`` (4096 ticks
    per revolution) and ``DriveConfig`` (wheel radius 0.17 m, half track
    0.26 m). Noises are per-update standard deviations of the filter's
    model, not of the simulated sensors.
    """

    ticks_per_rev: int = 4096
    wheel_radius: float = 0.17
    half_track: float = 0.26
    # Modulus of the hardware tick counters (a 32-bit register); 0 = they never wrap.
    tick_wrap: int = 2**32
    # Compass measurement noise; wider than the sensor's 0.5° to absorb its
    # bias and the ferrous disturbances of §3.
    compass_std: float = math.radians(2.0)
    # Gyro rate noise (rad/s), including the rate change within one 15 Hz period
    # (the filter sees a single 50 Hz sample per update).
    gyro_std: float = math.radians(1.0)
    # Differential-encoder heading error from wheel slip, rad per sqrt(m) driven.
    encoder_yaw_std: float = 0.02
    # Encoder distance error from slip, m per sqrt(m) driven.
    encoder_distance_std: float = 0.01
    # An IMU reading older than this is ignored: encoders only.
    imu_timeout_s: float = 0.2
    # Heading used when the first encoder reading comes without an IMU (rad).
    initial_heading: float = 0.0
    timing: Timing = field(default_factory=lambda: periodic(15.0))


@dataclass
class MclConfig:
    """Monte-Carlo localization on the topological map (§3.1, Eqs. 1 and 4).

    ``init_mode`` is ``known_start`` (all particles at the start arc length)
    or ``uniform`` (random segment, random fraction, as §3.1's random
    particles).
    """

    num_particles: int = 100
    # Motion noise per odometry update (§3.1: 3 cm, a sixth of a step).
    motion_sigma_m: float = 0.03
    # Dead-reckoning error = distance / 20, at least 5 cm (original implementation).
    dead_reckoning_fraction: float = 0.05
    dead_reckoning_min_m: float = 0.05
    # Within this distance of a segment end a particle stands on the junction.
    junction_threshold_m: float = 0.05
    # Resample when more than 75% of the particles lie within the 60 cm robot width.
    collapse_fraction: float = 0.75
    collapse_width_m: float = 0.60
    # Resampling draws 95% by weight and 5% at random (§3.1).
    resample_by_weight_fraction: float = 0.95
    # Also resample when the effective sample size falls below this fraction of N
    # (standard importance resampling; the paper is silent, see mcl.py).
    resample_ess_fraction: float = 0.5
    # Landmark likelihood σ as a fraction of the map diagonal (§3.1, Eq. 4)...
    landmark_sigma_fraction: float = 0.05
    # ...unless this is > 0 (m). Our matches land within 2 m of the truth
    # (tests/test_landmarks.py: median 0.31 m, max 1.48 m), so σ = 1 m says what
    # a match knows; the paper's 5% of a 322 m route diagonal is 16 m.
    # Set 0 to use the paper's fraction.
    landmark_sigma_m: float = 1.0
    # Eq. 4 plus this constant: p(o|x) = ε + (1 − ε) P(|X| > |s − s_o|), the
    # chance that the match is a look-alike and says nothing about x (the
    # robust mixture of Thrun et al., Probabilistic Robotics §6.3). With the
    # 1 m σ, a wrong match without it moves a converged cloud onto itself:
    # ATHL's landmark #1471, matched 4.7 and 8.2 m after its recording spot,
    # put the estimate 6.9 m behind. 0 is the paper's Eq. 4.
    landmark_outlier_prob: float = 0.02
    # When resampling adds the 5% new particles: "landmark" only after a
    # landmark match, drawn around it (sensor resetting; odometry and Eq. 1
    # cannot tell uniform random particles in the right segment from good
    # ones, so injecting them on every 30 Hz resample drowns the cloud within
    # seconds), or "always": uniform, every resample (§3.1 read literally).
    random_injection: str = "landmark"
    # u_t near junctions: the road direction this far behind/ahead also counts.
    junction_window_m: float = 3.0
    # u_t = d_t cos(θ_t − θψ) with θψ the road direction at each particle (§3.1);
    # False: u_t = d_t (for an odometry heading that is not absolute).
    road_projection: bool = True
    # The estimate is valid while 75% of the particles lie within this width.
    valid_spread_m: float = 3.0
    # "best_particle" is §3.1's estimate; "cluster_mean" (default) is the
    # weighted mean of the particles within estimate_window_m of the particle
    # whose window holds the most weight.
    estimate_mode: str = "cluster_mean"
    estimate_window_m: float = 2.0
    init_mode: str = "known_start"
    timing: Timing = field(default_factory=lambda: periodic(30.0, latency=0.0005))


RANDOM_INJECTION = ("landmark", "always")
INIT_MODES = ("known_start", "uniform")
ESTIMATE_MODES = ("cluster_mean", "best_particle")


def validate_mcl_config(config: MclConfig, source: str = "MclConfig") -> None:
    """Raise ``ValueError`` naming ``source``, the key and the value of a bad setting."""

    def bad(key: str, value: object, why: str) -> ValueError:
        return ValueError(f"{source}.{key} = {value!r}: {why}")

    for key, valid in (("init_mode", INIT_MODES), ("estimate_mode", ESTIMATE_MODES),
                       ("random_injection", RANDOM_INJECTION)):
        if getattr(config, key) not in valid:
            raise bad(key, getattr(config, key), f"must be one of {', '.join(valid)}")
    n = config.num_particles
    if not (isinstance(n, int) and not isinstance(n, bool) and n >= 2):
        raise bad("num_particles", n, "must be an integer >= 2")
    for key in ("collapse_fraction", "resample_by_weight_fraction",
                "resample_ess_fraction", "landmark_outlier_prob"):
        if not 0.0 <= getattr(config, key) <= 1.0:
            raise bad(key, getattr(config, key), "must be in [0, 1]")
