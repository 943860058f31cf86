"""Task lists of beobot evaluate / sweep: value lists, grids, the protocol, task keys (issue 12)."""

import json

import pytest

from beobot_drake.cli import main
from beobot_drake.config import Scenario
from beobot_drake.experiments.protocol import (
    LATERAL_OFFSETS_M,
    ProtocolError,
    parse_drivers,
    protocol_specs,
)
from beobot_drake.experiments.sweep_grid import parse_sweep, sweep_specs
from beobot_drake.experiments.task_key import task_key
from beobot_drake.experiments.value_lists import ValueListError, split_key_values
from beobot_drake.scenario_loading import load_scenario, scenario_dict


def test_value_list_keeps_commas_inside_braces_brackets_and_quotes():
    key, values = split_key_values(
        "station.camera.timing.latency={kind: normal, mean: 0.03},{kind: fixed, mean: 0.01}")
    assert key == "station.camera.timing.latency"
    assert values == ["{kind: normal, mean: 0.03}", "{kind: fixed, mean: 0.01}"]
    assert split_key_values("oracles=[road,location],[road]")[1] == ["[road,location]", "[road]"]
    assert split_key_values("world.lighting='a,b',sunny")[1] == ["'a,b'", "sunny"]
    assert split_key_values("a.b= 1, 2 ,3")[1] == ["1", "2", "3"]


@pytest.mark.parametrize("item, words", [
    ("a.b=1,,2", "value 2"), ("a.b={kind: normal", "unclosed"), ("a.b=1]", "unbalanced"),
    ("a.b='x,y", "quote"), ("noequals", "key=value"), ("=1,2", "empty key"),
])
def test_malformed_value_lists_name_the_item(item, words):
    with pytest.raises(ValueListError, match=words) as err:
        split_key_values(item)
    assert item.split("=")[0] in str(err.value) or item in str(err.value)


def test_sweep_grid_is_the_product_of_axes_times_seeds():
    axes, constants = parse_sweep(["station.lrf.timing.period=0.05,0.1",
                                   "localization.landmarks.timing.latency.mean=1,3,6",
                                   "station.camera.enabled=false"])
    assert [a.key for a in axes] == ["station.lrf.timing.period",
                                     "localization.landmarks.timing.latency.mean"]
    assert constants == ["station.camera.enabled=false"]
    specs = sweep_specs(axes, 2, ["route=ATHL", "duration=5", *constants])
    assert len(specs) == 2 * 3 * 2
    assert {s.seed for s in specs} == {1, 2}
    first = specs[0]
    assert first.overlays == ("route=ATHL", "duration=5", "station.camera.enabled=false",
                              "station.lrf.timing.period=0.05",
                              "localization.landmarks.timing.latency.mean=1",
                              "random_seed=1")
    assert first.labels["station.lrf.timing.period"] == 0.05
    points = {(s.labels["station.lrf.timing.period"],
               s.labels["localization.landmarks.timing.latency.mean"]) for s in specs}
    assert len(points) == 6


def test_sweep_rejects_a_key_given_twice():
    with pytest.raises(ValueListError, match="twice"):
        parse_sweep(["a.b=1,2", "a.b=3"])


def test_paper_protocol_grid_and_lateral_study():
    specs = protocol_specs("paper", 3)
    routes = [s for s in specs if s.labels["study"] == "routes"]
    lateral = [s for s in specs if s.labels["study"] == "lateral_shift"]
    assert len(routes) == 3 * 2 * 2 * 3
    assert len(lateral) == len(LATERAL_OFFSETS_M) * 3
    assert {s.seed for s in specs} == {1, 2, 3}  # seed 0 tuned the defaults
    assert {s.labels["lateral_offset_m"] for s in lateral} == {0.0, 1.33, 2.33, 3.33}
    assert all("manual_driver.lateral_offset_m=3.33" in s.overlays for s in lateral
               if s.labels["lateral_offset_m"] == 3.33)
    assert all(s.overlays[-1] == f"random_seed={s.seed}" for s in specs)
    auto_only = protocol_specs("paper", 1, parse_drivers("autonomous"))
    assert len(auto_only) == 6 and all(s.labels["driver"] == "autonomous" for s in auto_only)


def test_quick_protocol_starts_before_a_turn_and_stops_at_60_s():
    world_turns = {"LIBR": 152.0, "PROF": 165.0, "ATHL": 110.0}
    for s in protocol_specs("quick", 1, ("manual",)):
        assert "duration=60.0" in s.overlays
        if s.labels["study"] == "routes":
            offset = float(next(o for o in s.overlays if o.startswith("start_offset_m="))
                           .split("=")[1])
            # reach the turn at 0.8 m/s well inside 60 s
            assert 0 < world_turns[s.labels["route"]] - offset < 0.8 * 45


def test_quick_protocol_turns_are_on_the_routes():
    from beobot_drake.world.loaded_world import load_world

    world = load_world(Scenario().world.campus)
    for route, turn_s in {"LIBR": 152.0, "PROF": 165.0, "ATHL": 110.0}.items():
        turns = [i for i in world.route(route).intersections if abs(i.turn_angle) > 0.5]
        assert abs(turns[0].s - turn_s) < 0.5


@pytest.mark.parametrize("call, words", [
    (lambda: protocol_specs("full", 1), "'full'"),
    (lambda: protocol_specs("paper", 0), "--seeds 0"),
    (lambda: parse_drivers("autonomous,human"), "'human'"),
    (lambda: protocol_specs("paper", 1, user_overlays=["route=PROF"]), "route"),
])
def test_bad_protocol_input_names_the_value(call, words):
    with pytest.raises(ProtocolError, match=words):
        call()


def test_cli_errors_name_the_field(capsys, tmp_path):
    assert main(["evaluate", "--protocol", "nope", "--seeds", "1", "--out", str(tmp_path)]) == 2
    assert "--protocol 'nope'" in capsys.readouterr().err
    assert main(["sweep", "--set", "station.lrf.timing.perio=0.05,0.1", "--seeds", "1",
                 "--duration", "5", "--out", str(tmp_path)]) == 2
    assert "station.lrf.timing.perio" in capsys.readouterr().err
    assert main(["sweep", "--set", "station.lrf.timing.period=0.05", "--seeds", "1",
                 "--duration", "5", "--out", str(tmp_path)]) == 2
    assert "two or more values" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_task_key_covers_scenario_seed_and_version_not_field_order():
    a = scenario_dict(load_scenario(None, ["random_seed=1"]))
    shuffled = json.loads(json.dumps(dict(reversed(list(a.items())))))
    assert task_key(a, 1, "0.1.0") == task_key(shuffled, 1, "0.1.0")
    assert task_key(a, 1, "0.1.0") != task_key(a, 2, "0.1.0")
    assert task_key(a, 1, "0.1.0") != task_key(a, 1, "0.1.1")
    b = scenario_dict(load_scenario(None, ["random_seed=1", "station.lrf.timing.period=0.1"]))
    assert task_key(a, 1, "0.1.0") != task_key(b, 1, "0.1.0")


def test_the_experiments_package_is_drake_free():
    import subprocess
    import sys

    code = ("import importlib, pkgutil, sys\n"
            "import beobot_drake.experiments as e\n"
            "for m in pkgutil.iter_modules(e.__path__):\n"
            "    importlib.import_module('beobot_drake.experiments.' + m.name)\n"
            "print(sorted(k for k in sys.modules if k.split('.')[0] == 'pydrake'\n"
            "             or k.startswith(('beobot_drake.systems', 'beobot_drake.diagrams',\n"
            "                              'beobot_drake.apps', 'beobot_drake.config'))))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
