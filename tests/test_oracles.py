"""The oracle baselines read their parameters from the scenario (one owner per fact)."""

import math

import pytest

from beobot_drake.diagrams.brain import MakeBrain
from beobot_drake.diagrams.module_registry import scenario_schedule
from beobot_drake.messages import GroundTruth
from beobot_drake.oracles import oracle_road
from beobot_drake.scenario_loading import ScenarioError, load_scenario


def _truth_beside_route(route, lateral: float) -> GroundTruth:
    (x, y), direction = route.point_at(30.0)
    nx, ny = -math.sin(direction), math.cos(direction)
    return GroundTruth(stamp=1.0, x=x + lateral * nx, y=y + lateral * ny, yaw=direction,
                       v=0.0, omega=0.0)


def test_road_oracle_aims_long_g_ahead(world) -> None:
    route = world.route("ATHL")
    truth = _truth_beside_route(route, 1.0)
    est = oracle_road(route, truth, long_g_m=7.2)
    assert est.heading == pytest.approx(est.road_direction - math.atan(est.lateral / 7.2))


def test_set_on_the_road_config_reaches_the_oracle(world) -> None:
    """``--set road.heading.long_g_m`` changes the oracle's Eq. 7 correction too."""
    headings = {}
    for long_g in (7.2, 3.0):
        scenario = load_scenario(None, ["driver=autonomous", "oracles=[road,location]",
                                        "station.camera.enabled=false",
                                        f"road.heading.long_g_m={long_g}"])
        route = world.route(scenario.route)
        brain = MakeBrain(scenario, route, scenario_schedule(scenario), artifacts=None,
                          trace=None)
        truth = _truth_beside_route(route, 1.0)
        est, _ = brain.modules["oracle_road"].compute(1.0, {"ground_truth": truth}, None, None)
        assert est.heading == pytest.approx(oracle_road(route, truth, long_g).heading)
        headings[long_g] = est.heading
    assert headings[7.2] != pytest.approx(headings[3.0])


def test_unknown_oracle_is_rejected() -> None:
    with pytest.raises(ScenarioError, match="unknown oracle; valid: road, location"):
        load_scenario(None, ["oracles=[compass]"])
