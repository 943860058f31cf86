"""Oracle road and location modules (named baselines, never the default).

They stand in for ``road_heading`` (§3.2.1) and ``mcl`` (§3.1) with the same
output ports and rates, so the brain wiring is identical; the algorithms are
``beobot_drake.oracles``.
"""

from collections.abc import Callable
from functools import partial

from beobot_drake.oracles import oracle_location, oracle_road
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.topological_map import Route


class _Oracle(TimedModule):
    """A module whose output is ``fn(route, ground_truth)``."""

    SUBSYSTEM = "oracle"

    def __init__(self, *, fn: Callable, route: Route, timing: Timing,
                 trace: TimingTrace | None) -> None:
        self._fn = fn
        self._route = route
        super().__init__(timing=timing, model_value=None, trace=trace)
        self.DeclareTimedAbstractInput("ground_truth")

    def compute(self, t: float, inputs: dict, memory: None, rng: None) -> tuple[object, None]:
        truth = inputs["ground_truth"]
        return (None if truth is None else self._fn(self._route, truth)), None


class OracleRoad(_Oracle):
    """The road estimate from the truth; ``long_g_m`` is the road config's Eq. 7 long(g).

    .. pydrake_system::

        name: OracleRoad
        input_ports:
        - ground_truth
        output_ports:
        - road_estimate
    """

    NAME = "oracle_road"
    OUTPUT = "road_estimate"

    def __init__(self, *, route: Route, timing: Timing, long_g_m: float,
                 trace: TimingTrace | None = None):
        super().__init__(fn=partial(oracle_road, long_g_m=long_g_m), route=route,
                         timing=timing, trace=trace)


class OracleLocation(_Oracle):
    """The route location from the truth, where MCL would put it.

    .. pydrake_system::

        name: OracleLocation
        input_ports:
        - ground_truth
        output_ports:
        - location
    """

    NAME = "oracle_location"
    OUTPUT = "location"

    def __init__(self, *, route: Route, timing: Timing, trace: TimingTrace | None = None):
        super().__init__(fn=oracle_location, route=route, timing=timing, trace=trace)
