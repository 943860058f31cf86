"""Scenario loading: overlays, and errors that name the file, key and value."""

import pytest

from beobot_drake.config import Scenario, ScenarioError, load_scenario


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
