"""Scenario loading: overlays, and errors that name the file, key and value."""

import pytest
import yaml

from beobot_drake.config import Scenario
from beobot_drake.diagrams.hardware_station import MakeHardwareStation
from beobot_drake.hardware.hardware_config import DEFAULT_LCM_URL, HardwareConfig
from beobot_drake.scenario_loading import ScenarioError, load_scenario, scenario_dict
from beobot_drake.strict_yaml import safe_load_unique


def test_defaults_are_the_papers_rates():
    s = Scenario()
    assert s.station.camera.timing.period == pytest.approx(1 / 30)
    assert s.station.lrf.timing.period == pytest.approx(1 / 20)
    assert s.station.imu.timing.period == pytest.approx(1 / 50)
    assert (s.station.camera.width, s.station.camera.height) == (320, 240)
    assert s.station.lrf.num_beams == 1081 and s.station.lrf.fov_deg == 270


def test_overlay_sets_nested_values_and_keeps_the_rest():
    s = load_scenario(None, ["station.lrf.timing.period=0.1", "route=PROF",
                             "station.camera.timing.latency="
                             "{kind: normal, mean: 0.01, std: 0.002}"])
    assert s.station.lrf.timing.period == 0.1
    assert s.route == "PROF"
    assert s.station.camera.timing.latency.kind == "normal"
    assert s.station.camera.timing.latency.std == 0.002
    assert s.station.imu.timing.period == pytest.approx(0.02)


@pytest.mark.parametrize("item, fragments", [
    ("station.lrf.foo=1", ["--set station.lrf.foo=1", "'station.lrf.foo'", "num_beams"]),
    ("route=XYZ", ["route = 'XYZ'", "LIBR, PROF, ATHL"]),
    ("station.lrf.num_beams=abc", ["station.lrf.num_beams", "'abc'"]),
    ("station.camera.timing.latency.kind=weird", ["latency.kind", "'weird'"]),
    ("oracles=[gps]", ["oracles", "'gps'", "road"]),
    ("duration=-3", ["duration", "-3"]),
    ("station.lrf.timing.period=0", ["station.lrf.timing.period", "0"]),
    ("noequals", ["key=value"]),
    ("random_seed=-1", ["random_seed = -1", "[0, "]),
    ("localization.mcl.num_particles=0",
     ["--set localization.mcl.num_particles=0", "localization.mcl.num_particles = 0", ">= 2"]),
    ("station.camera.width=1", ["station.camera.width/height = (1, 240)", ">= 2"]),
    ("station.lrf.range_min=40", ["station.lrf.range_min = 40", "range_min < range_max"]),
    ("station.low_lrf.dropout_prob=2", ["station.low_lrf.dropout_prob = 2", "[0, 1]"]),
    ("station.drive.mass=0", ["station.drive.mass = 0", "> 0"]),
    ("station.drive.battery_initial=1.5", ["station.drive.battery_initial = 1.5", "[0, 1]"]),
    ("world.lighting=dusk", ["world.lighting = 'dusk'", "late_afternoon"]),
    ("crowd_model.pool_size=-1", ["crowd_model.pool_size = -1", ">= 0"]),
    ("crowd_model.respawn_ring=0", ["crowd_model.respawn_ring = 0", "(0, 1]"]),
    ("sim.max_step=0.005", ["unknown key 'sim.max_step'", "'sim.simulator.max_step_size'"]),
    ("sim.simulator.integration_scheme=rk99",
     ["sim.simulator.integration_scheme = 'rk99'", "runge_kutta3"]),
    ("sim.simulator.bogus=1", ["unknown key 'sim.simulator.bogus'", "max_step_size"]),
])
def test_bad_overlay_names_key_and_value(item, fragments):
    with pytest.raises(ScenarioError) as err:
        load_scenario(None, [item])
    for f in fragments:
        assert f in str(err.value)


