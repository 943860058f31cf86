"""ManualDriver: the route-following stand-in for the human driver (§4).

Runs at 20 Hz (the motor command rate of DESIGN.md's port table). It reads
the true pose, as a human driver knows where they are, and the laser scan, to
wait for people in its way; the algorithm is
``beobot_drake.driver.route_follower``.
"""

import numpy as np

from beobot_drake.driver.driver_config import ManualDriverConfig
from beobot_drake.driver.route_follower import RouteFollower
from beobot_drake.messages import MotorCommand
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import Timing
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.topological_map import Route


class ManualDriver(TimedModule):
    """Follows the route, as the paper's human driver does (§4).

    .. pydrake_system::

        name: ManualDriver
        input_ports:
        - ground_truth
        - laser_scan
        output_ports:
        - motor_command
    """

    NAME = "manual_driver"
    SUBSYSTEM = "driver"
    OUTPUT = "motor_command"

    def __init__(self, *, route: Route, config: ManualDriverConfig, timing: Timing,
                 max_speed: float, lrf_mount_x: float, trace: TimingTrace | None = None,
                 seed: int = 0) -> None:
        self._follower = RouteFollower(route, config, max_speed)
        self._lrf_x = lrf_mount_x
        super().__init__(timing=timing, model_value=MotorCommand(0.0, 0.0, 0.0),
                         stamped_output=False, trace=trace, seed=seed)
        self.DeclareTimedAbstractInput("ground_truth")
        self.DeclareTimedAbstractInput("laser_scan")

    def initial_memory(self) -> tuple[float, bool]:
        """(arc length along the route, finished)."""
        return (0.0, False)

    def compute(self, t: float, inputs: dict, memory: tuple[float, bool],
                rng: None) -> tuple[MotorCommand, tuple[float, bool]]:
        gt = inputs["ground_truth"]
        if memory[1]:
            return MotorCommand(gt.stamp, 0.0, 0.0), memory
        scan = inputs["laser_scan"]
        points = None
        if scan is not None:
            ok = np.isfinite(scan.ranges)
            ang = scan.angles()[ok]
            r = scan.ranges[ok]
            points = np.c_[self._lrf_x + r * np.cos(ang), r * np.sin(ang)]
        d = self._follower.decide(gt.x, gt.y, gt.yaw, points)
        return MotorCommand(gt.stamp, d.v, d.omega), (d.s, d.finished)

    def progress(self, context) -> tuple[float, bool]:
        """(route arc length reached, finished) from this system's context."""
        return self.memory_in(context)
