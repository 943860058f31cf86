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
        mods.append(ModuleTiming("manual_driver", _without_lost_trigger(
            s.manual_driver.timing, {m.name for m in mods}), "driver", "motor_command"))
    return mods


def scenario_schedule(s: Scenario) -> dict[str, ScheduleEntry]:
    """The validated static schedule of ``s``, by module name."""
    return {e.name: e for e in build_schedule(scenario_modules(s))}


MOTOR_COMMAND_PERIOD = 0.05  # 20 Hz, DESIGN.md port table


def _without_lost_trigger(t: Timing, present: set[str]) -> Timing:
    """A module whose ``after:`` sensor is switched off falls back to a period (§3.2.3)."""
    if t.after and t.after not in present:
        return replace(t, after="", period=t.period or MOTOR_COMMAND_PERIOD)
    return t