def test_bad_file_names_file_and_key(tmp_path):
    f = tmp_path / "scenario.yaml"
    f.write_text("route: PROF\nstation:\n  lrf:\n    bogus: 3\n")
    with pytest.raises(ScenarioError, match=r"scenario.yaml: unknown key 'station.lrf.bogus'"):
        load_scenario(f)
    f.write_text("route: PROF\nstation:\n  lrf:\n    num_beams: [3\n")
    with pytest.raises(ScenarioError, match=r"scenario.yaml: malformed YAML"):
        load_scenario(f)
    f.write_text("station:\n  imu:\n    timing:\n      busy_policy: sometimes\n")
    with pytest.raises(ScenarioError, match=r"scenario.yaml: station.imu.timing.busy_policy = "
                                            r"'sometimes'"):
        load_scenario(f)
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "missing.yaml")


@pytest.mark.parametrize("content, fragment", [
    (b"", "is empty"),
    (b"# only a comment\n", "is empty"),
    (b"route: LIBR\x00\xf0\x9f\x00\xff\n", "not a UTF-8 text file (byte 0xf0 at offset 12)"),
    (b"route: LIBR\ncrowd: low\nroute: ATHL\n",
     "line 3: duplicate key 'route' (first given on line 1)"),
    (b"station:\n  lrf:\n    num_beams: 9\n  lrf:\n    fov_deg: 90.0\n",
     "line 4: duplicate key 'lrf' (first given on line 2)"),
])
def test_unreadable_scenario_files_name_the_file(tmp_path, content, fragment):
    f = tmp_path / "bad.yaml"
    f.write_bytes(content)
    with pytest.raises(ScenarioError) as err:
        load_scenario(f)
    assert str(err.value).startswith(f"{f}: ") and fragment in str(err.value)


def test_a_merged_key_may_be_overridden():
    text = "a: &x {b: 1, c: 1}\nd:\n  <<: *x\n  b: 2\n"
    assert safe_load_unique(text) == {"a": {"b": 1, "c": 1}, "d": {"b": 2, "c": 1}}


def test_file_then_overlay(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("route: LIBR\ncrowd: high\nrandom_seed: 7\n")
    s = load_scenario(f, ["crowd=low"])
    assert (s.route, s.crowd, s.random_seed) == ("LIBR", "low", 7)


def test_example_scenarios_load():
    from pathlib import Path

    files = sorted((Path(__file__).resolve().parents[1] / "examples" / "scenarios").glob("*.yaml"))
    assert files, "examples/scenarios/*.yaml missing"
    for f in files:
        s = load_scenario(f)
        assert s.route in ("LIBR", "PROF", "ATHL")


def test_drake_config_structs_take_overlays_and_round_trip(tmp_path):
    s = load_scenario(None, ["sim.simulator.max_step_size=0.005",
                             "sim.plant.penetration_allowance=0.002"])
    assert s.sim.simulator.max_step_size == 0.005 and s.sim.simulator.accuracy == 1e-3
    assert s.sim.plant.penetration_allowance == 0.002 and s.sim.plant.time_step == 0.0
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(scenario_dict(s)))
    again = load_scenario(path)
    assert scenario_dict(again) == scenario_dict(s)
    old = tmp_path / "old.yaml"
    old.write_text("sim:\n  max_step: 0.005\n")
    with pytest.raises(ScenarioError, match="it is now 'sim.simulator.max_step_size'"):
        load_scenario(old)


def test_the_hardware_bus_is_drake_lcm_params(tmp_path):
    s = load_scenario(None, ["hardware.lcm.lcm_url=memq://", "hardware.lcm.channel_suffix=_B"])
    assert (s.hardware.lcm.lcm_url, s.hardware.lcm.channel_suffix) == ("memq://", "_B")
    assert HardwareConfig().lcm.lcm_url == DEFAULT_LCM_URL
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(scenario_dict(s)))
    assert load_scenario(path).hardware.lcm.channel_suffix == "_B"
    assert MakeHardwareStation(s).lcm.get_lcm_url() == "memq://"  # the params build the bus
    old = tmp_path / "old.yaml"
    old.write_text("hardware:\n  lcm_url: memq://\n")
    for source in (lambda: load_scenario(old), lambda: load_scenario(None, ["hardware.lcm_url=x"])):
        with pytest.raises(ScenarioError, match="it is now 'hardware.lcm.lcm_url'"):
            source()
