"""The closed loop: a station wired to a driver (DESIGN.md "Data flow").

Today the driver is the route-following manual driver that stands in for the
paper's human driver (§4); the navigation brain plugs into the same station
ports (``laser_scan``, ``camera_image``, ``imu``, ``wheel_encoders`` in,
``motor_command`` out).
"""

from dataclasses import dataclass

from pydrake.geometry import Meshcat
from pydrake.systems.framework import Diagram, DiagramBuilder

from beobot_drake.config import Scenario
from beobot_drake.diagrams.sim_station import MakeSimStation, SimStation
from beobot_drake.module_table import scenario_schedule
from beobot_drake.schedule import ScheduleEntry
from beobot_drake.systems.manual_driver import ManualDriver
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.loaded_world import LoadedWorld
from beobot_drake.world.topological_map import Route


@dataclass
class ClosedLoop:
    diagram: Diagram
    station: SimStation
    station_system: Diagram
    driver: ManualDriver
    trace: TimingTrace
    route: Route
    schedule: list[ScheduleEntry]


def BuildClosedLoop(scenario: Scenario, world: LoadedWorld, *,
                    meshcat: Meshcat | None = None) -> ClosedLoop:
    """Validate the schedule, build the station and connect the driver."""
    if scenario.driver != "manual":
        raise ValueError(f"driver = {scenario.driver!r}: the autonomous navigation stack is not "
                         "built yet; use --driver manual")
    schedule = scenario_schedule(scenario)
    route = world.route(scenario.route)
    trace = TimingTrace()
    station = MakeSimStation(scenario, world, trace=trace, meshcat=meshcat)
    b = DiagramBuilder()
    st = b.AddSystem(station.diagram)
    lrf_x = station.handles.lrf_frame.GetFixedPoseInBodyFrame().translation()[0]
    driver = b.AddSystem(ManualDriver(
        route=route, config=scenario.manual_driver,
        timing=schedule["manual_driver"].resolved_timing(scenario.manual_driver.timing),
        max_speed=scenario.station.drive.top_speed_full, lrf_mount_x=float(lrf_x),
        trace=trace, seed=scenario.random_seed))
    b.Connect(st.GetOutputPort("ground_truth"), driver.GetInputPort("ground_truth"))
    if scenario.station.lrf.enabled:
        b.Connect(st.GetOutputPort("laser_scan"), driver.GetInputPort("laser_scan"))
    b.Connect(driver.GetOutputPort("motor_command"), st.GetInputPort("motor_command"))
    diagram = b.Build()
    diagram.set_name("closed_loop")
    return ClosedLoop(diagram, station, station.diagram, driver, trace, route,
                      list(schedule.values()))
