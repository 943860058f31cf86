"""Ground truth of the sim station, for evaluation only (never wired to the brain).

``GroundTruthLog`` samples it at a fixed rate into a side log for the
summary metrics (§4: distance, speed, lateral deviation, localization error),
spooled to a temporary file so that a long run's memory stays flat (issue 14).
"""

import math

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import EventStatus, LeafSystem

from beobot_drake.messages import GroundTruth
from beobot_drake.row_spool import RowSpool


def ground_truth_from_state(t: float, x: np.ndarray) -> GroundTruth:
    """Pose and body-frame speed from the PlanarJoint state [x, y, yaw, vx, vy, wz]."""
    yaw = float(x[2])
    v = float(x[3] * math.cos(yaw) + x[4] * math.sin(yaw))
    return GroundTruth(t, float(x[0]), float(x[1]), yaw, v, float(x[5]))


class GroundTruthSource(LeafSystem):
    """The robot's true pose and velocity, for evaluation and the oracles.

    .. pydrake_system::

        name: GroundTruthSource
        input_ports:
        - robot_state
        output_ports:
        - ground_truth
    """

    def __init__(self) -> None:
        super().__init__()
        self.set_name("ground_truth")
        self._state = self.DeclareVectorInputPort("robot_state", 6)
        self.DeclareAbstractOutputPort(
            "ground_truth", lambda: Value[object](GroundTruth(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
            self._calc, prerequisites_of_calc={self._state.ticket()})

    def _calc(self, context, output) -> None:
        output.set_value(ground_truth_from_state(context.get_time(),
                                                 self._state.Eval(context)))


class GroundTruthLog(LeafSystem):
    """Appends (t, x, y, yaw, v, omega) rows at ``period``; a side log.

    .. pydrake_system::

        name: ground_truth_log
        input_ports:
        - robot_state
    """

    def __init__(self, period: float) -> None:
        super().__init__()
        self.set_name("ground_truth_log")
        self._state = self.DeclareVectorInputPort("robot_state", 6)
        self._rows = RowSpool(6)
        self.DeclarePeriodicPublishEvent(period, 0.0, self._sample)

    def _sample(self, context) -> EventStatus:
        g = ground_truth_from_state(context.get_time(), self._state.Eval(context))
        self._rows.append((g.stamp, g.x, g.y, g.yaw, g.v, g.omega))
        return EventStatus.Succeeded()

    def array(self) -> np.ndarray:
        """(N, 6) samples: t, x, y, yaw, v, omega."""
        return self._rows.array()
