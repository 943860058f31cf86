"""Fuzzing what comes from outside: scenario and map YAML, LCM bytes, scans, images (issue 14 §5).

Every loader and decoder documents one exception type whose message says
where the input is wrong: ``ScenarioError``, ``WorldFileError`` (campus and
topological map), ``MessageRejected`` (every LCM decoder), ``ScanError``,
``Implausible``. Hypothesis feeds each random and mutated input; anything
else escaping, or an input taking longer than the deadline, fails the test.
The example counts are modest so the file runs in seconds.
"""

from __future__ import annotations

import copy
import struct
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from beobot_drake.hardware import converters, image_codec, status_codec
from beobot_drake.hardware.beobot_lcm import laser_scan_t
from beobot_drake.hardware.converters import MessageRejected
from beobot_drake.hardware.plausibility import ImageBounds, Implausible
from beobot_drake.hardware.station_clock import StationClock
from beobot_drake.messages import Image, LaserScan
from beobot_drake.navigation.scan_validation import ScanError, check_scan_bounds, validate_scan
from beobot_drake.scenario_loading import ScenarioError, load_scenario
from beobot_drake.world.campus_spec import load_campus
from beobot_drake.world.topological_map_file import (
    TopologicalMapError,
    load_topological_map,
    topological_map_from_dict,
)
from beobot_drake.world.yaml_fields import WorldFileError

CAMPUS_DIR = Path(__file__).resolve().parents[1] / "models" / "campus"
FUZZ = settings(max_examples=50, deadline=2000, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
# Loaders that build the whole scenario or campus: fewer examples, same deadline.
FUZZ_SLOW = settings(FUZZ, max_examples=20)

scalars = st.one_of(st.none(), st.booleans(), st.integers(-2**64, 2**64),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
yaml_values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=12)


def _write(tmp: Path, name: str, content: str | bytes) -> Path:
    path = tmp / name
    (path.write_bytes if isinstance(content, bytes) else path.write_text)(content)
    return path


# --- scenario YAML ---------------------------------------------------------------------

SCENARIO_KEYS = ["route", "crowd", "driver", "duration", "random_seed", "oracles", "faults",
                 "start_offset_m", "timeout_factor", "station", "sim", "localization",
                 "crowd_model", "world", "navigation"]
scenario_docs = st.dictionaries(
    st.one_of(st.sampled_from(SCENARIO_KEYS), st.text(max_size=8)),
    st.one_of(yaml_values, st.dictionaries(st.sampled_from(
        ["camera", "lrf", "imu", "enabled", "timing", "period", "width", "integrator",
         "max_step", "mcl", "num_particles"]), yaml_values, max_size=3)), max_size=4)


@FUZZ_SLOW
@given(content=st.one_of(st.binary(max_size=200), st.text(max_size=200),
                         scenario_docs.map(lambda d: yaml.safe_dump(d, allow_unicode=True))))
def test_a_scenario_file_loads_or_names_itself_in_a_scenario_error(content):
    with tempfile.TemporaryDirectory() as tmp:
        path = _write(Path(tmp), "fuzz.yaml", content)
        try:
            load_scenario(path)
        except ScenarioError as err:
            assert "fuzz.yaml" in str(err)


@FUZZ
@given(key=st.sampled_from(["duration", "random_seed", "route", "station.lrf.timing.period",
                            "localization.mcl.num_particles", "station.camera.width",
                            "crowd_model.density_per_m", "oracles", "nosuch.key"]),
       value=st.one_of(st.text(max_size=20), scalars.map(lambda v: yaml.safe_dump(v).strip())))
def test_an_overlay_applies_or_is_a_scenario_error_naming_the_key(key, value):
    try:
        load_scenario(None, [f"{key}={value}"])
    except ScenarioError as err:
        assert key.split(".")[0] in str(err)


# --- campus and topological map YAML ---------------------------------------------------

TOPO = yaml.safe_load((CAMPUS_DIR / "topological_map.yaml").read_text())


def _paths(obj, prefix=()):
    """Every (path, value) inside nested dicts and lists."""
    yield prefix, obj
    items = obj.items() if isinstance(obj, dict) else enumerate(obj) if isinstance(
        obj, list) else ()
    for k, v in items:
        yield from _paths(v, (*prefix, k))


TOPO_PATHS = [p for p, _ in _paths(TOPO) if p]


def _mutate(doc: dict, path: tuple, value: object) -> dict:
    out = copy.deepcopy(doc)
    parent = out
    for k in path[:-1]:
        parent = parent[k]
    if value is _DELETE:
        del parent[path[-1]]
    else:
        parent[path[-1]] = value
    return out


_DELETE = object()


@FUZZ
@given(path=st.sampled_from(TOPO_PATHS), value=st.one_of(yaml_values, st.just(_DELETE)))
def test_a_mutated_topological_map_loads_or_raises_a_map_error(path, value):
    try:
        topological_map_from_dict(_mutate(TOPO, path, value), "fuzz_map.yaml")
    except TopologicalMapError as err:
        assert "fuzz_map.yaml" in str(err)


@FUZZ
@given(content=st.one_of(st.binary(max_size=200), st.text(max_size=200),
                         yaml_values.map(yaml.safe_dump)))
def test_any_map_or_campus_file_loads_or_raises_a_world_file_error(content):
    with tempfile.TemporaryDirectory() as tmp:
        path = _write(Path(tmp), "fuzz.yaml", content)
        for load in (load_topological_map, load_campus):
            with pytest.raises(WorldFileError, match="fuzz.yaml"):
                load(path)


CAMPUS = yaml.safe_load((CAMPUS_DIR / "campus.yaml").read_text())
# A small campus keeps each example fast: a few of each kind of entry.
SMALL_CAMPUS = {k: (v[:3] if isinstance(v, list) and k != "meshes" else v)
                for k, v in CAMPUS.items()}
CAMPUS_PATHS = [p for p, _ in _paths(SMALL_CAMPUS) if p]


@FUZZ_SLOW
@given(path=st.sampled_from(CAMPUS_PATHS), value=st.one_of(yaml_values, st.just(_DELETE)))
def test_a_mutated_campus_loads_or_raises_a_campus_error(path, value):
    with tempfile.TemporaryDirectory() as tmp:
        _write(Path(tmp), "topological_map.yaml", yaml.safe_dump(TOPO))
        campus = _write(Path(tmp), "campus.yaml", yaml.safe_dump(_mutate(SMALL_CAMPUS, path,
                                                                          value)))
        try:
            load_campus(campus)
        except WorldFileError as err:
            assert "campus.yaml" in str(err) or "topological_map.yaml" in str(err)


# --- LCM decoders ----------------------------------------------------------------------

CLOCK = StationClock(origin_utime=1_000_000)
DECODERS = {
    "laser_scan": converters.decode_laser_scan, "imu": converters.decode_imu,
    "wheel_encoders": converters.decode_wheel_encoders,
    "motor_command": converters.decode_motor_command, "estop": converters.decode_estop,
    "status": status_codec.decode_status,
    "image": lambda data, channel, clock: image_codec.check_image_array(
        data, channel, clock, width=8, height=6, min_contrast=10),
}


def _valid_scan_bytes(ranges: list[float]) -> bytes:
    m = laser_scan_t()
    m.utime, m.seq, m.angle_min, m.angle_increment = 5_000_000, 3, -2.0, 0.01
    m.range_min, m.range_max, m.num_ranges, m.ranges = 0.1, 30.0, len(ranges), ranges
    return m.encode()


SCAN_BYTES = _valid_scan_bytes([1.0, 2.0, 3.0])


def _decodes_or_rejects(name: str, data: bytes) -> None:
    try:
        DECODERS[name](data, name.upper(), CLOCK)
    except MessageRejected as err:
        assert str(err).startswith(name.upper() + ": ")


@FUZZ
@given(name=st.sampled_from(sorted(DECODERS)), data=st.binary(max_size=300))
def test_every_lcm_decoder_returns_or_rejects_random_bytes(name, data):
    _decodes_or_rejects(name, data)


@FUZZ
@given(name=st.sampled_from(sorted(DECODERS)), cut=st.integers(0, len(SCAN_BYTES)),
       flips=st.lists(st.tuples(st.integers(0, len(SCAN_BYTES) - 1), st.integers(0, 255)),
                      max_size=6), tail=st.binary(max_size=8))
def test_every_lcm_decoder_rejects_a_mutated_message(name, cut, flips, tail):
    data = bytearray(SCAN_BYTES)
    for i, b in flips:
        data[i] = b
    # A valid fingerprint followed by anything reaches the field checks.
    _decodes_or_rejects(name, bytes(data[:cut]) + tail)


@FUZZ
@given(ranges=st.lists(st.floats(width=32, allow_nan=True, allow_infinity=True), min_size=0,
                       max_size=50),
       count=st.integers(-5, 60))
def test_a_laser_scan_message_with_any_ranges_decodes_or_is_rejected(ranges, count):
    data = bytearray(_valid_scan_bytes(ranges))
    struct.pack_into(">i", data, 8 + 8 + 4 + 16, count)  # the num_ranges field, overwritten
    _decodes_or_rejects("laser_scan", bytes(data))


# --- scan and image validation ---------------------------------------------------------

any_number = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10),
                       st.none(), st.text(max_size=3))
