"""Which TimedModules a scenario contains, with their declared timing.

DESIGN.md "Brain modules" and "Station and brain ports": the one place that
names every module of the diagram, its subsystem (for the Fig. 5/10/12/14
charts) and its output port. Later modules (road, localization, navigation)
add their rows here.
"""

from dataclasses import replace

from beobot_drake.config import Scenario, Timing
from beobot_drake.schedule import ModuleTiming, ScheduleEntry, build_schedule


def scenario_modules(s: Scenario) -> list[ModuleTiming]:
    """The modules ``s`` runs, in the order the timeline charts list them."""
    st = s.station
    mods = []
    if st.camera.enabled:
        mods.append(ModuleTiming("camera", st.camera.timing, "station", "camera_image"))
    if st.lrf.enabled:
        mods.append(ModuleTiming("lrf", st.lrf.timing, "station", "laser_scan"))
    mods.append(ModuleTiming("imu", st.imu.timing, "station", "imu"))
    if s.driver == "manual":
        mods.append(ModuleTiming("manual_driver", s.manual_driver.timing, "driver",
                                 "motor_command"))
        if manual_localizes(s):
            mods += [_odometry(s), *localization_modules(s)]
    else:
        mods += brain_modules(s)
    present = {m.name for m in mods}
    return [replace(m, timing=_without_lost_trigger(m.timing, present)) for m in mods]


def brain_modules(s: Scenario) -> list[ModuleTiming]:
    """The autonomous brain's modules (DESIGN.md "Brain modules"), oracles swapped in."""
    loc, nav, road = s.localization, s.navigation, s.road
    camera = s.station.camera.enabled
    mods = [_odometry(s)]
    if "road" in s.oracles:
        mods.append(ModuleTiming("oracle_road", ORACLE_ROAD_TIMING, "oracle", "road_estimate"))
    elif camera:
        mods += [ModuleTiming("road_canny", road.canny.timing, "road", "edge_map"),
                 ModuleTiming("road_full", road.full.timing, "road", "road_lines_full"),
                 ModuleTiming("road_tracking", road.tracking.timing, "road", "road_lines"),
                 ModuleTiming("road_heading", road.heading.timing, "road", "road_estimate")]
    if "location" in s.oracles:
        mods.append(ModuleTiming("oracle_location", loc.mcl.timing, "oracle", "location"))
    else:
        mods += localization_modules(s)
    mods += [ModuleTiming("goal_manager", nav.goal.timing, "navigation", "nav_goal"),
             ModuleTiming("grid_map", nav.grid.timing, "navigation", "local_map"),
             ModuleTiming("path_planner", nav.planner.timing, "navigation", "motor_command")]
    return mods


def manual_localizes(s: Scenario) -> bool:
    """A manual run also runs the brain's localization (``manual_driver.localize``)."""
    return s.driver == "manual" and s.manual_driver.localize and "location" not in s.oracles


def _odometry(s: Scenario) -> ModuleTiming:
    return ModuleTiming("odometry", s.localization.odometry.timing, "localization", "odometry")


def localization_modules(s: Scenario) -> list[ModuleTiming]:
    """Vision localization after the fused odometry (§3.1): the vision modules when the
    camera is on, then MCL. Both drivers run it (§4.1 evaluates it on driven routes)."""
    loc = s.localization
    mods = []
    if s.station.camera.enabled:
        mods += [
            ModuleTiming("features", loc.features.timing, "localization", "visual_features"),
            ModuleTiming("segment_classifier", loc.segments.timing, "localization",
                         "segment_likelihood"),
            ModuleTiming("landmark_matcher", loc.landmarks.timing, "localization",
                         "landmark_match")]
    return mods + [ModuleTiming("mcl", loc.mcl.timing, "localization", "location")]


def scenario_schedule(s: Scenario) -> dict[str, ScheduleEntry]:
    """The validated static schedule of ``s``, by module name."""
    return {e.name: e for e in build_schedule(scenario_modules(s))}


MOTOR_COMMAND_PERIOD = 0.05  # 20 Hz, DESIGN.md port table
# The road oracle stands in for road_heading, which the IMU triggers (§3.2.1).
ORACLE_ROAD_TIMING = Timing(after="imu")


def _without_lost_trigger(t: Timing, present: set[str]) -> Timing:
    """A module whose ``after:`` trigger is absent falls back to a period (§3.2.3, last part:
    a module that loses its sensor triggers on another event)."""
    if t.after and t.after not in present:
        return replace(t, after="", period=t.period or MOTOR_COMMAND_PERIOD)
    return t
