"""Side log of the brain's estimates and decisions, for evaluation only (§4).

Samples at ``period`` (30 Hz: §4.1 samples the localization error at 30 Hz)
the latest location estimate, the goal manager's mode, the planner's
mode and the map-lateral offset (NaN when not valid), and keeps each new
landmark match with the time MCL could first use it (``matches``). It
never feeds back into the run; the summary reads ``rows`` and ``matches``.
"""

import math

from pydrake.common.value import Value
from pydrake.systems.framework import EventStatus, LeafSystem

from beobot_drake.messages import LandmarkMatch
from beobot_drake.systems.port_values import read_input


class BrainLog(LeafSystem):
    """Rows (t, location s or NaN, location valid, goal mode, turning, stop, plan mode,
    map-lateral offset or NaN).

    .. pydrake_system::

        name: BrainLog
        input_ports:
        - location
        - nav_goal
        - plan_mode
        - landmark_match
        - map_lateral
        output_ports: []
    """

    def __init__(self, period: float) -> None:
        super().__init__()
        self.set_name("brain_log")
        self._loc = self.DeclareAbstractInputPort("location", Value[object](None))
        self._goal = self.DeclareAbstractInputPort("nav_goal", Value[object](None))
        self._plan = self.DeclareAbstractInputPort("plan_mode", Value[object](None))
        self._match = self.DeclareAbstractInputPort("landmark_match", Value[object](None))
        self._lateral = self.DeclareAbstractInputPort("map_lateral", Value[object](None))
        self.rows: list[tuple[float, float, bool, str, bool, bool, str, float]] = []
        self.matches: list[tuple[float, LandmarkMatch]] = []
        self.DeclarePeriodicPublishEvent(period, 0.0, self._sample)

    def _sample(self, context) -> EventStatus:
        loc = read_input(self._loc, context)
        goal = read_input(self._goal, context)
        plan = read_input(self._plan, context)
        match = read_input(self._match, context)
        lateral = read_input(self._lateral, context)
        if match is not None and (not self.matches or self._key(self.matches[-1][1])
                                  != self._key(match)):
            self.matches.append((context.get_time(), match))
        self.rows.append((
            context.get_time(),
            math.nan if loc is None else float(loc.s),
            bool(loc is not None and loc.valid),
            "" if goal is None else goal.mode,
            bool(goal is not None and goal.turning),
            bool(goal is not None and goal.stop),
            plan if isinstance(plan, str) else "",
            float(lateral.lateral) if lateral is not None and lateral.valid else math.nan))
        return EventStatus.Succeeded()

    @staticmethod
    def _key(match: LandmarkMatch) -> tuple[float, int]:
        return match.stamp, match.landmark_id