range_arrays = st.one_of(
    arrays(np.float64, st.integers(0, 40), elements=st.floats(allow_nan=True,
                                                              allow_infinity=True)),
    arrays(np.float64, st.tuples(st.integers(0, 3), st.integers(0, 3))),
    st.lists(any_number, max_size=5), st.none(), st.text(max_size=5))


@FUZZ
@given(angle_min=any_number, inc=any_number, rmin=any_number, rmax=any_number,
       ranges=range_arrays, expected=st.integers(0, 41), max_range=st.floats(0, 100))
def test_scan_validation_classifies_or_raises_a_scan_error(angle_min, inc, rmin, rmax, ranges,
                                                           expected, max_range):
    scan = LaserScan(stamp=0.0, angle_min=angle_min, angle_increment=inc, ranges=ranges,
                     range_min=rmin, range_max=rmax)
    try:
        beams = validate_scan(scan, expected_beams=expected, max_range=max_range)
        assert beams.points.shape[1] == 2 and beams.dropped >= 0
    except ScanError as err:
        assert "laser_scan." in str(err)
    try:
        check_scan_bounds(scan, num_beams=expected, range_min=0.1, range_max=30.0,
                          max_invalid_fraction=0.5)
    except ScanError as err:
        assert "laser_scan." in str(err)


@FUZZ
@given(rgb=st.one_of(
    arrays(np.uint8, st.sampled_from([(6, 8, 3), (6, 8), (8, 6, 3), (6, 8, 4), (0, 8, 3)])),
    arrays(np.float64, (6, 8, 3), elements=st.floats(allow_nan=True, allow_infinity=True))),
    same=st.booleans())
def test_image_validation_passes_or_raises_implausible(rgb, same):
    bounds = ImageBounds(width=8, height=6, min_contrast=10)
    previous = Image(0.0, rgb.copy()) if same else None
    try:
        bounds.check(Image(0.1, rgb), previous)
    except Implausible as err:
        assert str(err)
