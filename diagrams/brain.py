"""The navigation brain: every module between the station ports and the motor command.

DESIGN.md "Data flow" and "Brain modules". The same Diagram runs on the sim
station and on the hardware station: its inputs are the station's sensor
ports (``camera_image``, ``laser_scan``, ``imu``, ``wheel_encoders``) and its
output is ``motor_command``. A scenario that names oracles (``road``,
``location``) swaps the vision module for its oracle and adds a
``ground_truth`` input; only the sim station can feed it. Which modules a
scenario runs, and how each is built, is ``diagrams/module_registry.py``'s.

Modules are wired by port name: each input port is connected to the module
whose output has the same name, or to the station port of that name. Ports
with no producer (a sensor switched off) stay unconnected and read as
missing, which the modules' degraded modes handle (§3.2.3, last paragraph).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem

from beobot_drake.config import Scenario
from beobot_drake.diagrams.module_registry import (
    BrainParts,
    brain_specs,
    localizer_specs,
    scenario_schedule,
)
from beobot_drake.schedule import ScheduleEntry
from beobot_drake.station_ports import SENSOR_PORTS
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.vision_artifacts import VisionArtifacts
from beobot_drake.world.loaded_world import LoadedWorld
from beobot_drake.world.topological_map import Route

# Brain outputs besides motor_command, for logs, dashboards and tests.
DIAGNOSTIC_PORTS = ("location", "road_estimate", "nav_goal", "local_map", "plan_mode",
                    "plan_debug", "particles", "road_lines", "segment_likelihood",
                    "landmark_match", "odometry", "map_lateral")


@dataclass
class Brain:
    diagram: Diagram
    modules: dict[str, LeafSystem]
    sensor_inputs: tuple[str, ...]
    needs_ground_truth: bool


def MakeBrain(scenario: Scenario, route: Route, schedule: dict[str, ScheduleEntry], *,
              artifacts: VisionArtifacts | None, trace: TimingTrace | None,
              sensors: tuple[str, ...] = SENSOR_PORTS,
              buildings: np.ndarray | None = None) -> Brain:
    """Build the brain for ``scenario`` on ``route``; ``sensors`` are the station ports present.

    ``artifacts`` (the trained segment classifier and landmark database) is
    required unless the location oracle is used. ``buildings`` are the map's
    building outlines (``Campus.building_boxes``) the map-lateral matcher reads;
    without them it never has an estimate.
    """
    parts = BrainParts(route, artifacts, trace,
                       np.zeros((0, 5)) if buildings is None else buildings)
    mods = [spec.build(schedule, parts) for spec in brain_specs(scenario)]
    return _wire("brain", {m.get_name(): m for m in mods},
                 set(sensors) | _inputs_needed(scenario))


def MakeLocalizer(scenario: Scenario, route: Route, schedule: dict[str, ScheduleEntry], *,
                  artifacts: VisionArtifacts | None, trace: TimingTrace | None,
                  sensors: tuple[str, ...] = SENSOR_PORTS) -> Brain:
    """The brain's localization alone (§3.1: fused odometry, vision, MCL), for runs driven
    by another driver; outputs ``location`` (and the vision diagnostics), no command."""
    parts = BrainParts(route, artifacts, trace)
    mods = [spec.build(schedule, parts) for spec in localizer_specs(scenario)]
    return _wire("localizer", {m.get_name(): m for m in mods}, set(sensors))


def _wire(name: str, mods: dict[str, LeafSystem], inputs: set[str]) -> Brain:
    """Connect ``mods`` by port name; export the ``inputs`` they read and the outputs
    (``motor_command``, and the ``DIAGNOSTIC_PORTS`` some module has)."""
    b = DiagramBuilder()
    for m in mods.values():
        b.AddSystem(m)
    producers = {m.output_name: m for m in mods.values()}
    exported: set[str] = set()
    for m in mods.values():
        for i in range(m.num_input_ports()):
            port = m.get_input_port(i)
            wanted = port.get_name()
            if wanted in producers and producers[wanted] is not m:
                b.Connect(producers[wanted].GetOutputPort(wanted), port)
            elif wanted in inputs:
                if wanted not in exported:
                    b.ExportInput(port, wanted)
                    exported.add(wanted)
                else:
                    b.ConnectInput(wanted, port)
    planner = mods.get("path_planner")
    if planner is not None:
        b.ExportOutput(planner.GetOutputPort("motor_command"), "motor_command")
    for port in DIAGNOSTIC_PORTS:
        # A module's main output, else a memory view another module declares
        # (the planner's plan_mode and plan_debug, MCL's particles).
        owner = producers.get(port) or next(
            (m for m in mods.values() if m.HasOutputPort(port)), None)
        if owner is not None:
            b.ExportOutput(owner.GetOutputPort(port), port)
    diagram = b.Build()
    diagram.set_name(name)
    return Brain(diagram, mods, tuple(sorted(exported)), "ground_truth" in exported)


def AddBrainToBuilder(builder: DiagramBuilder, scenario: Scenario, world: LoadedWorld,
                      trace: TimingTrace | None, artifacts: VisionArtifacts | None = None):
    """The hardware loop's brain: the same brain, added to ``builder``.

    Returns (station port name -> brain input port, motor_command output
    port). ``artifacts`` are the trained vision artifacts vision localization
    needs; the ``BrainFactory`` of ``diagrams/loop.py`` that trains
    them first is ``training_job.AddTrainedBrainToBuilder``.
    """
    if "ground_truth" in _inputs_needed(scenario):
        raise ValueError(f"oracles = {scenario.oracles!r}: oracles read the simulator's "
                         "ground truth and cannot run on a hardware station")
    brain = MakeBrain(scenario, world.route(scenario.route), scenario_schedule(scenario),
                      artifacts=artifacts, trace=trace, buildings=world.campus.building_boxes())
    system = builder.AddSystem(brain.diagram)
    inputs = {name: system.GetInputPort(name) for name in brain.sensor_inputs}
    return inputs, system.GetOutputPort("motor_command")


def _inputs_needed(scenario: Scenario) -> set[str]:
    """Inputs beyond the sensors: oracles read the sim station's ground truth."""
    return {"ground_truth"} if scenario.oracles else set()
