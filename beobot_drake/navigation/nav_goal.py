"""The goal manager's output to the grid map and the planner (§3.2.3, last part)."""

from __future__ import annotations

from dataclasses import dataclass

from beobot_drake.messages import Immutable


@dataclass(frozen=True)
class NavGoal(Immutable):
    """Where the local planner should head next.

    ``map_heading`` is the absolute heading (rad) the grid map aligns its up
    axis with (the road direction; updated after a turn completes). ``goal`` is
    the intermediate goal in the map metric frame (f, l) of ``local_map.py``;
    it may lie beyond the grid, in which case the planner uses the border goal
    layer. ``speed`` is the target speed (m/s); ``stop`` requests zero motion
    (destination reached); ``turning`` is True during a turn procedure; ``mode``
    names the source of guidance ("route", "road", "heading_hold").
    ``corridor`` is the road as (l of its centre, half-width) in the map
    metric frame, or None: the planner prefers paths that stay inside it.
    """

    stamp: float
    map_heading: float
    goal: tuple[float, float]
    speed: float
    stop: bool = False
    turning: bool = False
    mode: str = "route"
    corridor: tuple[float, float] | None = None
