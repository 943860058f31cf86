"""Visual road recognition parameters (§3.2.1, Figs. 6-10, Eqs. 5-7).

Defaults are the paper's values, and where the paper is silent the original
implementation's (DESIGN.md "Defaults where the paper is silent"), for
320x240 frames; pixel thresholds are in pixels of such a frame. No
``from __future__ import annotations``: ``yaml_load_typed`` needs real types.

The horizon row is calibration. DESIGN.md quotes y = 130 (horizon) and 150
(support line) for the original robot's camera. The simulated camera is
level and 1.17 m up, so its horizon is the principal row: Drake's
``CameraInfo`` puts it at (H - 1) / 2 = 119.5 (pixel centres), and half a
pixel matters for shallow road edges (each crosses the horizon 1-2 px off
per half row). The support line is always ``support_offset_px`` (20,
§3.2.1, Fig. 8) below the horizon.
"""

import math
from dataclasses import dataclass, field

from beobot_drake.timing_config import Latency, Timing

VP_ANGLE_MODES = ("intrinsics", "paper")
LATERAL_REFERENCES = ("centre", "lock")
# "coverage" is the paper's fitness; "dashes" also passes evenly spaced dashes.
FITNESS_MODES = ("coverage", "dashes")
# "fixed": the VP lies on the calibrated horizon (the paper); "estimate": its
# row follows the live lines' crossings, filtered over time.
VP_ROW_MODES = ("fixed", "estimate")


@dataclass
class RoadGeometryConfig:
    """Image geometry every stage shares: the calibrated horizon (§3.2.1).

    The lens' field of view is the camera's own (``station.camera.fov_deg``).
    """

    horizon_row: float = 119.5
    support_offset_px: float = 20.0
    # Not the paper's (README "departures"): "estimate" reports the tracked VP
    # at the row where the live lines cross (``vp_row_filter``), the median of
    # the last vp_row_window per-frame crossings within vp_row_max_offset_px
    # of horizon_row and at most vp_row_max_age_s old. Segment filtering and
    # voting keep the calibrated horizon. It is spelled road.geometry.vp_row
    # so the tracking module, which reads only the geometry, sees it.
    vp_row: str = "fixed"
    vp_row_window: int = 9
    vp_row_max_offset_px: float = 40.0
    vp_row_max_age_s: float = 1.0

    @property
    def support_row(self) -> float:
        """The horizon support line (§3.2.1, Fig. 8): 20 px below the horizon."""
        return self.horizon_row + self.support_offset_px


@dataclass
class CannyConfig:
    """Canny edge map on luminance (§3.2.1, Fig. 6; 3 ms in Fig. 10)."""

    aperture: int = 7
    # 400 * 7^2: the original threshold, scaled for the 7x7 Sobel kernel.
    high_threshold: float = 19600.0
    low_ratio: float = 0.4
    # L1 gradient (|gx| + |gy|), OpenCV's default: on the campus renders it keeps more
    # of the faint road-flank edges than L2, and real photos do as well with either.
    l2_gradient: bool = False
    timing: Timing = field(default_factory=lambda: Timing(
        after="camera", latency=Latency(kind="fixed", mean=0.003)))


@dataclass
class HoughConfig:
    """OpenCV probabilistic Hough segments (§3.2.1)."""

    rho_px: float = 1.0
    theta_deg: float = 1.0
    threshold: int = 10
    min_length_px: float = 5.0
    max_gap_px: float = 2.0


@dataclass
class SegmentFilterConfig:
    """Drop segments above the horizon, near vertical or near horizontal (§3.2.1).

    A kept segment lies below the horizon with at least one endpoint below
    the support line; its angle from the image x axis must be outside
    [vertical_min_deg, 180 - vertical_min_deg] and farther than
    ``horizontal_max_deg`` from horizontal.
    """

    vertical_min_deg: float = 80.0
    horizontal_max_deg: float = 10.0


@dataclass
class VotingConfig:
    """VP voting on the horizon (Eqs. 5-6, Fig. 7), as fractions of the image width W.

    Candidates run from -W/4 to W + W/4 every W/16 (25 for W = 320); a segment
    votes (1 - d/mu) |s| for a candidate within ``window_px`` of its horizon
    intercept, mu = W/8 (Eq. 5); the prior from the previous VP is
    max(prior_floor, 1 - |p - psi_prev| / (W/4)) (Eq. 6).
    """

    spacing_frac: float = 1.0 / 16.0
    margin_frac: float = 1.0 / 4.0
    mu_frac: float = 1.0 / 8.0
    window_px: float = 10.0
    prior_scale_frac: float = 1.0 / 4.0
    prior_floor: float = 0.1


