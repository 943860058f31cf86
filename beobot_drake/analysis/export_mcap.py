"""A run as a ROS 2 bag in MCAP (rosbag2's storage format), written without ROS.

``ros2 bag play``, rviz2 and Foxglove open it. Topics (REP-105 frames
``map`` → ``odom`` → ``base_link``):

====================  ==========================================  =========================
topic                 type                                        from
====================  ==========================================  =========================
/scan                 sensor_msgs/LaserScan (frame ``laser``)     station LRF, 20 Hz
/imu                  sensor_msgs/Imu (``base_link``)             station IMU, 50 Hz
/camera/image/        sensor_msgs/CompressedImage (JPEG,          station camera, every
compressed            ``camera_optical``)                         ``CAMERA_EVERY``-th frame
/odom                 nav_msgs/Odometry (``odom`` → base_link)    fused odometry (§3.1), 15 Hz
/ground_truth/odom    nav_msgs/Odometry (``map`` →                the simulator's truth
                      ``base_link_truth``)
/cmd_vel              geometry_msgs/Twist                         the motor command, 20 Hz
/localization/pose    geometry_msgs/PoseWithCovarianceStamped     MCL location (§3.1), valid
                      (``map``)                                   estimates only
/road/estimate        geometry_msgs/PoseStamped (``odom``)        road heading (§3.2.1, Eq. 7),
                                                                  valid estimates only
/tf                   tf2_msgs/TFMessage                          odom → base_link (each
                                                                  odometry), map → odom (each
                                                                  location), map →
                                                                  base_link_truth
/tf_static            tf2_msgs/TFMessage (transient local)        base_link → laser, camera
====================  ==========================================  =========================

Why these types for the estimates: MCL's location is a pose on the map with
an uncertainty, which is what ``PoseWithCovarianceStamped`` carries and what
ROS localizers publish (amcl's ``amcl_pose``); the topological location
(segment k, fraction l) becomes the route centre at its arc length, facing
along the route, and the particle spread the x/y standard deviation. The
road estimate is a direction to drive along at a lateral offset (Eq. 7), so
it is a ``PoseStamped``: the point of the road the robot is locked to (the
robot's odometry position moved ``lateral`` to its right) facing along
``road_direction``, in ``odom`` (its axes are the world's, as the compass
heading is absolute).

map → odom: the brain's belief of the robot's pose on the map is MCL's
position with the fused odometry's absolute heading, so map → odom is the
translation from the odometry position to the location. Message stamps are
acquisition stamps; a bag record's time is when the recorder saw the
message (``systems/stream_recorder.py``), in sim seconds from 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer

from beobot_drake.analysis import ros_messages as ros
from beobot_drake.analysis.export_tum import location_poses
from beobot_drake.world.topological_map import Route

BAG_VERSION = 8  # rosbag2 metadata version of ROS 2 Jazzy
CAMERA_EVERY = 3  # 30 Hz camera -> 10 Hz compressed stream

TOPICS = {
    "/scan": "sensor_msgs/msg/LaserScan",
    "/imu": "sensor_msgs/msg/Imu",
    "/camera/image/compressed": "sensor_msgs/msg/CompressedImage",
    "/odom": "nav_msgs/msg/Odometry",
    "/ground_truth/odom": "nav_msgs/msg/Odometry",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/localization/pose": "geometry_msgs/msg/PoseWithCovarianceStamped",
    "/road/estimate": "geometry_msgs/msg/PoseStamped",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
}
# A late subscriber (rviz2 during ros2 bag play) still gets the mounts.
_ZERO = QosTime(0, 0)
LATCHED = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
              _ZERO, _ZERO, QosLiveliness.AUTOMATIC, _ZERO, False)


@dataclass(frozen=True)
class StaticFrame:
    """A sensor mount: ``child`` at ``xyz`` with rotation ``quat`` (x, y, z, w) in ``parent``."""

    parent: str
    child: str
    xyz: tuple[float, float, float]
    quat: tuple[float, float, float, float]


def camera_optical_frame() -> StaticFrame:
    """REP-103 ``camera`` (x forward) → ``camera_optical`` (z forward, y down)."""
    # Roll -90 deg then yaw -90 deg, as a quaternion (x, y, z, w).
    return StaticFrame("camera", "camera_optical", (0.0, 0.0, 0.0), (-0.5, 0.5, -0.5, 0.5))


Stream = Sequence[tuple[float, object]]


def bag_messages(streams: Mapping[str, Stream], truth: np.ndarray, route: Route, *,
                 static_frames: Sequence[StaticFrame] = (), scan_time: float = 0.05,
                 ) -> list[tuple[float, str, object]]:
    """(record time, topic, ROS message) of a run, in time order.

    ``streams`` maps the recorded port names (``laser_scan``, ``imu``,
    ``camera_image`` as ``JpegFrame``, ``odometry``, ``location``,
    ``road_estimate``, ``motor_command``) to (record time, message) lists;
    a missing name gives no messages. ``truth`` rows are the ground-truth
    log's (t, x, y, yaw, v, omega).
    """
    out: list[tuple[float, str, object]] = []
    get = lambda name: streams.get(name, ())  # noqa: E731
    out += [(t, "/scan", ros.laser_scan(m, "laser", scan_time)) for t, m in get("laser_scan")]
    out += [(t, "/imu", ros.imu(m, "base_link")) for t, m in get("imu")]
    out += [(t, "/camera/image/compressed", ros.compressed_image(m, "camera_optical"))
            for t, m in get("camera_image")]
    out += [(t, "/cmd_vel", ros.twist(m)) for t, m in get("motor_command")]
    odo = list(get("odometry"))
    for t, m in odo:
        out.append((t, "/odom", ros.odometry(m.stamp, "odom", "base_link", m.x, m.y, m.heading,
                                             m.v, m.omega)))
        out.append((t, "/tf", ros.tf_message([ros.planar_transform(
            m.stamp, "odom", "base_link", m.x, m.y, m.heading)])))
    for row in np.asarray(truth, float).reshape(-1, 6):
        t, x, y, yaw, v, omega = (float(c) for c in row)
        out.append((t, "/ground_truth/odom",
                     ros.odometry(t, "map", "base_link_truth", x, y, yaw, v, omega)))
        out.append((t, "/tf", ros.tf_message([ros.planar_transform(
            t, "map", "base_link_truth", x, y, yaw)])))
    out += _location_messages(get("location"), odo, route)
    out += _road_messages(get("road_estimate"), odo)
    if static_frames:
        t0 = min((t for t, _, _ in out), default=0.0)
        out.append((t0, "/tf_static", ros.tf_message([
            ros.transform(t0, f.parent, f.child, f.xyz, f.quat) for f in static_frames])))
    out.sort(key=lambda r: r[0])  # stable: a topic's messages keep their order
    return out


def _latest(odo: Stream, times: np.ndarray, t: float):
    """The newest odometry message recorded at or before ``t``, or None."""
    i = int(np.searchsorted(times, t, side="right")) - 1
    return odo[i][1] if i >= 0 else None


def _location_messages(locations: Stream, odo: Stream, route: Route) -> list:
    valid = [(t, m) for t, m in locations if m.valid and math.isfinite(m.s)]
    if not valid:
        return []
    xy, yaw = location_poses(route, np.array([m.s for _, m in valid]))
    odo_t = np.array([t for t, _ in odo], float)
    out = []
    for (t, m), (x, y), heading in zip(valid, xy, yaw, strict=True):
        out.append((t, "/localization/pose",
                    ros.pose_with_covariance(m.stamp, "map", x, y, heading, m.spread ** 2)))
        o = _latest(odo, odo_t, t)
        if o is not None:
            out.append((t, "/tf", ros.tf_message([ros.planar_transform(
                m.stamp, "map", "odom", x - o.x, y - o.y, 0.0)])))
    return out


def _road_messages(roads: Stream, odo: Stream) -> list:
    odo_t = np.array([t for t, _ in odo], float)
    out = []
    for t, m in roads:
        o = _latest(odo, odo_t, t)
        if not m.valid or o is None:
            continue
        # The robot is ``lateral`` left of the locked road point.
        rx = o.x + m.lateral * math.sin(m.road_direction)
        ry = o.y - m.lateral * math.cos(m.road_direction)
        out.append((t, "/road/estimate", ros.pose_stamped(m.stamp, "odom", rx, ry,
                                                          m.road_direction)))
    return out


def write_mcap(path: str | Path, messages: Sequence[tuple[float, str, object]]) -> dict[str, int]:
    """Write ``bag_messages`` output as a rosbag2 MCAP bag directory ``path`` (must not
    exist); returns the message count per topic (every topic of ``TOPICS`` is declared)."""
    counts = dict.fromkeys(TOPICS, 0)
    with Writer(Path(path), version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {topic: writer.add_connection(
            topic, msgtype, typestore=ros.TYPESTORE,
            offered_qos_profiles=[LATCHED] if topic == "/tf_static" else [])
            for topic, msgtype in TOPICS.items()}
        for t, topic, msg in messages:
            writer.write(conns[topic], int(round(t * 1e9)), ros.serialize(msg))
            counts[topic] += 1
    return counts
