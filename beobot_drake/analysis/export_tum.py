"""TUM trajectory files of a run: the truth and the MCL location on the plane.

The TUM RGB-D benchmark format, one pose per line,
``timestamp x y z qx qy qz qw`` (seconds, metres, unit quaternion), which
``evo`` and most SLAM tools read. The robot drives on the plane: z = 0 and
the quaternion is a yaw about +z (REP-103).

MCL locates the robot topologically (§3.1: segment k, fraction l, i.e. an
arc length ``s`` along the route), so its pose on the plane is the route's
centre at ``s`` (``Route.point_at``) facing along the route there. Only
valid estimates are written; evo associates the two files by timestamp.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from beobot_drake.world.topological_map import Route

TUM_HEADER = "# timestamp x y z qx qy qz qw\n"


def yaw_quaternion(yaw: np.ndarray | float) -> np.ndarray:
    """(qx, qy, qz, qw) of a rotation by ``yaw`` about +z; (..., 4)."""
    half = 0.5 * np.asarray(yaw, float)
    zero = np.zeros_like(half)
    return np.stack([zero, zero, np.sin(half), np.cos(half)], axis=-1)


def location_poses(route: Route, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(xy (N, 2), yaw (N,)) of topological locations at arc lengths ``s`` on ``route``."""
    xy, heading = route.point_at(np.asarray(s, float).reshape(-1))
    return np.asarray(xy, float).reshape(-1, 2), np.asarray(heading, float).reshape(-1)


def format_tum(t: np.ndarray, xy: np.ndarray, yaw: np.ndarray) -> str:
    """TUM text (header comment, then one line per pose) of planar poses."""
    t = np.asarray(t, float).reshape(-1)
    xy = np.asarray(xy, float).reshape(-1, 2)
    yaw = np.asarray(yaw, float).reshape(-1)
    if not len(t) == len(xy) == len(yaw):
        raise ValueError(f"format_tum: {len(t)} times, {len(xy)} positions, {len(yaw)} yaws")
    q = yaw_quaternion(yaw)
    lines = [f"{ti:.6f} {x:.6f} {y:.6f} 0.000000 {qx:.9f} {qy:.9f} {qz:.9f} {qw:.9f}\n"
             for ti, (x, y), (qx, qy, qz, qw) in zip(t, xy, q, strict=True)]
    return TUM_HEADER + "".join(lines)


def truth_tum(gt_log: np.ndarray) -> str:
    """TUM text of the ground-truth log (rows t, x, y, yaw, ...)."""
    gt_log = np.asarray(gt_log, float).reshape(-1, 6)
    return format_tum(gt_log[:, 0], gt_log[:, 1:3], gt_log[:, 3])


def estimate_tum(route: Route, t: np.ndarray, s: np.ndarray, valid: np.ndarray) -> str:
    """TUM text of the valid MCL locations (arc length ``s`` at sample times ``t``)."""
    t = np.asarray(t, float)
    keep = np.asarray(valid, bool) & np.isfinite(np.asarray(s, float))
    xy, yaw = location_poses(route, np.asarray(s, float)[keep])
    return format_tum(t[keep], xy, yaw)


def write_tum_pair(out: Path, gt_log: np.ndarray, route: Route,
                   brain_rows: list[tuple] | None) -> list[Path]:
    """``trajectory_truth.tum`` and, when the brain localized, ``trajectory_estimate.tum``.

    ``brain_rows`` are ``BrainLog.rows`` (t, s or NaN, valid, ...); returns
    the files written.
    """
    out = Path(out)
    written = [out / "trajectory_truth.tum"]
    written[0].write_text(truth_tum(gt_log))
    if brain_rows:
        t = np.array([r[0] for r in brain_rows], float)
        s = np.array([r[1] for r in brain_rows], float)
        valid = np.array([bool(r[2]) for r in brain_rows])
        path = out / "trajectory_estimate.tum"
        path.write_text(estimate_tum(route, t, s, valid))
        written.append(path)
    return written
