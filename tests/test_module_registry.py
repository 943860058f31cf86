"""One registry: the schedule and the built brain come from the same module entries."""

import pytest

from beobot_drake.diagrams.brain import MakeBrain, MakeLocalizer
from beobot_drake.diagrams.module_registry import scenario_schedule, scenario_specs
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.schedule import ScheduleError

CASES = {
    "mcl": ["driver=autonomous", "station.camera.enabled=false"],
    "oracles": ["driver=autonomous", "oracles=[road,location]", "station.camera.enabled=false"],
    "no_lrf": ["driver=autonomous", "oracles=[road]", "station.camera.enabled=false",
               "station.lrf.enabled=false"],
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_built_brain_matches_its_schedule(world, case) -> None:
    scenario = load_scenario(None, CASES[case])
    schedule = scenario_schedule(scenario)
    brain = MakeBrain(scenario, world.route(scenario.route), schedule, artifacts=None,
                      trace=None)
    built = set(brain.modules)
    assert built == {n for n, e in schedule.items() if e.subsystem not in ("station", "driver")}
    for name, module in brain.modules.items():
        entry = schedule[name]
        assert (module.subsystem, module.output_name) == (entry.subsystem, entry.output)
        assert (module.timing.period, module.timing.offset) == (entry.period, entry.offset)


def test_manual_run_localizes_with_the_registry_modules(world) -> None:
    scenario = load_scenario(None, ["driver=manual", "station.camera.enabled=false"])
    schedule = scenario_schedule(scenario)
    assert list(schedule) == ["lrf", "low_lrf", "imu", "manual_driver", "odometry", "mcl"]
    localizer = MakeLocalizer(scenario, world.route(scenario.route), schedule,
                              artifacts=None, trace=None)
    assert set(localizer.modules) == {"odometry", "mcl"}


def test_every_entry_names_its_module_once() -> None:
    scenario = load_scenario(None, ["driver=autonomous"])
    specs = scenario_specs(scenario)
    names = [spec.name for spec in specs]
    assert len(names) == len(set(names)) and all(names)
    assert all(spec.system.SUBSYSTEM and spec.system.OUTPUT for spec in specs)


def test_schedule_is_validated_before_any_module_is_built() -> None:
    scenario = load_scenario(None, ["driver=autonomous",
                                    "navigation.planner.timing.after=path_planner"])
    with pytest.raises(ScheduleError, match="cycle: path_planner -> path_planner"):
        scenario_schedule(scenario)


def test_vision_brain_without_artifacts_fails_clearly(world) -> None:
    scenario = load_scenario(None, ["driver=autonomous", "oracles=[road]"])
    with pytest.raises(ValueError, match="needs trained artifacts"):
        MakeBrain(scenario, world.route(scenario.route), scenario_schedule(scenario),
                  artifacts=None, trace=None)
