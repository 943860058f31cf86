"""Collision events with fault attribution (DESIGN.md "Evaluation": collisions, §4).

The sim has no contact dynamics: the robot footprint may overlap other
geometry, and each onset of an overlap is one collision. The robot is at fault
when the point of its body at the contact moved toward the other geometry
faster than ``FAULT_MIN_SPEED``; a person walking into a stopped robot is a
collision too, but is counted apart. Pure Python: the CollisionMonitor system
feeds it SceneGraph contacts.
"""

from __future__ import annotations

import math
from collections.abc import Hashable, Iterable
from dataclasses import dataclass, field

# Below this the robot counts as stopped (a standing robot jitters at mm/s).
FAULT_MIN_SPEED = 0.05
KINDS = ("static", "person", "vehicle")


def contact_kind(name: str) -> str:
    """``person`` / ``vehicle`` for the crowd's ``person_<i>`` / ``vehicle_<i>``, else ``static``.

    SceneGraph names of plant geometry are scoped (``model::name``); the last
    component decides.
    """
    base = name.rsplit("::", 1)[-1]
    if base.startswith("person_"):
        return "person"
    if base.startswith("vehicle_"):
        return "vehicle"
    return "static"


@dataclass(frozen=True)
class Contact:
    """One robot/other overlap seen by a proximity query.

    ``key`` identifies the other geometry across samples (e.g. its GeometryId
    value); ``point`` is a world-frame contact point (x, y); ``normal`` is the
    world-frame direction (x, y) from the robot toward the other geometry, the
    horizontal part of a unit 3-D contact normal.
    """

    key: Hashable
    name: str
    point: tuple[float, float]
    normal: tuple[float, float]


@dataclass(frozen=True)
class CollisionEvent:
    """The onset of one collision."""

    time: float
    other: str
    kind: str
    robot_speed: float
    robot_at_fault: bool


def robot_at_fault(
    pose: tuple[float, float, float],
    velocity: tuple[float, float, float],
    contact: Contact,
    min_speed: float = FAULT_MIN_SPEED,
) -> bool:
    """True if the robot's material point at the contact moved into the other geometry.

    ``pose`` (x, y, yaw) and ``velocity`` (vx, vy, wz) are world-frame. The
    contact point's velocity v + w x r includes turning, so a corner swept into
    a wall while turning in place is the robot's fault too. A near-vertical
    normal (a low obstacle touched from above) says nothing about the approach,
    so the direction from the robot centre to the contact point replaces it.
    """
    rx, ry = contact.point[0] - pose[0], contact.point[1] - pose[1]
    vx = velocity[0] - velocity[2] * ry
    vy = velocity[1] + velocity[2] * rx
    if math.hypot(vx, vy) <= min_speed:
        return False
    nx, ny = contact.normal
    if math.hypot(nx, ny) < 0.1:
        nx, ny = rx, ry
    return vx * nx + vy * ny > 0.0


@dataclass
class CollisionLog:
    """Side log of collision events (never influences the simulation)."""

    events: list[CollisionEvent] = field(default_factory=list)

    def observe(
        self,
        time: float,
        previous: frozenset,
        contacts: Iterable[Contact],
        pose: tuple[float, float, float],
        velocity: tuple[float, float, float],
    ) -> tuple[frozenset, list[CollisionEvent]]:
        """Record one event per contact not in ``previous``; return (current keys, new events).

        A contact that persists over samples is counted once, at its onset;
        leaving and touching again is a new collision.
        """
        by_key: dict[Hashable, Contact] = {}
        for c in contacts:
            by_key.setdefault(c.key, c)
        speed = math.hypot(velocity[0], velocity[1])
        new = [
            CollisionEvent(time, c.name, contact_kind(c.name), speed,
                           robot_at_fault(pose, velocity, c))
            for key, c in sorted(by_key.items(), key=lambda kv: kv[1].name)
            if key not in previous
        ]
        self.events.extend(new)
        return frozenset(by_key), new

    def count(self, *, kind: str | None = None, robot_at_fault: bool | None = None) -> int:
        """Number of events, optionally of one ``kind`` and/or fault attribution."""
        if kind is not None and kind not in KINDS:
            raise ValueError(f"CollisionLog.count kind = {kind!r}: must be one of {KINDS}")
        return sum(
            1 for e in self.events
            if (kind is None or e.kind == kind)
            and (robot_at_fault is None or e.robot_at_fault == robot_at_fault)
        )
