"""Path generation parameters (§3.2.3, Eqs. 9-12). No ``from __future__``: yaml_load_typed.

Paper values where the paper gives them; the rest are marked as this
project's choices. Lengths in metres unless the name says ``cells`` (one
cell of the 15 cm local map, §3.2.2).
"""

from dataclasses import dataclass, field

from beobot_drake.timing_config import Latency, Timing


@dataclass
class RobotConfig:
    """Footprint and drive limits the planner assumes (models/beobot2.sdf, station.drive).

    The footprint is a square centred on the robot origin (§3.2: "60 cm in
    length and width"); the limits match ``DriveConfig`` (0.89 m/s top speed,
    1 m/s² wheel acceleration, 0.26 m half track, 0.25 s motor lag).
    """

    length: float = 0.60
    width: float = 0.60
    half_track: float = 0.26
    top_speed: float = 0.89
    max_wheel_accel: float = 1.0
    motor_time_constant: float = 0.25


@dataclass
class AStarConfig:
    """A* over the local map with the consistency bias of Eq. 9."""

    # Eq. 9's bias term; off gives plain A* on B (for comparisons).
    consistency_bias: bool = True
    # "zeros out the bias if the distance to the closest obstacle is less than two unit pixels".
    bias_free_cells: float = 2.0
    # "all F(i, j) values are capped at 0.99" for cells that are not fully occupied.
    max_cost: float = 0.99


@dataclass
class ElasticBandConfig:
    """Modified elastic band (Quinlan and Khatib 1993), Eqs. 10-12."""

    iterations: int = 20  # tmax
    max_obstacle_cells: float = 5.0  # m of Eq. 11
    weight_start: float = 0.2  # W0; W_t = W0 (1 - t / tmax), 0.2 -> 0.01
    # Project choices: Eq. 11 diverges as |C| -> 0, so |C| is floored here;
    # the closest obstacle is sought among this many nearest scan points of
    # each path point, after merging scan points closer than ``merge_cells``.
    min_distance_cells: float = 1.0
    candidates: int = 24
    merge_cells: float = 0.34


@dataclass
class DwaConfig:
    """Dynamic window approach (Fox, Burgard and Thrun 1997) as §3.2.3 uses it.

    All values are project choices except the execution delay: one 50 ms
    motor command period plus the planner's 12 ms latency (§3.2.3, Fig. 14).
    """

    execution_delay_s: float = 0.062
    # Simulated time after the delay: long enough to brake from top speed to rest.
    horizon_s: float = 1.8
    step_s: float = 0.05
    # A command is admissible if holding it this long and then braking is collision free
    # (at least one replanning period, so braking stays available next time).
    commit_s: float = 0.2
    # Candidate wheel speed targets per wheel (the window is wheel speeds +- a * tau).
    wheel_samples: int = 9
    # Turn-rate limit (rad/s): "aligned to the goal direction, usually in less than 2 s".
    max_omega: float = 1.2
    # Footprint inflation for collision tests; must cover half the footprint's motion per step.
    safety_margin_m: float = 0.05
    # The heading objective compares the heading this long into the arc with the target heading.
    heading_time_s: float = 0.6
    heading_weight: float = 1.0
    speed_weight: float = 0.5
    clearance_weight: float = 0.3
    clearance_cap_m: float = 0.5
    # Rotation rate (rad/s) in place, toward the target, when nothing in the window is admissible.
    fallback_rate: float = 0.6
    # Obstacle raster for the cheap clearance bounds (exact checks follow).
    raster_cell_m: float = 0.075
    # Moving obstacles (passive safety, see dwa.py): clearance from the footprint,
    # growing by rate * t + accel * t^2 / 2 over the prediction time t (velocity
    # error; walkers changing course, as by stepping aside); the error allowed in
    # a mover's speed (the tracker's velocity error is 0.1 m/s median, 0.3 m/s at
    # the 90th percentile in the §4.2 crowd); the robot counts as moving at an
    # obstacle above fault_speed_mps (the collision log's at-fault rule uses
    # 0.05 m/s) and must have been at rest rest_guard_s before a predicted contact.
    moving_margin_m: float = 0.1
    moving_margin_rate: float = 0.05
    moving_margin_accel: float = 0.3
    moving_speed_margin_mps: float = 0.3
    fault_speed_mps: float = 0.04
    rest_guard_s: float = 0.2


@dataclass
class TrackerConfig:
    """Moving obstacles from consecutive scans (``obstacle_tracker.py``; project values).

    Sized for the §4.2 crowd: people are 0.5 m across and walk at about
    1.3 m/s; two walking abreast make one 1.2 m segment.
    """

    # Jump distance segmentation: neighbouring endpoints farther apart start a new segment.
    segment_gap_m: float = 0.2
    # Larger segments (walls, hedges, buildings) stay static obstacles.
    max_extent_m: float = 1.4
    min_points: int = 3
    max_range_m: float = 8.0
    # Association gate between a track's predicted centroid and a segment centroid.
    gate_m: float = 0.6
    # Centroid noise of an unoccluded segment; white-noise acceleration density (m^2/s^3).
    measurement_sigma_m: float = 0.05
    accel_noise: float = 2.0
    initial_speed_sigma: float = 1.5
    # Tracks restart after a scan gap this long; a track survives this many missed scans.
    max_gap_s: float = 0.3
    max_misses: int = 3
    # A confirmed track (this many updates) moves when its speed is at least
    # moving_speed_mps and speed_sigmas standard deviations of its estimate.
    confirm_hits: int = 3
    moving_speed_mps: float = 0.3
    speed_sigmas: float = 1.0
    # A segment shows an object's near side only; a moving one is taken to reach at
    # least this far (m) from the segment centroid: a person's 0.25 m radius.
    min_radius_m: float = 0.25


@dataclass
class PlannerConfig:
    """Everything ``PathPlanner`` needs (§3.2.3)."""

    robot: RobotConfig = field(default_factory=RobotConfig)
    astar: AStarConfig = field(default_factory=AStarConfig)
    elastic_band: ElasticBandConfig = field(default_factory=ElasticBandConfig)
    dwa: DwaConfig = field(default_factory=DwaConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    # "creates a straightforward path ... until it is directly in front of a
    # wall, within two robot lengths" (robot centre to wall).
    wall_stop_m: float = 1.2
    # "truly stuck" (project values): nothing safe to do for this long with
    # less than this much odometry progress -> spin 360 degrees at spin_rate.
    stuck_time_s: float = 3.0
    stuck_progress_m: float = 0.15
    spin_rate: float = 0.8
    # Project choices: the "first step" of the smoothed path is the point this
    # far along it; the target speed tapers to stop at the path end.
    lookahead_m: float = 1.2
    approach_decel: float = 0.5
    # Mode labels: "avoid" when the smoothed path bends this far off the straight
    # line to its end; "yield" when a moving obstacle holds the command to this speed.
    avoid_deviation_m: float = 0.3
    yield_speed_mps: float = 0.2
    # Cells outside the goal's road corridor (NavGoal.corridor) weigh this in
    # A* (unknown cells weigh 0.99): a detour off the road is taken only when
    # the road itself is blocked. 0 ignores the corridor (§3.2.3 as written).
    corridor_cost: float = 0.99
    # Triggered by the grid map output, 12 ms for A* + EB + DWA (§3.2.3, Fig. 14).
    timing: Timing = field(
        default_factory=lambda: Timing(after="grid_map", latency=Latency(mean=0.012)))
