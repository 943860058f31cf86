"""Where the robot turned at each intersection of its route (§4.1, Fig. 23).

Fig. 23 plots the turn locations relative to the intersection centre, in
the frame of the approach, coloured by left, right or straight. For each
route node the robot drove through (``Route.intersections``):

- ``along_m``, ``lateral_m``: where the robot was when its heading had
  turned half of the node's turn angle, relative to the node, in the frame
  of the incoming road (along it, past the centre positive; lateral, left
  positive). For a straight node (``|turn| < STRAIGHT_RAD``): where it
  crossed the line through the node across the road;
- ``heading_error_deg``: the robot's yaw minus the outgoing road heading
  ``HEADING_CHECK_M`` after the node.

From the ground-truth log alone (rows [t, x, y, yaw, ...]).
"""

from __future__ import annotations

import math

import numpy as np

from beobot_drake.world.topological_map import Route, wrap_angle

STRAIGHT_RAD = math.radians(20.0)
NEAR_NODE_M = 15.0
HEADING_CHECK_M = 5.0


def _frame(xy: np.ndarray, node: np.ndarray, heading: float) -> tuple[np.ndarray, np.ndarray]:
    d = xy - node
    c, s = math.cos(heading), math.sin(heading)
    return c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]


def turn_records(gt_log: np.ndarray, route: Route) -> list[dict]:
    """One record per route node the run passed (see the module docstring)."""
    if len(gt_log) < 2:
        return []
    xy, yaw = gt_log[:, 1:3], gt_log[:, 3]
    s = np.asarray(route.project(xy)[0], float)
    out = []
    for node in route.intersections:
        if not (s[0] < node.s - 1.0 and s[-1] > node.s + HEADING_CHECK_M):
            continue
        centre = np.array([node.x, node.y])
        near = np.flatnonzero(np.hypot(*(xy - centre).T) < NEAR_NODE_M)
        if near.size == 0:
            continue
        along, lateral = _frame(xy[near], centre, node.in_heading)
        if abs(node.turn_angle) >= STRAIGHT_RAD:
            done = wrap_angle(yaw[near] - node.in_heading) / node.turn_angle
            hit = np.flatnonzero(done >= 0.5)
        else:
            hit = np.flatnonzero(along >= 0.0)
        past = np.flatnonzero(s >= node.s + HEADING_CHECK_M)
        rec = {"node": node.node, "turn_angle_deg": round(math.degrees(node.turn_angle), 2),
               "along_m": None, "lateral_m": None,
               "heading_error_deg": round(math.degrees(float(
                   wrap_angle(yaw[past[0]] - node.out_heading))), 2)}
        if hit.size:
            rec["along_m"] = round(float(along[hit[0]]), 3)
            rec["lateral_m"] = round(float(lateral[hit[0]]), 3)
            rec["time_s"] = round(float(gt_log[near[hit[0]], 0]), 3)
        out.append(rec)
    return out
