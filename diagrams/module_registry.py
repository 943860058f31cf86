"""Which TimedModules a scenario runs: the one list of them (DESIGN.md "Brain modules").

Each entry is a ``ModuleSpec``: the module's class, which names the module
and its subsystem and output port (``TimedModule.NAME``, ``SUBSYSTEM``,
``OUTPUT``), its declared timing, and how the brain builds it. The static
schedule is resolved and validated from these entries before any module is
built (``scenario_schedule``: ``beobot schedule`` needs no campus and no
trained artifacts); the brain then builds its modules from the same entries
with the resolved timing (``diagrams/brain.py``). The station's sensors and
the manual driver are listed for the schedule; the station and the closed
loop build them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from beobot_drake.config import Scenario
from beobot_drake.schedule import ModuleTiming, ScheduleEntry, build_schedule
from beobot_drake.systems.camera import CameraSampler
from beobot_drake.systems.features import FeatureExtractor
from beobot_drake.systems.goal_manager import GoalManagerSystem
from beobot_drake.systems.grid_map import GridMap
from beobot_drake.systems.imu import ImuSensor
from beobot_drake.systems.landmark_matcher import LandmarkMatcher
from beobot_drake.systems.lrf import LaserScanner, LowLaserScanner
from beobot_drake.systems.manual_driver import ManualDriver
from beobot_drake.systems.map_lateral import MapLateralSystem
from beobot_drake.systems.mcl import MonteCarloLocalizer
from beobot_drake.systems.odometry import FusedOdometry
from beobot_drake.systems.oracles import OracleLocation, OracleRoad
from beobot_drake.systems.path_planner import PathPlannerSystem
from beobot_drake.systems.road_canny import RoadCanny
from beobot_drake.systems.road_full import RoadFull
from beobot_drake.systems.road_heading import RoadHeading
from beobot_drake.systems.road_tracking import RoadTracking
from beobot_drake.systems.segment_classifier import SegmentClassifierSystem
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.vision_artifacts import VisionArtifacts
from beobot_drake.world.topological_map import Route

MOTOR_COMMAND_PERIOD = 0.05  # 20 Hz, DESIGN.md port table
# The road oracle stands in for road_heading, which the IMU triggers (§3.2.1).
ORACLE_ROAD_TIMING = Timing(after="imu")


@dataclass(frozen=True)
class BrainParts:
    """What building the brain's modules needs besides the scenario."""

    route: Route
    artifacts: VisionArtifacts | None
    trace: TimingTrace | None
    # The map's building outlines (N, 5) for the map-lateral matcher; none: it never
    # has an estimate.
    buildings: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))


@dataclass(frozen=True)
class ModuleSpec:
    """One module of a scenario: its class, its declared timing and its builder.

    ``make(resolved timing, parts)`` builds the module; None for the modules
    the station or the closed loop build (the sensors, the manual driver).
    """

    system: type[TimedModule]
    declared: Timing
    make: Callable[[Timing, BrainParts], TimedModule] | None = None

    @property
    def name(self) -> str:
        return self.system.NAME

    def build(self, schedule: dict[str, ScheduleEntry], parts: BrainParts) -> TimedModule:
        """The module with its timing resolved by ``schedule``."""
        if self.make is None:
            raise ValueError(f"module {self.name!r} is built by the station or the closed loop")
        return self.make(schedule[self.name].resolved_timing(self.declared), parts)


def scenario_specs(s: Scenario) -> list[ModuleSpec]:
    """The modules ``s`` runs, in the order the timeline charts list them."""
    st = s.station
    specs = []
    if st.camera.enabled:
        specs.append(ModuleSpec(CameraSampler, st.camera.timing))
    if st.lrf.enabled:
        specs.append(ModuleSpec(LaserScanner, st.lrf.timing))
    if st.low_lrf.enabled:
        specs.append(ModuleSpec(LowLaserScanner, st.low_lrf.timing))
    specs.append(ModuleSpec(ImuSensor, st.imu.timing))
    if s.driver == "manual":
        specs.append(ModuleSpec(ManualDriver, s.manual_driver.timing))
        if manual_localizes(s):
            specs += localizer_specs(s)
    else:
        specs += brain_specs(s)
    return specs


def scenario_schedule(s: Scenario) -> dict[str, ScheduleEntry]:
    """The validated static schedule of ``s``, by module name."""
    specs = scenario_specs(s)
    present = {spec.name for spec in specs}
    modules = [ModuleTiming(spec.name, _without_lost_trigger(spec.declared, present),
                            spec.system.SUBSYSTEM, spec.system.OUTPUT) for spec in specs]
    return {e.name: e for e in build_schedule(modules)}


def manual_localizes(s: Scenario) -> bool:
    """A manual run also runs the brain's localization (``manual_driver.localize``)."""
    return s.driver == "manual" and s.manual_driver.localize and "location" not in s.oracles


