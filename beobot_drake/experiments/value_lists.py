"""Split ``--set key=v1,v2,...`` into its values (the sweep grid's axes).

A value may itself hold commas inside YAML flow collections or quotes, e.g.
``station.camera.timing.latency={kind: normal, mean: 0.03},{kind: fixed, mean: 0.01}``
is two values and ``oracles=[road,location]`` is one. Only commas at the top
level (outside ``{}``, ``[]`` and quotes) separate values.
"""

from __future__ import annotations

OPENERS = {"{": "}", "[": "]"}
CLOSERS = {"}": "{", "]": "["}


class ValueListError(ValueError):
    """A ``--set`` value list is malformed (names the item and why)."""


def split_key_values(item: str) -> tuple[str, list[str]]:
    """``'a.b=1,2,3'`` -> ``('a.b', ['1', '2', '3'])``; raises ``ValueListError``."""
    if "=" not in item:
        raise ValueListError(f"--set {item!r}: expected key=value[,value...]")
    key, raw = item.split("=", 1)
    key = key.strip()
    if not key or any(not p for p in key.split(".")):
        raise ValueListError(f"--set {item!r}: empty key or empty part in {key!r}")
    return key, split_values(raw, f"--set {item}")


def split_values(raw: str, source: str = "value list") -> list[str]:
    """Top-level comma split of ``raw``; each value stripped and non-empty."""
    values: list[str] = []
    stack: list[str] = []
    quote = ""
    start = 0
    for i, ch in enumerate(raw):
        if quote:
            if ch == quote:
                quote = ""
            continue
        if ch in "'\"":
            quote = ch
        elif ch in OPENERS:
            stack.append(ch)
        elif ch in CLOSERS:
            if not stack or stack[-1] != CLOSERS[ch]:
                raise ValueListError(f"{source}: unbalanced {ch!r} at character {i} of {raw!r}")
            stack.pop()
        elif ch == "," and not stack:
            values.append(raw[start:i])
            start = i + 1
    if quote:
        raise ValueListError(f"{source}: unterminated quote {quote} in {raw!r}")
    if stack:
        raise ValueListError(f"{source}: unclosed {stack[-1]!r} in {raw!r}")
    values.append(raw[start:])
    values = [v.strip() for v in values]
    for k, v in enumerate(values):
        if not v:
            raise ValueListError(f"{source}: value {k + 1} of {raw!r} is empty")
    return values
