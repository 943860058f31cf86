"""Wheelchair drive: pure model units and closed runs on the real Drake plant."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import PrismaticJoint, SpatialInertia
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from beobot_drake.config import SimConfig
from beobot_drake.diagrams.robot import AddBeobot, set_start_pose
from beobot_drake.messages import MotorCommand
from beobot_drake.plant import drive_model as dm
from beobot_drake.plant.drive_config import DriveConfig
from beobot_drake.systems.wheelchair_drive import WheelchairDrive

CFG = DriveConfig()


# ---- pure model -------------------------------------------------------------

def test_kinematics_and_top_speed():
    left, right = dm.wheel_speeds(0.5, 1.0, CFG.half_track)
    assert (left, right) == pytest.approx((0.5 - 0.26, 0.5 + 0.26))
    assert dm.top_speed(CFG, 1.0) == pytest.approx(0.89)
    assert dm.top_speed(CFG, 0.0) == pytest.approx(0.89 * 0.7)
    assert dm.top_speed(CFG, 0.5) == pytest.approx(0.89 * 0.85)
    assert dm.top_speed(CFG, -0.2) == dm.top_speed(CFG, 0.0)


def test_wheel_targets_keep_turn_radius_when_limited():
    model = dm.DriveModel(CFG)
    left, right = model.wheel_targets(2.0, 1.0, 1.0)
    assert max(abs(left), abs(right)) == pytest.approx(0.89)
    v, omega = 0.5 * (left + right), (right - left) / (2 * CFG.half_track)
    assert v / omega == pytest.approx(2.0)
    assert model.wheel_targets(0.3, 0.2, 1.0) == pytest.approx(
        dm.wheel_speeds(0.3, 0.2, CFG.half_track))


def test_lag_rates_clip_to_accel_limit():
    model = dm.DriveModel(CFG)
    assert model.lag_rates(0.1, 0.0, 0.0, 0.0, 1.0) == pytest.approx((0.4, 0.4))
    assert model.lag_rates(0.8, 0.0, 0.0, 0.0, 1.0) == pytest.approx((1.0, 1.0))
    assert model.lag_rates(-0.8, 0.0, 0.0, 0.0, 1.0) == pytest.approx((-1.0, -1.0))


def test_forces_rotate_into_world_and_damp_lateral_slip():
    model = dm.DriveModel(CFG)
    # Facing +y, wheels 0.1 m/s slower than their targets: thrust along +y.
    fx, fy, tau = model.generalized_force(0.5, 0.5, math.pi / 2, 0.0, 0.4, 0.0)
    gain = CFG.mass / (2 * dm.WHEEL_SPEED_TRACKING_TIME)
    assert fx == pytest.approx(0.0, abs=1e-9)
    assert fy == pytest.approx(2 * gain * 0.1, rel=1e-6)
    assert tau == pytest.approx(0.0, abs=1e-9)
    # Facing +x, sliding sideways at 1 mm/s: the damper pushes back.
    fx, fy, _ = model.generalized_force(0.4, 0.4, 0.0, 0.4, 0.001, 0.0)
    assert fy == pytest.approx(-CFG.lateral_damping * 0.001)
    assert fx == pytest.approx(0.0, abs=1e-6)
    # Right wheel faster than target, left slower: turns clockwise (negative torque).
    _, _, tau = model.generalized_force(0.5, 0.5, 0.0, 0.5, 0.0, 0.1)
    assert tau < 0
    # A large error saturates at the force limit on each wheel.
    fx, _, _ = model.generalized_force(5.0, 5.0, 0.0, 0.0, 0.0, 0.0)
    assert fx == pytest.approx(2 * CFG.max_wheel_force)


def test_battery_rate_per_metre_and_step_check():
    model = dm.DriveModel(CFG)
    assert model.battery_rate(0.5, 0.7, 1.0) == pytest.approx(-CFG.battery_drain_per_m * 0.6)
    assert model.battery_rate(-0.3, 0.3, 1.0) == pytest.approx(-CFG.battery_drain_per_m * 0.3)
    assert model.battery_rate(0.5, 0.5, 0.0) == 0.0
    dm.check_step(CFG, 0.01)
    with pytest.raises(ValueError, match="sim.simulator.max_step_size = 0.02"):
        dm.check_step(CFG, 0.02)


# ---- closed runs on the Drake plant ------------------------------------------

class Rig:
    """MultibodyPlant (continuous, PlanarJoint) + WheelchairDrive + a constant command."""

    def __init__(self, config: DriveConfig, v: float, omega: float, seed: int = 0):
        sim_cfg = SimConfig()
        builder = DiagramBuilder()
        self.plant, self.scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        self.handles = AddBeobot(self.plant, self.scene_graph, config)
        self.plant.Finalize()
        self.drive = WheelchairDrive.AddToBuilder(
            builder, plant=self.plant, handles=self.handles, config=config, seed=seed,
            max_step=sim_cfg.simulator.max_step_size)
        source = builder.AddSystem(
            ConstantValueSource(AbstractValue.Make(MotorCommand(0.0, v, omega))))
        builder.Connect(source.get_output_port(), self.drive.GetInputPort("motor_command"))
        self.simulator = Simulator(builder.Build())
        ApplySimulatorConfig(sim_cfg.simulator, self.simulator)
        self.root = self.simulator.get_mutable_context()
        self.plant_context = self.plant.GetMyContextFromRoot(self.root)
        self.drive_context = self.drive.GetMyContextFromRoot(self.root)

    def run(self, times: np.ndarray) -> dict[str, np.ndarray]:
        """Advance through ``times``; sample plant state and drive state at each."""
        rows = {k: [] for k in ("x", "drive", "angles", "battery", "top")}
        for t in times:
            self.simulator.AdvanceTo(float(t))
            rows["x"].append(self.plant.GetPositionsAndVelocities(self.plant_context))
            rows["drive"].append(self.drive_context.get_continuous_state_vector().CopyToVector())
            for key, port in (("angles", "wheel_angles"), ("battery", "battery"),
                              ("top", "top_speed")):
                rows[key].append(self.drive.GetOutputPort(port).Eval(self.drive_context))
        return {k: np.array(v) for k, v in rows.items()}


def _body_velocity(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    yaw, vx, vy = x[:, 2], x[:, 3], x[:, 4]
    return np.cos(yaw) * vx + np.sin(yaw) * vy, -np.sin(yaw) * vx + np.cos(yaw) * vy


def test_robot_model_frames_and_inertia():
    rig = Rig(CFG, 0.0, 0.0)
    plant, h, ctx = rig.plant, rig.handles, rig.plant_context
    set_start_pose(plant, ctx, 3.0, -2.0, math.pi / 2)
    assert plant.GetPositions(ctx) == pytest.approx([3.0, -2.0, math.pi / 2])
    cam = h.camera_frame.CalcPoseInWorld(ctx).translation()
    lrf = h.lrf_frame.CalcPoseInWorld(ctx).translation()
    assert cam == pytest.approx([3.0, -2.0 + 0.20, 1.17])
    assert lrf == pytest.approx([3.0, -2.0 + 0.30, 0.60])
    assert h.body.default_mass() == pytest.approx(150.0)
    inertia = h.body.default_rotational_inertia().CopyToFullMatrix3()
    assert inertia[2, 2] == pytest.approx(12.0)
    # The footprint belongs to SceneGraph, not the plant: no contact dynamics.
    assert plant.num_collision_geometries() == 0
    inspector = rig.scene_graph.model_inspector()
    assert inspector.GetName(h.footprint) == "beobot2::footprint"
    assert inspector.GetShape(h.footprint).size() == pytest.approx([0.6, 0.6, 1.1])
    assert inspector.GetProximityProperties(h.footprint) is not None
    # It stays clear of the ground.
    assert inspector.GetPoseInFrame(h.footprint).translation()[2] - 0.55 == pytest.approx(0.05)
    heavy = Rig(dataclasses.replace(CFG, mass=200.0, yaw_inertia=20.0), 0.0, 0.0)
    assert heavy.handles.body.default_mass() == pytest.approx(200.0)
    heavy_inertia = heavy.handles.body.default_rotational_inertia().CopyToFullMatrix3()
    assert heavy_inertia[2, 2] == pytest.approx(20.0)


def test_step_response_matches_first_order_lag():
    cfg = dataclasses.replace(CFG, max_wheel_accel=100.0)
    target, tau, tau_w = 0.5, cfg.motor_time_constant, dm.WHEEL_SPEED_TRACKING_TIME
    times = np.linspace(0.02, 2.0, 100)
    out = Rig(cfg, target, 0.0).run(times)
    lagged = out["drive"][:, 0]
    assert lagged == pytest.approx(target * (1 - np.exp(-times / tau)), abs=1e-3 * target)
    # The body follows the lag through the 20 ms wheel speed loop (two poles in series).
    two_pole = target * (1 - (tau * np.exp(-times / tau) - tau_w * np.exp(-times / tau_w))
                         / (tau - tau_w))
    v_fwd, _ = _body_velocity(out["x"])
    assert np.max(np.abs(v_fwd - two_pole)) < 0.01 * target
    assert v_fwd[-1] == pytest.approx(target, abs=2e-3)


def test_accel_limit_ramps_the_start():
    times = np.array([0.1, 0.2, 0.3])
    out = Rig(CFG, 0.8, 0.0).run(times)
    # (0.8 - t) / 0.25 > 1 m/s^2 until t = 0.55 s: a straight ramp at max_wheel_accel.
    assert out["drive"][:, 0] == pytest.approx(times * CFG.max_wheel_accel, rel=1e-3)


def test_top_speed_holds_and_drops_with_battery():
    full = Rig(CFG, 2.0, 0.0).run(np.array([5.0]))
    assert _body_velocity(full["x"])[0][0] == pytest.approx(0.89, rel=5e-3)
    empty = Rig(dataclasses.replace(CFG, battery_initial=0.0), 2.0, 0.0).run(np.array([5.0]))
    assert _body_velocity(empty["x"])[0][0] == pytest.approx(0.89 * 0.7, rel=5e-3)
    # A fast-draining battery: the held speed follows the falling top speed.
    draining = dataclasses.replace(CFG, battery_drain_per_m=0.02)
    out = Rig(draining, 2.0, 0.0).run(np.linspace(3.0, 30.0, 10))
    v_fwd, _ = _body_velocity(out["x"])
    assert np.all(np.diff(v_fwd) < 0)
    assert v_fwd == pytest.approx(out["top"][:, 0], rel=5e-3)
    assert v_fwd[-1] < 0.8


def test_turn_has_no_lateral_slip_and_radius_v_over_omega():
    v, omega = 0.6, 0.5
    out = Rig(CFG, v, omega).run(np.linspace(3.0, 15.0, 121))
    _, v_lat = _body_velocity(out["x"])
    assert np.max(np.abs(v_lat)) < 0.01
    # Least-squares circle through the path: x^2 + y^2 + D x + E y + F = 0.
    px, py = out["x"][:, 0], out["x"][:, 1]
    a = np.column_stack([px, py, np.ones_like(px)])
    d, e, f = np.linalg.lstsq(a, -(px**2 + py**2), rcond=None)[0]
    radius = math.sqrt(d * d / 4 + e * e / 4 - f)
    assert radius == pytest.approx(v / omega, rel=0.02)


def test_wheel_angles_match_distance_over_radius():
    out = Rig(CFG, 0.5, 0.0).run(np.array([6.0]))
    distance = math.hypot(out["x"][0, 0], out["x"][0, 1])
    assert out["angles"][0] == pytest.approx([distance / CFG.wheel_radius] * 2, rel=1e-4)
    drained = CFG.battery_initial - CFG.battery_drain_per_m * distance
    assert out["battery"][0, 0] == pytest.approx(drained, rel=1e-6)


def test_slip_noise_is_seeded_and_deterministic():
    slippy = dataclasses.replace(CFG, wheel_slip_std=0.05)
    times = np.array([4.0])
    a = Rig(slippy, 0.5, 0.0, seed=3).run(times)["angles"][0]
    b = Rig(slippy, 0.5, 0.0, seed=3).run(times)["angles"][0]
    c = Rig(slippy, 0.5, 0.0, seed=4).run(times)["angles"][0]
    clean = Rig(CFG, 0.5, 0.0).run(times)["angles"][0]
    assert np.array_equal(a, b)
    assert not np.allclose(a, c, rtol=1e-6)
    assert not np.allclose(a, clean, rtol=1e-6)
    assert a == pytest.approx(clean, rel=0.05)


def test_add_to_builder_maps_force_onto_a_larger_plant():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    # Another free body first, so the robot's velocities do not start at index 0.
    cart = plant.AddRigidBody("cart", plant.AddModelInstance("other"),
                              SpatialInertia.SolidBoxWithMass(10.0, 1.0, 1.0, 1.0))
    plant.AddJoint(PrismaticJoint("rail", plant.world_frame(), cart.body_frame(), [1, 0, 0]))
    handles = AddBeobot(plant, scene_graph, CFG)
    plant.Finalize()
    assert plant.num_velocities() == 4 and handles.planar_joint.velocity_start() != 0
    drive = WheelchairDrive.AddToBuilder(builder, plant=plant, handles=handles, config=CFG)
    source = builder.AddSystem(ConstantValueSource(AbstractValue.Make(MotorCommand(0, 0.4, 0))))
    builder.Connect(source.get_output_port(), drive.GetInputPort("motor_command"))
    simulator = Simulator(builder.Build())
    ApplySimulatorConfig(SimulatorConfig(integration_scheme="runge_kutta3", max_step_size=0.01),
                         simulator)
    simulator.AdvanceTo(4.0)
    context = plant.GetMyContextFromRoot(simulator.get_context())
    robot = plant.GetVelocities(context, handles.model_instance)
    assert robot == pytest.approx([0.4, 0.0, 0.0], abs=2e-3)
    assert plant.GetVelocities(context, plant.GetModelInstanceByName("other")) == pytest.approx(
        [0.0], abs=1e-12)