@dataclass
class DashFitnessConfig:
    """Fitness of a dashed marking (``fitness_mode = "dashes"``; not the paper's).

    Along the line, edge runs of at least ``dash_min_px`` samples (after
    closing holes of up to ``close_px``) are dashes. Mapped to ground
    distance (proportional to 1 / (row - horizon) for a flat road), their
    starts must repeat with a period whose coefficient of variation is at
    most ``max_period_cv``, over at least ``min_dashes`` dashes. Each dash
    then covers its whole period: fitness = dashes x period / visible ground
    span, where the span starts where a dash would be ``dash_min_px`` long.
    """

    min_dashes: int = 3
    dash_min_px: int = 3
    close_px: int = 2
    max_period_cv: float = 0.4


@dataclass
class LineExtractionConfig:
    """Road lines from the winning VP's segments, least squares and fitness (§3.2.1)."""

    # A segment joins a line when both its ends lie within merge_px of it, or
    # within straddle_px on opposite sides of it.
    merge_px: float = 5.0
    straddle_px: float = 7.0
    # A line must be longer than this (px) between the support line and its
    # bottom point (the paper's "at least 50 edgels").
    min_length_px: float = 50.0
    # Only edge runs at least this long (px) along the line count for fitness.
    run_min_px: int = 5
    # Texture check: the lines shifted by this much must not hold more than
    # shift_max_ratio of the line's own edge pixels.
    shift_px: int = 4
    shift_max_ratio: float = 0.5
    min_fitness: float = 0.5
    # A snapped line is refitted to the edgels within this many columns of it.
    refine_px: int = 1
    # "coverage": the paper's edge-run coverage. "dashes": a line failing it
    # may pass as evenly spaced dashes (``DashFitnessConfig``, ``dash_fitness``).
    fitness_mode: str = "coverage"
    dashes: DashFitnessConfig = field(default_factory=DashFitnessConfig)


@dataclass
class FullPipelineConfig:
    """The full recognition pipeline (Fig. 6 top; 40 ms, skipped when busy, Fig. 10)."""

    hough: HoughConfig = field(default_factory=HoughConfig)
    segments: SegmentFilterConfig = field(default_factory=SegmentFilterConfig)
    voting: VotingConfig = field(default_factory=VotingConfig)
    lines: LineExtractionConfig = field(default_factory=LineExtractionConfig)
    timing: Timing = field(default_factory=lambda: Timing(
        after="road_canny", latency=Latency(kind="fixed", mean=0.040), busy_policy="skip"))


@dataclass
class TrackingConfig:
    """Road line tracking (Fig. 6 bottom, Fig. 8; 5 ms, every frame, Fig. 10)."""

    # Each end point shifts by +-search_px every step_px: 11 x 11 = 121 hypotheses.
    search_px: int = 10
    step_px: int = 2
    # A new line goes live after more than live_after scores >= live_score and
    # is dropped if that has not happened within tentative_frames frames.
    live_after: int = 5
    live_score: float = 0.5
    tentative_frames: int = 7
    # A live line is dropped when drop_count of its last drop_window scores
    # are below drop_score.
    drop_window: int = 7
    drop_count: int = 5
    drop_score: float = 0.3
    # A detector line matching a tracked one (sum of end point distances, px)
    # is merged into it; tracked lines closer than duplicate_px are duplicates.
    merge_px: float = 7.0
    duplicate_px: float = 3.0
    # Edge maps kept for projecting full-pipeline lines forward (§3.2.1):
    # the full pipeline's 40 ms cover at most two 30 Hz frames.
    edge_buffer: int = 3
    # Without live lines, the latest full-pipeline VP is passed on if it is
    # at most this old (s).
    full_vp_max_age_s: float = 0.25
    timing: Timing = field(default_factory=lambda: Timing(
        after="road_canny", latency=Latency(kind="fixed", mean=0.005)))


@dataclass
class HeadingConfig:
    """Road heading from the VP, the IMU and the lateral lock (§3.2.1, Fig. 9, Eq. 7).

    ``vp_angle_mode`` "intrinsics" converts the VP column with the pinhole
    model, atan((u - cx) / fx); "paper" uses the paper's linear 0.16875
    deg/px. The paper is inconsistent here (DESIGN.md "Brain modules"):
    0.16875 deg/px puts the image edge at 27 deg, a 54 deg lens, not the
    60 deg lens it names; the pinhole model is exact for a known camera.
    """

    vp_angle_mode: str = "intrinsics"
    deg_per_px: float = 0.16875
    # Histogram filter over the last history VP headings (§3.2.1).
    history: int = 100
    bins: int = 72
    window_bins: int = 3
    stable_fraction: float = 0.75
    reject_rad: float = math.radians(30.0)
    # The estimate needs at least this many samples before it is first set.
    min_samples: int = 30
    # This many consecutive rejected readings mean the road itself turned:
    # they replace the history.
    reject_reset_samples: int = 60
    # Lateral lock (§3.2.1, Fig. 9) and its reset (§4.2, Fig. 26).
    mm_per_px: float = 9.525
    long_g_m: float = 7.2
    # The lock resets when the deviation has held within reset_tol_m of one
    # value at least reset_min_m from the lock for reset_hold_s seconds, or
    # when none of the locked lines has been seen for relock_after_s.
    reset_min_m: float = 0.5
    reset_tol_m: float = 0.15
    reset_hold_s: float = 5.0
    relock_after_s: float = 1.0
    # "lock" is the paper's: hold the lateral position the lock was taken at.
    # "centre" re-anchors the lock on the road centre whenever a road line is
    # seen on each side of the robot, with the two innermost such lines
    # between min_road_width_m and max_road_width_m apart.
    lateral_reference: str = "centre"
    min_road_width_m: float = 3.0
    max_road_width_m: float = 12.0
    timing: Timing = field(default_factory=lambda: Timing(
        after="imu", latency=Latency(kind="fixed", mean=0.0)))


