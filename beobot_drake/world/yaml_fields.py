"""Checked reading of world YAML files: every error names the file, the field path and the value.

The campus spec and the topological map are hand-editable files; a typo must
say where it is (``campus.yaml: buildings[3].height = 'tall': expected a
number``), not surface as a KeyError deep inside the renderer.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import yaml

_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class WorldFileError(ValueError):
    """A world file (campus spec or topological map) is malformed."""


class FieldReader:
    """Reads typed fields out of parsed YAML; raises ``error`` naming file, path and value."""

    def __init__(self, source: str, error: type[WorldFileError]) -> None:
        self.source = source
        self.error = error

    def fail(self, path: str, value: object, why: str) -> WorldFileError:
        return self.error(f"{self.source}: {path} = {value!r}: {why}")

    def load(self, path: Path) -> dict:
        """Parse ``path``; the top level must be a mapping."""
        if not path.is_file():
            raise self.error(f"{self.source}: file not found")
        try:
            data = yaml.load(path.read_text(encoding="utf-8"), Loader=_LOADER)
        except UnicodeDecodeError as err:
            raise self.error(f"{self.source}: not UTF-8 text: {err}") from None
        except yaml.YAMLError as err:
            raise self.error(f"{self.source}: malformed YAML: {err}") from None
        if not isinstance(data, dict):
            raise self.fail("<top level>", type(data).__name__, "must be a mapping")
        return data

    def mapping(self, value: object, path: str) -> dict:
        if not isinstance(value, dict):
            raise self.fail(path, value, "expected a mapping")
        return value

    def field(self, d: dict, key: str, path: str) -> Any:
        if key not in d:
            raise self.error(f"{self.source}: {path}.{key}: missing field (have: "
                             f"{', '.join(sorted(map(str, d))) or 'nothing'})")
        return d[key]

    def number(self, d: dict, key: str, path: str, lo: float = -math.inf,
               hi: float = math.inf, default: float | None = None) -> float:
        if default is not None and key not in d:
            return default
        v = self.field(d, key, path)
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise self.fail(f"{path}.{key}", v, "expected a finite number")
        if not lo <= v <= hi:
            raise self.fail(f"{path}.{key}", v, f"must be in [{lo}, {hi}]")
        return float(v)

    def string(self, d: dict, key: str, path: str, choices: tuple[str, ...] | None = None,
               default: str | None = None) -> str:
        if default is not None and key not in d:
            return default
        v = self.field(d, key, path)
        if not isinstance(v, str) or not v:
            raise self.fail(f"{path}.{key}", v, "expected a non-empty string")
        if choices is not None and v not in choices:
            raise self.fail(f"{path}.{key}", v, f"must be one of {', '.join(choices)}")
        return v

    def items(self, d: dict, key: str, path: str, allow_empty: bool = False) -> list:
        v = self.field(d, key, path)
        if not isinstance(v, list) or (not v and not allow_empty):
            raise self.fail(f"{path}.{key}", v, "expected a non-empty list")
        return v

    def numbers(self, d: dict, key: str, path: str, n: int, lo: float = -math.inf,
                hi: float = math.inf) -> tuple[float, ...]:
        return self.number_list(self.field(d, key, path), f"{path}.{key}", n, lo, hi)

    def number_list(self, v: object, path: str, n: int, lo: float = -math.inf,
                    hi: float = math.inf) -> tuple[float, ...]:
        if not isinstance(v, list) or len(v) != n:
            raise self.fail(path, v, f"expected a list of {n} numbers")
        for i, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, int | float) or not lo <= x <= hi:
                raise self.fail(f"{path}[{i}]", x, f"expected a number in [{lo}, {hi}]")
        return tuple(float(x) for x in v)

    def unique_id(self, d: dict, key: str, path: str, seen: set[str]) -> str:
        v = self.string(d, key, path)
        if v in seen:
            raise self.fail(f"{path}.{key}", v, "duplicate id")
        seen.add(v)
        return v
