"""Wheelchair drive LeafSystem (DESIGN.md "Plant and sensors", §3.2, §4)."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import (
    BasicVector,
    Context,
    ContinuousState,
    DiagramBuilder,
    DiscreteValues,
    LeafSystem,
)
from pydrake.systems.primitives import MatrixGain

from beobot_drake.messages import MotorCommand
from beobot_drake.plant import drive_model as dm
from beobot_drake.plant.drive_config import DriveConfig
from beobot_drake.systems.beobot_handles import BeobotHandles

# Continuous state layout.
_LAG_L, _LAG_R, _BATTERY, _ANGLE_L, _ANGLE_R = range(5)
# Slip noise is held piecewise constant over this period (10 Hz: slower than
# the 20 Hz command, so it reads as wheel-ground slip, not encoder jitter).
SLIP_PERIOD = 0.1


class WheelchairDrive(LeafSystem):
    """Turns (v, omega) motor commands into PlanarJoint forces (§4 wheelchair base).

    .. pydrake_system::

        name: WheelchairDrive
        input_ports:
        - motor_command
        - state
        output_ports:
        - generalized_force
        - wheel_angles
        - battery
        - top_speed

    ``motor_command``: abstract ``MotorCommand`` (body v m/s, omega rad/s).
    ``state``: plant state [x, y, yaw, vx, vy, wz] of the robot's PlanarJoint
    (world-frame velocities). ``generalized_force``: [fx, fy, tau_z] in the
    world frame for the plant's applied generalized force. ``wheel_angles``:
    cumulative (left, right) wheel rotation in rad, integrated from the actual
    wheel ground speeds (times 1 + slip, if ``wheel_slip_std`` > 0) for the
    encoders to quantize (§3.1). ``battery``: charge in [0, 1]; ``top_speed``:
    the battery-limited top wheel speed, m/s (§4).

    Continuous state: the two lagged wheel speed targets, the charge and the
    two wheel angles. With ``wheel_slip_std`` > 0 a 10 Hz discrete update
    draws each wheel's slip factor from a generator seeded by (seed, tick
    index), so reruns and re-created contexts give the same noise.

    The lateral no-slip damper is an explicit stiff force: pass the
    integrator's ``max_step`` to have it checked against m / C (0.01 s at the
    defaults). ``generalized_force`` depends on the plant state and the lagged
    targets only, so there is no direct feedthrough from the command.
    """

    def __init__(self, *, config: DriveConfig, seed: int = 0, max_step: float | None = None):
        super().__init__()
        if max_step is not None:
            dm.check_step(config, max_step)
        self._config = config
        self._model = dm.DriveModel(config)
        self._inv_radius = 1.0 / config.wheel_radius
        if seed < 0:
            raise ValueError(f"WheelchairDrive seed = {seed!r}: must be >= 0")
        self._seed = int(seed)
        self._slip_std = float(config.wheel_slip_std)
        if self._slip_std < 0:
            raise ValueError(
                f"station.drive.wheel_slip_std = {config.wheel_slip_std!r}: must be >= 0"
            )
        self._command_port = self.DeclareAbstractInputPort(
            "motor_command", AbstractValue.Make(MotorCommand(0.0, 0.0, 0.0))
        )
        self._state_port = self.DeclareVectorInputPort("state", 6)
        initial = np.zeros(5)
        initial[_BATTERY] = config.battery_initial
        self.DeclareContinuousState(BasicVector(initial), 0, 0, 5)
        self._has_slip = self._slip_std > 0
        if self._has_slip:
            self.DeclareDiscreteState(2)
            self.DeclarePeriodicDiscreteUpdateEvent(SLIP_PERIOD, 0.0, self._update_slip)
        xc = {self.xc_ticket()}
        self.DeclareVectorOutputPort(
            "generalized_force", 3, self._calc_force,
            prerequisites_of_calc=xc | {self._state_port.ticket()},
        )
        self.DeclareVectorOutputPort(
            "wheel_angles", 2, self._calc_angles, prerequisites_of_calc=xc
        )
        self.DeclareVectorOutputPort("battery", 1, self._calc_battery, prerequisites_of_calc=xc)
        self.DeclareVectorOutputPort(
            "top_speed", 1, self._calc_top_speed, prerequisites_of_calc=xc
        )

    @staticmethod
    def AddToBuilder(
        builder: DiagramBuilder,
        *,
        plant: MultibodyPlant,
        handles: BeobotHandles,
        config: DriveConfig,
        seed: int = 0,
        max_step: float | None = None,
        name: str = "wheelchair_drive",
    ) -> WheelchairDrive:
        """Add the drive and wire it to the (finalized) plant; ``motor_command`` stays open.

        If the plant has more velocities than the robot's PlanarJoint, the
        force is mapped onto the joint's velocity indices with a MatrixGain.
        """
        drive = builder.AddNamedSystem(name, WheelchairDrive(
            config=config, seed=seed, max_step=max_step))
        builder.Connect(plant.get_state_output_port(handles.model_instance),
                        drive.GetInputPort("state"))
        force = drive.GetOutputPort("generalized_force")
        if plant.num_velocities() != 3:
            selector = np.zeros((plant.num_velocities(), 3))
            start = handles.planar_joint.velocity_start()
            selector[start:start + 3, :] = np.eye(3)
            gain = builder.AddNamedSystem(f"{name}_force_map", MatrixGain(selector))
            builder.Connect(force, gain.get_input_port())
            force = gain.get_output_port()
        builder.Connect(force, plant.get_applied_generalized_force_input_port())
        return drive

    def _calc_force(self, context: Context, output: BasicVector) -> None:
        # Depends on the lagged targets and the plant state only, not on the
        # command: no direct feedthrough from the brain to the plant.
        xc = context.get_continuous_state_vector().CopyToVector().tolist()
        _, _, yaw, vx, vy, wz = self._state_port.Eval(context).tolist()
        output.SetFromVector(self._model.generalized_force(
            xc[_LAG_L], xc[_LAG_R], yaw, vx, vy, wz))

    def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
        xc = context.get_continuous_state_vector().CopyToVector().tolist()
        _, _, yaw, vx, vy, wz = self._state_port.Eval(context).tolist()
        left, right = self._model.ground_speeds(yaw, vx, vy, wz)
        command = self._command_port.Eval(context)
        rate_l, rate_r = self._model.lag_rates(command.v, command.omega, xc[_LAG_L],
                                               xc[_LAG_R], xc[_BATTERY])
        slip_l = slip_r = 0.0
        if self._has_slip:
            slip_l, slip_r = context.get_discrete_state_vector().CopyToVector().tolist()
        derivatives.get_mutable_vector().SetFromVector([
            rate_l,
            rate_r,
            self._model.battery_rate(left, right, xc[_BATTERY]),
            left * (1.0 + slip_l) * self._inv_radius,
            right * (1.0 + slip_r) * self._inv_radius,
        ])

    def _update_slip(self, context: Context, discrete_state: DiscreteValues) -> None:
        tick = int(round(context.get_time() / SLIP_PERIOD))
        rng = np.random.default_rng([self._seed, tick])
        discrete_state.set_value(rng.normal(0.0, self._slip_std, 2))

    def _calc_angles(self, context: Context, output: BasicVector) -> None:
        xc = context.get_continuous_state_vector()
        output.SetFromVector([xc.GetAtIndex(_ANGLE_L), xc.GetAtIndex(_ANGLE_R)])

    def _calc_battery(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, context.get_continuous_state_vector().GetAtIndex(_BATTERY))

    def _calc_top_speed(self, context: Context, output: BasicVector) -> None:
        charge = context.get_continuous_state_vector().GetAtIndex(_BATTERY)
        output.SetAtIndex(0, dm.top_speed(self._config, charge))
