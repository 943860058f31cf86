"""Load a ``Scenario`` (``config.py``) from YAML, apply ``--set a.b=c`` overlays, validate it.

A scenario loads with pydrake's ``yaml_load_typed``. Any wrong key, type or
value raises ``ScenarioError`` naming the file (or overlay), the key and the
value: unknown keys and mistyped values are found before Drake's loader
runs, and each package's ``validate_*`` checks its own record.
"""

import dataclasses
import math
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.systems.analysis import GetIntegrationSchemes

from beobot_drake.config import DRIVERS, SEED_LIMIT, SIM_EXECUTORS, Scenario
from beobot_drake.hardware.hardware_config import validate_hardware
from beobot_drake.localization.localization_config import validate_mcl_config
from beobot_drake.oracles import ORACLES
from beobot_drake.perception.road.road_config import validate_road_config
from beobot_drake.plant.drive_config import validate_drive_config
from beobot_drake.sensors.sensor_config import validate_camera_config, validate_lrf_config
from beobot_drake.strict_yaml import safe_load_unique
from beobot_drake.timing_config import BUSY_POLICIES, LATENCY_KINDS, Timing
from beobot_drake.world.world_config import (
    CROWDS,
    ROUTES,
    validate_crowd_config,
    validate_world_config,
)

# Keys that moved into Drake's config structs (issue 16): old key -> new key.
RENAMED_KEYS = {
    "sim.integrator": "sim.simulator.integration_scheme",
    "sim.max_step": "sim.simulator.max_step_size",
    "sim.accuracy": "sim.simulator.accuracy",
    "hardware.lcm_url": "hardware.lcm.lcm_url",
}


class ScenarioError(ValueError):
    """A scenario file or overlay has a wrong key, type or value."""


def _wrap_yaml_error(source: str, err: Exception) -> ScenarioError:
    return ScenarioError(f"{source}: {err}")


def load_scenario(path: str | Path | None = None, overlays: list[str] | None = None) -> Scenario:
    """Load a scenario file (or the defaults) and apply ``a.b=c`` overlays."""
    scenario = Scenario()
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise ScenarioError(f"{path}: scenario file not found")
        text = _read_text(path)
        _check_yaml_syntax(str(path), text)
        try:
            scenario = yaml_load_typed(schema=Scenario, data=text, defaults=scenario)
        except (RuntimeError, ValueError, TypeError, AssertionError) as err:
            raise _wrap_yaml_error(str(path), err) from None
        validate(scenario, str(path))
    for item in overlays or []:
        scenario = apply_overlay(scenario, item)
    return scenario


def _read_text(path: Path) -> str:
    """The file as UTF-8 text, or a ``ScenarioError`` saying why it is not."""
    try:
        return path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as err:
        raise ScenarioError(f"{path}: not a UTF-8 text file (byte 0x{err.object[err.start]:02x} "
                            f"at offset {err.start}); a scenario is YAML text") from None


def _check_yaml_syntax(source: str, text: str) -> None:
    try:
        data = safe_load_unique(text)
    except yaml.YAMLError as err:
        raise ScenarioError(f"{source}: malformed YAML: {err}") from None
    if data is None:
        raise ScenarioError(f"{source}: the scenario file is empty; give at least one key "
                            "(e.g. route: LIBR), or omit --scenario for the defaults")
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: top level must be a mapping, got {type(data).__name__}")
    _check_keys(source, data, [])


def _check_keys(source: str, data: dict, prefix: list[str]) -> None:
    """Name the dotted path of any unknown key or mistyped value before Drake's loader runs."""
    for k, v in data.items():
        path = prefix + [str(k)]
        expected = _check_key_path(source, path)
        if isinstance(v, dict):
            _check_keys(source, v, path)
        elif expected is not None and not _type_ok(expected, v):
            raise ScenarioError(f"{source}: {'.'.join(path)} = {v!r}: expected "
                                f"{getattr(expected, '__name__', expected)}")


def _type_ok(expected: object, value: object) -> bool:
    if expected is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if expected is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if expected in (bool, str):
        return isinstance(value, expected)
    if getattr(expected, "__origin__", None) is list:
        return isinstance(value, list)
    return not _is_record(expected)  # a record needs a mapping


def _is_record(obj: object) -> bool:
    """A dataclass or a Drake config struct (``SimulatorConfig``): a YAML mapping."""
    return dataclasses.is_dataclass(obj) or hasattr(obj, "__fields__")


def _field_types(cls: object) -> dict[str, object]:
    """Field name -> type of a dataclass or a Drake config struct."""
    if dataclasses.is_dataclass(cls):
        return {f.name: f.type for f in dataclasses.fields(cls)}
    return {f.name: f.type for f in cls.__fields__}


def apply_overlay(scenario: Scenario, item: str) -> Scenario:
    """Apply one ``--set a.b=c`` overlay; ``c`` is parsed as YAML."""
    source = f"--set {item}"
    if "=" not in item:
        raise ScenarioError(f"{source}: expected key=value")
    key, raw = item.split("=", 1)
    parts = [p for p in key.strip().split(".") if p]
    if not parts:
        raise ScenarioError(f"{source}: empty key")
    _check_key_path(source, parts)
    try:
        value = yaml.safe_load(raw)
    except yaml.YAMLError as err:
        raise ScenarioError(f"{source}: value {raw!r} is not valid YAML: {err}") from None
    nested: object = value
    for p in reversed(parts):
        nested = {p: nested}
    text = yaml.safe_dump(nested)
    try:
        out = yaml_load_typed(schema=Scenario, data=text, defaults=scenario)
    except (RuntimeError, ValueError, TypeError, AssertionError) as err:
        raise ScenarioError(f"{source}: key {key!r} value {raw!r}: {err}") from None
    validate(out, source)
    return out


