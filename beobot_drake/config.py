"""The ``Scenario`` dataclass tree (DESIGN.md "Conventions").

One tree covers every rate, latency and parameter; defaults are the paper's
values. Each package owns its records (``sensors/sensor_config.py``,
``world/world_config.py``, ...); this module assembles them. Loading a file,
``--set a.b=c`` overlays and validation are in ``scenario_loading.py``.

No ``from __future__ import annotations`` here: ``yaml_load_typed`` needs
real types in the dataclass fields.
"""

from dataclasses import dataclass, field

from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig
from pydrake.visualization import VisualizationConfig

from beobot_drake.driver.driver_config import ManualDriverConfig
from beobot_drake.hardware.hardware_config import HardwareConfig
from beobot_drake.localization.localization_config import MclConfig, OdometryConfig
from beobot_drake.navigation.goal_config import GoalManagerConfig
from beobot_drake.navigation.grid_config import GridMapConfig
from beobot_drake.navigation.map_lateral_config import MapLateralConfig
from beobot_drake.navigation.planner_config import PlannerConfig
from beobot_drake.perception.features_config import FeaturesConfig, SegmentClassifierConfig
from beobot_drake.perception.landmark_config import LandmarkConfig
from beobot_drake.perception.road.road_config import RoadConfig
from beobot_drake.plant.drive_config import DriveConfig
from beobot_drake.sensors.sensor_config import CameraConfig, EncoderConfig, ImuConfig, LrfConfig
from beobot_drake.training_config import TrainingConfig
from beobot_drake.world.world_config import CrowdConfig, WorldConfig

DRIVERS = ("manual", "autonomous")


@dataclass
class StationConfig:
    camera: CameraConfig = field(default_factory=CameraConfig)
    lrf: LrfConfig = field(default_factory=LrfConfig)
    # The second, low planar laser (issue 17; §4.2: the 0.60 m LRF misses bench seats,
    # planters and short posts): a Hokuyo UST-10LX class scanner 0.25 m up (the robot's
    # ``low_lrf`` frame), 10 m range. ``enabled=false`` is the paper's single-LRF robot.
    low_lrf: LrfConfig = field(default_factory=lambda: LrfConfig(range_max=10.0))
    imu: ImuConfig = field(default_factory=ImuConfig)
    encoders: EncoderConfig = field(default_factory=EncoderConfig)
    drive: DriveConfig = field(default_factory=DriveConfig)


SIM_EXECUTORS = ("parallel", "inline")
# Seeds feed 32-bit generators (Drake's RandomGenerator, NumPy's SeedSequence
# words) after per-module offsets; 2**31 leaves room for those.
SEED_LIMIT = 2**31


@dataclass
class SimConfig:
    """Integration and execution of the diagram (DESIGN.md "Parallel execution").

    ``executor``: ``parallel`` runs the computes of modules whose declared
    latency is at least ``parallel_min_latency`` on ``compute_threads`` worker
    threads, and the camera render (when the camera has a latency) in a worker
    process; ``inline`` runs everything on the simulator's thread. Both give
    the same run. ``inline`` is the default because on the 2-core host it was
    as fast and used less CPU (README "Parallel execution").
    """

    # Drake's integrator settings (ApplySimulatorConfig): RK3 with error control,
    # as fast as it can. The explicit lateral damper of the drive needs
    # max_step_size <= station.drive.mass / lateral_damping (0.01 s).
    simulator: SimulatorConfig = field(default_factory=lambda: SimulatorConfig(
        integration_scheme="runge_kutta3", max_step_size=0.01, accuracy=1e-3,
        use_error_control=True, target_realtime_rate=0.0, publish_every_time_step=False))
    # The station plant (AddMultibodyPlant): continuous, driven by the wheelchair forces.
    plant: MultibodyPlantConfig = field(default_factory=lambda: MultibodyPlantConfig(
        time_step=0.0, discrete_contact_approximation=""))
    collision_period: float = 0.05
    ground_truth_period: float = 1.0 / 30.0
    executor: str = "inline"
    compute_threads: int = 6
    parallel_min_latency: float = 0.004


@dataclass
class NavigationConfig:
    """Local navigation (§3.2.2, §3.2.3): grid map, planner, goal manager."""

    grid: GridMapConfig = field(default_factory=GridMapConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    goal: GoalManagerConfig = field(default_factory=GoalManagerConfig)
    map_lateral: MapLateralConfig = field(default_factory=MapLateralConfig)


@dataclass
class LocalizationConfig:
    """Vision localization (§3.1): odometry, front end, segments, landmarks, MCL, training."""

    odometry: OdometryConfig = field(default_factory=OdometryConfig)
    features: FeaturesConfig = field(default_factory=FeaturesConfig)
    segments: SegmentClassifierConfig = field(default_factory=SegmentClassifierConfig)
    landmarks: LandmarkConfig = field(default_factory=LandmarkConfig)
    mcl: MclConfig = field(default_factory=MclConfig)
    training: TrainingConfig = field(default_factory=TrainingConfig)


@dataclass
class Scenario:
    """Everything a run needs. Defaults are the paper's values."""

    random_seed: int = 0
    route: str = "ATHL"
    crowd: str = "low"
    driver: str = "manual"
    # Stop after this many sim seconds; 0 runs until the finish (or timeout).
    duration: float = 0.0
    # Start this far along the route instead of at its start node.
    start_offset_m: float = 0.0
    # Give up after route length / speed x this factor.
    timeout_factor: float = 3.0
    oracles: list[str] = field(default_factory=list)
    # Sensor faults the sim station injects, as ``beobot simulate --fault`` specs
    # (``beobot_drake/faults/fault_spec.py``), e.g. ``camera:black@120+30``.
    faults: list[str] = field(default_factory=list)
    world: WorldConfig = field(default_factory=WorldConfig)
    station: StationConfig = field(default_factory=StationConfig)
    manual_driver: ManualDriverConfig = field(default_factory=ManualDriverConfig)
    crowd_model: CrowdConfig = field(default_factory=CrowdConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    road: RoadConfig = field(default_factory=RoadConfig)
    localization: LocalizationConfig = field(default_factory=LocalizationConfig)
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    hardware: HardwareConfig = field(default_factory=HardwareConfig)
    # The Meshcat view of ``--meshcat``/``--record`` (ApplyVisualizationConfig): the
    # illustration geometry at 32 Hz; the Meshcat itself is ``start_meshcat``'s.
    visualization: VisualizationConfig = field(default_factory=lambda: VisualizationConfig(
        publish_period=1 / 32, publish_proximity=False, publish_contacts=False,
        publish_inertia=False, enable_meshcat_creation=False))
