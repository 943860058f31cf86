"""Which TimedModules a scenario contains, with their declared timing.

DESIGN.md "Brain modules" and "Station and brain ports": the one place that
names every module of the diagram, its subsystem (for the Fig. 5/10/12/14
charts) and its output port. Later modules (road, localization, navigation)
add their rows here.
"""

from beobot_drake.config import Scenario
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
    return mods


def scenario_schedule(s: Scenario) -> dict[str, ScheduleEntry]:
    """The validated static schedule of ``s``, by module name."""
    return {e.name: e for e in build_schedule(scenario_modules(s))}
