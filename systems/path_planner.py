"""PathPlannerSystem: A* + elastic band + DWA to the motor command (§3.2.3, Figs. 13-14).

Triggered by the grid map output (20 Hz) with a 12 ms latency (Fig. 14:
A* 5 ms, elastic band 1.8 ms, DWA 5 ms). It reads the local map, the goal
manager's NavGoal and the fused odometry (current v, omega and the pose that
carries the previous path across grid shifts), and publishes the raw
MotorCommand stamped with the local map's stamp. Without a local map or a
goal it commands zero. The algorithm is
``beobot_drake.navigation.path_planner``; its state (with the scan obstacle
tracks that give the DWA its moving obstacles) and the last PlanDebug stay in
this module's memory; ``plan_debug`` shows the last frame's PlanDebug (for the
dashboard and Meshcat) and ``plan_mode`` its
mode ("path", "avoid", "yield", "no_path_straight", "spin", "stop"; "" before
the first plan) for the brain log.
"""

from dataclasses import replace

from beobot_drake.messages import MotorCommand
from beobot_drake.navigation import path_planner as planning
from beobot_drake.navigation.planner_config import PlannerConfig
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace


class PathPlannerSystem(TimedModule):
    """A*, elastic band and DWA from the local map to the motor command (§3.2.3).

    .. pydrake_system::

        name: PathPlannerSystem
        input_ports:
        - local_map
        - nav_goal
        - odometry
        output_ports:
        - motor_command
        - plan_mode
        - plan_debug
    """

    NAME = "path_planner"
    SUBSYSTEM = "navigation"
    OUTPUT = "motor_command"

    def __init__(self, *, config: PlannerConfig, timing: Timing,
                 trace: TimingTrace | None = None, seed: int = 0) -> None:
        self._planner = planning.PathPlanner(config)
        super().__init__(timing=timing, model_value=MotorCommand(0.0, 0.0, 0.0),
                         stamped_output=False, trace=trace, seed=seed)
        for name in ("local_map", "nav_goal", "odometry"):
            self.DeclareTimedAbstractInput(name)
        self.DeclareMemoryOutputPort("plan_mode", _mode, "")
        self.DeclareMemoryOutputPort("plan_debug", _debug)

    def initial_memory(self) -> tuple[planning.PlannerState, planning.PlanDebug | None]:
        """(planner state, last PlanDebug)."""
        return (planning.PlannerState(), None)

    def compute(self, t: float, inputs: dict, memory: tuple,
                rng: None) -> tuple[MotorCommand, tuple]:
        local_map, goal = inputs["local_map"], inputs["nav_goal"]
        state = memory[0]
        if local_map is None or goal is None:
            return (MotorCommand(t if local_map is None else local_map.stamp, 0.0, 0.0),
                    (replace(state, command=(0.0, 0.0)), None))
        command, state, debug = self._planner.plan(local_map, goal, inputs["odometry"], state)
        return command, (state, debug)

    def debug(self, context) -> planning.PlanDebug | None:
        """The last frame's PlanDebug (A* path, smoothed path, DWA arc, mode) in ``context``."""
        return self.memory_in(context)[1]


def _debug(memory: tuple) -> planning.PlanDebug | None:
    return memory[1]


def _mode(memory: tuple) -> str:
    return "" if memory[1] is None else memory[1].mode
