"""The sim station's Meshcat view is Drake's ``ApplyVisualizationConfig`` of the scenario's
``visualization`` (a ``VisualizationConfig``), on the caller's localhost Meshcat."""

import pytest
from pydrake.systems.analysis import Simulator

from beobot_drake.diagrams.station import MakeStation
from beobot_drake.meshcat_server import start_meshcat
from beobot_drake.messages import MotorCommand
from beobot_drake.scenario_loading import load_scenario

NO_CAMERA = ["station.camera.enabled=false"]


@pytest.mark.parametrize("illustration", [True, False])
def test_the_station_draws_what_the_visualization_config_says(world, illustration):
    meshcat = start_meshcat()
    scenario = load_scenario(None, [*NO_CAMERA,
                                    f"visualization.publish_illustration={illustration}"])
    station = MakeStation(scenario, world=world, meshcat=meshcat)
    names = {s.get_name() for s in station.diagram.GetSystems()}
    assert ("meshcat_visualizer(illustration)" in names) is illustration
    assert not any(n.startswith("drake_visualizer") for n in names)  # nothing on LCM
    context = station.diagram.CreateDefaultContext()
    station.diagram.GetInputPort("motor_command").FixValue(context, MotorCommand(0.0, 0.0, 0.0))
    Simulator(station.diagram, context).AdvanceTo(0.05)
    assert meshcat.HasPath("/drake/illustration") is illustration