@dataclass
class RoadConfig:
    """All of visual road recognition: four TimedModules (Fig. 10) and their stages."""

    geometry: RoadGeometryConfig = field(default_factory=RoadGeometryConfig)
    canny: CannyConfig = field(default_factory=CannyConfig)
    full: FullPipelineConfig = field(default_factory=FullPipelineConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    heading: HeadingConfig = field(default_factory=HeadingConfig)


def validate_road_config(config: RoadConfig, source: str = "road") -> None:
    """Raise ``ValueError`` naming ``source``, the key and the value of a bad setting."""

    def bad(key: str, value: object, why: str) -> ValueError:
        return ValueError(f"{source}.{key} = {value!r}: {why}")

    if config.canny.aperture not in (3, 5, 7):
        raise bad("canny.aperture", config.canny.aperture, "must be 3, 5 or 7 (OpenCV Sobel)")
    if not 0.0 < config.canny.low_ratio <= 1.0:
        raise bad("canny.low_ratio", config.canny.low_ratio, "must be in (0, 1]")
    if config.heading.lateral_reference not in LATERAL_REFERENCES:
        raise bad("heading.lateral_reference", config.heading.lateral_reference,
                  f"must be one of {', '.join(LATERAL_REFERENCES)}")
    if not 0.0 < config.heading.min_road_width_m < config.heading.max_road_width_m:
        raise bad("heading.min_road_width_m", config.heading.min_road_width_m,
                  f"must be > 0 and < heading.max_road_width_m "
                  f"({config.heading.max_road_width_m!r})")
    if config.heading.vp_angle_mode not in VP_ANGLE_MODES:
        raise bad("heading.vp_angle_mode", config.heading.vp_angle_mode,
                  f"must be one of {', '.join(VP_ANGLE_MODES)}")
    lines = config.full.lines
    if lines.fitness_mode not in FITNESS_MODES:
        raise bad("full.lines.fitness_mode", lines.fitness_mode,
                  f"must be one of {', '.join(FITNESS_MODES)}")
    dashes = lines.dashes
    if dashes.min_dashes < 2 or dashes.dash_min_px < 1 or dashes.close_px < 0:
        raise bad("full.lines.dashes", (dashes.min_dashes, dashes.dash_min_px, dashes.close_px),
                  "min_dashes must be >= 2, dash_min_px >= 1 and close_px >= 0")
    g = config.geometry
    if g.vp_row not in VP_ROW_MODES:
        raise bad("geometry.vp_row", g.vp_row, f"must be one of {', '.join(VP_ROW_MODES)}")
    if g.vp_row_window < 1 or not g.vp_row_max_offset_px > 0 or not g.vp_row_max_age_s > 0:
        raise bad("geometry.vp_row_window",
                  (g.vp_row_window, g.vp_row_max_offset_px, g.vp_row_max_age_s),
                  "vp_row_window must be >= 1, vp_row_max_offset_px and vp_row_max_age_s > 0")
    t = config.tracking
    if t.step_px <= 0 or t.search_px < 0:
        raise bad("tracking.step_px", (t.search_px, t.step_px),
                  "search_px must be >= 0 and step_px > 0")
    if t.edge_buffer < 1:
        raise bad("tracking.edge_buffer", t.edge_buffer, "must be >= 1")
    h = config.heading
    if h.bins < h.window_bins or h.window_bins < 1:
        raise bad("heading.window_bins", h.window_bins, f"must be in [1, bins = {h.bins}]")
    if h.history < 1 or not 0 < h.min_samples <= h.history:
        raise bad("heading.min_samples", h.min_samples,
                  f"must be in [1, history = {h.history}]")
    if h.long_g_m <= 0 or h.mm_per_px <= 0:
        raise bad("heading.long_g_m", (h.long_g_m, h.mm_per_px),
                  "long_g_m and mm_per_px must be > 0")