def brain_specs(s: Scenario) -> list[ModuleSpec]:
    """The autonomous brain's modules (DESIGN.md "Brain modules"), oracles swapped in."""
    nav, road, seed = s.navigation, s.road, s.random_seed
    specs = [_odometry(s)]
    if "road" in s.oracles:
        specs.append(ModuleSpec(OracleRoad, ORACLE_ROAD_TIMING, lambda t, p: OracleRoad(
            route=p.route, timing=t, long_g_m=road.heading.long_g_m, trace=p.trace)))
    elif s.station.camera.enabled:
        specs += [
            ModuleSpec(RoadCanny, road.canny.timing, lambda t, p: RoadCanny(
                timing=t, config=road, trace=p.trace, seed=seed)),
            ModuleSpec(RoadFull, road.full.timing, lambda t, p: RoadFull(
                timing=t, config=road, trace=p.trace, seed=seed)),
            ModuleSpec(RoadTracking, road.tracking.timing, lambda t, p: RoadTracking(
                timing=t, config=road, trace=p.trace, seed=seed)),
            ModuleSpec(RoadHeading, road.heading.timing, lambda t, p: RoadHeading(
                timing=t, camera_fov_deg=s.station.camera.fov_deg, config=road, trace=p.trace,
                seed=seed))]
    if "location" in s.oracles:
        specs.append(ModuleSpec(OracleLocation, s.localization.mcl.timing,
                                lambda t, p: OracleLocation(route=p.route, timing=t,
                                                            trace=p.trace)))
    else:
        specs += _localization(s)
    if nav.map_lateral.enabled and s.station.lrf.enabled:
        specs.append(ModuleSpec(MapLateralSystem, nav.map_lateral.timing,
                                lambda t, p: MapLateralSystem(
                                    route=p.route, buildings=p.buildings,
                                    config=nav.map_lateral, timing=t,
                                    lrf_mount_x=nav.grid.lrf_mount_x, trace=p.trace,
                                    seed=seed)))
    return specs + [
        ModuleSpec(GoalManagerSystem, nav.goal.timing, lambda t, p: GoalManagerSystem(
            route=p.route, config=nav.goal, timing=t, trace=p.trace, seed=seed)),
        ModuleSpec(GridMap, nav.grid.timing, lambda t, p: GridMap(
            config=nav.grid, timing=t, trace=p.trace, seed=seed)),
        ModuleSpec(PathPlannerSystem, nav.planner.timing, lambda t, p: PathPlannerSystem(
            config=nav.planner, timing=t, trace=p.trace, seed=seed))]


def localizer_specs(s: Scenario) -> list[ModuleSpec]:
    """The brain's localization alone (§3.1): fused odometry, vision, MCL."""
    return [_odometry(s), *_localization(s)]


def _odometry(s: Scenario) -> ModuleSpec:
    cfg = s.localization.odometry
    return ModuleSpec(FusedOdometry, cfg.timing, lambda t, p: FusedOdometry(
        config=cfg, timing=t, trace=p.trace, seed=s.random_seed))


def _localization(s: Scenario) -> list[ModuleSpec]:
    """Vision localization after the fused odometry (§3.1): features, segment classifier
    and landmark matcher when the camera is on, then MCL. Both drivers run it (§4.1
    evaluates it on driven routes)."""
    loc, seed = s.localization, s.random_seed
    specs = []
    if s.station.camera.enabled:
        specs += [
            ModuleSpec(FeatureExtractor, loc.features.timing, lambda t, p: FeatureExtractor(
                config=loc.features, timing=t, trace=p.trace, seed=seed)),
            ModuleSpec(SegmentClassifierSystem, loc.segments.timing,
                       lambda t, p: SegmentClassifierSystem(
                           classifier=_artifacts(p).classifier, timing=t, trace=p.trace,
                           seed=seed)),
            ModuleSpec(LandmarkMatcher, loc.landmarks.timing, lambda t, p: LandmarkMatcher(
                database=_artifacts(p).landmarks, config=loc.landmarks, timing=t,
                trace=p.trace, seed=seed))]
    return specs + [ModuleSpec(MonteCarloLocalizer, loc.mcl.timing,
                               lambda t, p: MonteCarloLocalizer(
                                   route=p.route, config=loc.mcl, start_s=s.start_offset_m,
                                   timing=t, trace=p.trace, seed=seed))]


def _artifacts(parts: BrainParts) -> VisionArtifacts:
    if parts.artifacts is None:
        raise ValueError("vision localization needs trained artifacts (beobot train); "
                         "or run with --oracle location")
    return parts.artifacts


def _without_lost_trigger(t: Timing, present: set[str]) -> Timing:
    """A module whose ``after:`` trigger is absent falls back to a period (§3.2.3, last part:
    a module that loses its sensor triggers on another event)."""
    if t.after and t.after not in present:
        return replace(t, after="", period=t.period or MOTOR_COMMAND_PERIOD)
    return t
