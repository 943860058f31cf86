"""Golf-cart sized service vehicles on the campus roads (DESIGN.md "World", §4.2).

A cart keeps to the right edge of its direction of travel (pure pursuit of a
point ``vehicle_lookahead_m`` ahead on its lane), drives at its cruise speed,
stops for anything in its lane ahead of its front bumper, and backs off from
a robot that waits in front of it. The parameters are ``CrowdConfig``'s; the
rows are the vehicle rows of the crowd state (``crowd_state.V_*``). Pure numpy.
"""

from __future__ import annotations

import numpy as np

from beobot_drake.world.crowd_state import (
    V_ACTIVE,
    V_CRUISE,
    V_DIR,
    V_SEG,
    V_SPEED,
    V_X,
    V_Y,
    V_YAW,
    VEHICLE_HALF_LENGTH_M,
    VEHICLE_HALF_WIDTH_M,
)
from beobot_drake.world.road_net import RoadNet
from beobot_drake.world.world_config import CrowdConfig


def vehicle_lateral(roads: RoadNet, seg: np.ndarray, direction: np.ndarray,
                    config: CrowdConfig) -> np.ndarray:
    """Lateral offset of a cart keeping to the right edge of its direction of travel."""
    off = 0.5 * roads.width[seg] - VEHICLE_HALF_WIDTH_M - config.vehicle_edge_gap_m
    return -direction * np.maximum(off, 0.0)


def drive_vehicles(rows: np.ndarray, others: np.ndarray, robot: np.ndarray, robot_speed: float,
                   dt: float, roads: RoadNet, config: CrowdConfig,
                   rng: np.random.Generator) -> None:
    """Move the active carts ``rows`` (K, len(VEHICLE_FIELDS)) on by ``dt``, in place.

    ``others`` (M, 2) are what a cart stops for: the robot first (at ``robot``,
    forward speed ``robot_speed``), then people and carts. A cart that leaves
    the spawn radius (plus ``vehicle_exit_hysteresis_m``) turns inactive.
    """
    brake_half_width = VEHICLE_HALF_WIDTH_M + config.vehicle_brake_margin_m
    seg, direction = rows[:, V_SEG].astype(int), rows[:, V_DIR]
    pos = rows[:, [V_X, V_Y]]
    t, n, s_along, _ = roads.frame(seg, pos)
    # Pure pursuit of a point ahead on the cart's lane.
    goal = (roads.a[seg] + t * (s_along + direction * config.vehicle_lookahead_m)[:, None]
            + n * vehicle_lateral(roads, seg, direction, config)[:, None] - pos)
    turn = np.arctan2(goal[:, 1], goal[:, 0]) - rows[:, V_YAW]
    turn = (turn + np.pi) % (2.0 * np.pi) - np.pi
    max_turn = config.vehicle_yaw_rate * dt
    yaw = rows[:, V_YAW] + np.minimum(np.maximum(turn, -max_turn), max_turn)
    h = np.column_stack([np.cos(yaw), np.sin(yaw)])
    rel = others[None, :, :] - pos[:, None, :]
    fwd = rel[..., 0] * h[:, None, 0] + rel[..., 1] * h[:, None, 1]
    lat = rel[..., 1] * h[:, None, 0] - rel[..., 0] * h[:, None, 1]
    in_lane = (fwd > 0.1) & (np.abs(lat) < brake_half_width)
    blocked = np.any(in_lane & (fwd < VEHICLE_HALF_LENGTH_M + config.vehicle_brake_dist_m),
                     axis=1)
    # A cart facing a waiting robot backs off until it is well clear:
    # stopping alone would deadlock with a robot that waits for the cart.
    # It backs straight out, over a wider zone than it brakes for, so that
    # turning while reversing cannot swing it back into the robot's path.
    yields = ((abs(robot_speed) < config.stopped_robot_speed) & (fwd[:, 0] > 0.1)
              & (np.abs(lat[:, 0]) < brake_half_width + config.vehicle_yield_extra_m)
              & (fwd[:, 0] < VEHICLE_HALF_LENGTH_M + config.vehicle_brake_dist_m
                 + config.vehicle_yield_extra_m))
    yaw = np.where(yields, rows[:, V_YAW], yaw)
    h = np.column_stack([np.cos(yaw), np.sin(yaw)])
    want = np.where(yields, -config.vehicle_yield_speed,
                    np.where(blocked, 0.0, rows[:, V_CRUISE]))
    dv = config.vehicle_accel * dt
    speed = rows[:, V_SPEED] + np.minimum(np.maximum(want - rows[:, V_SPEED], -dv), dv)
    pos = pos + speed[:, None] * h * dt
    along = np.einsum("ij,ij->i", pos - roads.a[seg], t)
    seg, direction = roads.advance(seg, direction, along, rng)
    far = np.hypot(*(pos - robot).T) > config.spawn_radius_m + config.vehicle_exit_hysteresis_m
    rows[:, V_ACTIVE] = (~far).astype(float)
    rows[:, V_X], rows[:, V_Y], rows[:, V_YAW], rows[:, V_SPEED] = (pos[:, 0], pos[:, 1],
                                                                      yaw, speed)
    rows[:, V_SEG], rows[:, V_DIR] = seg, direction