def _check_key_path(source: str, parts: list[str]) -> object:
    """Raise on an unknown key; return the field type the path leads to."""
    cls: object = Scenario
    ftype: object = None
    for i, p in enumerate(parts):
        if not _is_record(cls):
            raise ScenarioError(f"{source}: key {'.'.join(parts[:i])!r} has no field {p!r}")
        fields = _field_types(cls)
        if p not in fields:
            key = ".".join(parts[: i + 1])
            renamed = RENAMED_KEYS.get(key)
            raise ScenarioError(
                f"{source}: unknown key {key!r}; "
                + (f"it is now {renamed!r}" if renamed else
                   f"valid keys here: {', '.join(sorted(fields))}")
            )
        ftype = fields[p]
        default = getattr(cls(), p) if isinstance(cls, type) else None
        cls = type(default) if _is_record(default) else None
    return ftype


def _iter_timings(obj: object, prefix: str):
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        name = f"{prefix}{f.name}"
        if isinstance(v, Timing):
            yield name, v
        elif dataclasses.is_dataclass(v):
            yield from _iter_timings(v, name + ".")


def validate(s: Scenario, source: str) -> None:
    """Check values; raise ``ScenarioError`` naming source, key and value."""

    def bad(key: str, value: object, why: str) -> ScenarioError:
        return ScenarioError(f"{source}: {key} = {value!r}: {why}")

    if not 0 <= s.random_seed < SEED_LIMIT:
        raise bad("random_seed", s.random_seed, f"must be an integer in [0, {SEED_LIMIT})")
    if s.route not in ROUTES:
        raise bad("route", s.route, f"unknown route; valid routes: {', '.join(ROUTES)}")
    if s.crowd not in CROWDS:
        raise bad("crowd", s.crowd, f"must be one of {', '.join(CROWDS)}")
    if s.driver not in DRIVERS:
        raise bad("driver", s.driver, f"must be one of {', '.join(DRIVERS)}")
    if s.duration < 0 or not math.isfinite(s.duration):
        raise bad("duration", s.duration, "must be a finite number >= 0")
    if s.start_offset_m < 0 or not math.isfinite(s.start_offset_m):
        raise bad("start_offset_m", s.start_offset_m, "must be a finite number >= 0")
    if s.timeout_factor <= 0:
        raise bad("timeout_factor", s.timeout_factor, "must be > 0")
    for o in s.oracles:
        if o not in ORACLES:
            raise bad("oracles", o, f"unknown oracle; valid: {', '.join(ORACLES)}")
    for key, t in _iter_timings(s, ""):
        if not t.after and not (t.period > 0 and math.isfinite(t.period)):
            raise bad(f"{key}.period", t.period, "must be > 0 (or set `after`)")
        if t.offset < 0:
            raise bad(f"{key}.offset", t.offset, "must be >= 0")
        if t.latency.kind not in LATENCY_KINDS:
            raise bad(f"{key}.latency.kind", t.latency.kind, f"must be one of {LATENCY_KINDS}")
        if t.latency.mean < 0 or t.latency.std < 0 or t.latency.min < 0:
            raise bad(f"{key}.latency", t.latency, "mean, std and min must be >= 0")
        if t.busy_policy not in BUSY_POLICIES:
            raise bad(f"{key}.busy_policy", t.busy_policy, f"must be one of {BUSY_POLICIES}")
        if t.max_in_flight < 1:
            raise bad(f"{key}.max_in_flight", t.max_in_flight, "must be >= 1")
        if t.transport_delay < 0:
            raise bad(f"{key}.transport_delay", t.transport_delay, "must be >= 0")
        if t.release_tick <= 0:
            raise bad(f"{key}.release_tick", t.release_tick, "must be > 0")
    sim = s.sim.simulator
    if sim.integration_scheme not in GetIntegrationSchemes():
        raise bad("sim.simulator.integration_scheme", sim.integration_scheme,
                  f"must be one of {', '.join(GetIntegrationSchemes())}")
    if not sim.max_step_size > 0:
        raise bad("sim.simulator.max_step_size", sim.max_step_size, "must be > 0")
    if s.sim.executor not in SIM_EXECUTORS:
        raise bad("sim.executor", s.sim.executor, f"must be one of {', '.join(SIM_EXECUTORS)}")
    if s.sim.compute_threads < 1:
        raise bad("sim.compute_threads", s.sim.compute_threads, "must be >= 1")
    if not s.sim.parallel_min_latency >= 0:
        raise bad("sim.parallel_min_latency", s.sim.parallel_min_latency, "must be >= 0 s")
    try:
        validate_world_config(s.world, f"{source}: world")
        validate_crowd_config(s.crowd_model, f"{source}: crowd_model")
        validate_camera_config(s.station.camera, f"{source}: station.camera")
        validate_lrf_config(s.station.lrf, f"{source}: station.lrf")
        validate_lrf_config(s.station.low_lrf, f"{source}: station.low_lrf")
        validate_drive_config(s.station.drive, f"{source}: station.drive")
        validate_road_config(s.road, f"{source}: road")
        validate_mcl_config(s.localization.mcl, f"{source}: localization.mcl")
        validate_hardware(s.hardware, f"{source}: hardware")
    except ValueError as err:
        raise ScenarioError(str(err)) from None


def scenario_dict(scenario: Scenario) -> dict:
    """``scenario`` as plain YAML data (``yaml_load_typed`` reads it back), for keys and files.

    ``dataclasses.asdict`` would keep the Drake config structs as objects.
    """
    return yaml.safe_load(yaml_dump_typed(scenario))
