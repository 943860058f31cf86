"""Goal manager module (§3.2.3, last part).

Runs at 20 Hz, the rate of the planner it feeds. It reads the latest
location, road estimate, fused odometry, IMU heading and (beyond the paper)
the map-lateral offset, and publishes the
intermediate goal, the map heading, turns and the stop; the algorithm is
``beobot_drake.navigation.goal_manager``. Any input may be missing: the
degraded modes of §3.2.3 take over.
"""

from beobot_drake.navigation.goal_config import GoalManagerConfig
from beobot_drake.navigation.goal_manager import GoalManager, GoalState
from beobot_drake.navigation.nav_goal import NavGoal
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.topological_map import Route


class GoalManagerSystem(TimedModule):
    """The intermediate goal, the turns and the stop along the topological path (§3.2.3).

    .. pydrake_system::

        name: GoalManagerSystem
        input_ports:
        - location
        - road_estimate
        - odometry
        - imu
        - map_lateral
        output_ports:
        - nav_goal
    """

    NAME = "goal_manager"
    SUBSYSTEM = "navigation"
    OUTPUT = "nav_goal"

    def __init__(self, *, route: Route, config: GoalManagerConfig, timing: Timing | None = None,
                 trace: TimingTrace | None = None, seed: int = 0) -> None:
        self._manager = GoalManager(route, config)
        super().__init__(timing=timing or config.timing, model_value=None, trace=trace, seed=seed)
        for name in ("location", "road_estimate", "odometry", "imu", "map_lateral"):
            self.DeclareTimedAbstractInput(name)

    def initial_memory(self) -> GoalState:
        return GoalState()

    def compute(self, t: float, inputs: dict, memory: GoalState,
                rng: None) -> tuple[NavGoal | None, GoalState]:
        imu = inputs["imu"]
        memory, goal = self._manager.step(
            memory, t, location=inputs["location"], road=inputs["road_estimate"],
            odometry=inputs["odometry"], imu_heading=None if imu is None else imu.heading,
            map_lateral=inputs["map_lateral"])
        return goal, memory

    def state(self, context) -> GoalState:
        """The goal manager's memory in ``context`` (turns done, stopped)."""
        return self.memory_in(context)
