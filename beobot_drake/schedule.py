"""Static multi-rate schedule: resolve ``after:`` triggers and validate.

DESIGN.md "Timing model": every module is periodic (period, offset) or runs
``after:`` another module, in which case it inherits the upstream period and
its offset is upstream offset + upstream latency + transport delay. The
builder rejects cycles, ``after:`` chains with mismatched periods, and a
pipeline whose latency needs more results in flight than its queue allows.
This reproduces the paper's fixed timelines (Figs. 5, 10, 12, 14) before any
simulation runs.
"""

import math
from dataclasses import dataclass, replace

from beobot_drake.timing_config import Timing

EPS = 1e-9


class ScheduleError(ValueError):
    """The declared module timings cannot form a valid schedule."""


@dataclass(frozen=True)
class ModuleTiming:
    """A module's declared timing plus what the charts need to group it."""

    name: str
    timing: Timing
    subsystem: str
    output: str


@dataclass(frozen=True)
class ScheduleEntry:
    """One module's resolved trigger: the numbers the TimedModule runs with."""

    name: str
    subsystem: str
    output: str
    trigger: str
    period: float
    offset: float
    latency_kind: str
    latency: float
    policy: str
    max_in_flight: int
    transport_delay: float

    def resolved_timing(self, declared: Timing) -> Timing:
        """``declared`` with the resolved period and offset filled in."""
        return replace(declared, period=self.period, offset=self.offset)


def build_schedule(modules: list[ModuleTiming]) -> list[ScheduleEntry]:
    """Resolve every module's trigger; raise ``ScheduleError`` when invalid."""
    by_name: dict[str, ModuleTiming] = {}
    for m in modules:
        if m.name in by_name:
            raise ScheduleError(f"module {m.name!r} is declared twice")
        by_name[m.name] = m
    resolved: dict[str, ScheduleEntry] = {}

    def resolve(name: str, chain: list[str]) -> ScheduleEntry:
        if name in resolved:
            return resolved[name]
        if name in chain:
            cycle = " -> ".join(chain[chain.index(name):] + [name])
            raise ScheduleError(f"`after:` cycle: {cycle}")
        m = by_name[name]
        t = m.timing
        if t.after:
            if t.after not in by_name:
                raise ScheduleError(
                    f"module {name!r}: after {t.after!r}: no such module; "
                    f"modules: {', '.join(sorted(by_name))}"
                )
            up = resolve(t.after, chain + [name])
            if t.period > 0 and abs(t.period - up.period) > EPS:
                raise ScheduleError(
                    f"module {name!r}: period {t.period:g} s does not match the period "
                    f"{up.period:g} s of {t.after!r} it runs after"
                )
            period = up.period
            offset = up.offset + up.latency + t.transport_delay + t.offset
            trigger = f"after:{t.after}"
        else:
            if not t.period > 0:
                raise ScheduleError(f"module {name!r}: period {t.period!r} must be > 0")
            period, offset, trigger = t.period, t.offset, "periodic"
        lat = t.latency.mean
        if t.busy_policy == "pipeline" and t.latency.kind == "fixed":
            needed = math.ceil(lat / period - EPS) if lat > 0 else 1
            if needed > t.max_in_flight:
                raise ScheduleError(
                    f"module {name!r}: pipeline latency {lat:g} s is longer than "
                    f"{t.max_in_flight} x period {period:g} s; set max_in_flight >= {needed} "
                    f"or busy_policy: skip"
                )
        entry = ScheduleEntry(
            name=name, subsystem=m.subsystem, output=m.output, trigger=trigger,
            period=period, offset=offset, latency_kind=t.latency.kind, latency=lat,
            policy=t.busy_policy, max_in_flight=t.max_in_flight,
            transport_delay=t.transport_delay,
        )
        resolved[name] = entry
        return entry

    return [resolve(m.name, []) for m in modules]


SCHEDULE_COLUMNS = ("module", "subsystem", "output", "trigger", "period", "offset",
                    "latency_kind", "latency_s", "policy", "transport_delay")


def schedule_rows(entries: list[ScheduleEntry]) -> list[tuple]:
    """Rows in ``SCHEDULE_COLUMNS`` order (for schedule.csv)."""
    return [(e.name, e.subsystem, e.output, e.trigger, e.period, e.offset, e.latency_kind,
             e.latency, e.policy, e.transport_delay) for e in entries]


def format_schedule(entries: list[ScheduleEntry]) -> str:
    """The schedule as a text table: module, trigger, period, offset, latency, policy."""
    head = ("module", "subsystem", "trigger", "rate Hz", "period s", "offset s", "latency",
            "policy")
    rows = [head]
    for e in entries:
        lat = f"{e.latency * 1e3:.1f} ms" + ("" if e.latency_kind == "fixed" else
                                            f" ({e.latency_kind})")
        rows.append((e.name, e.subsystem, e.trigger, f"{1.0 / e.period:.3g}",
                     f"{e.period:.6g}", f"{e.offset:.6g}", lat, e.policy))
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)
