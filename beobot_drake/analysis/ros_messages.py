"""Our station and brain messages as ROS 2 messages (``rosbags`` types, no ROS install).

One function per ROS type, from the frozen dataclasses of
``beobot_drake.messages`` (REP-103 frames and SI units on both sides, so
values copy across). Types come from the ROS 2 Jazzy type store, the LTS
distribution whose rosbag2 reads the bag versions ``rosbags`` writes.

Stamps: ``header.stamp`` is the message's acquisition ``stamp`` (DESIGN.md
"Station and brain ports"), in sim seconds from 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from rosbags.typesys import Stores, get_typestore

from beobot_drake.messages import Image, ImuReading, LaserScan, MotorCommand

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_T = TYPESTORE.types
# image_transport's format string for a JPEG of a bgr8 image.
JPEG_FORMAT = "bgr8; jpeg compressed bgr8"


@dataclass(frozen=True)
class JpegFrame:
    """A camera frame kept as JPEG bytes (an ``Image`` is 230 kB; this about 15 kB)."""

    stamp: float
    data: bytes = field(repr=False)


def encode_jpeg(image: Image, quality: int = 85) -> JpegFrame:
    """``image`` (RGB) as a JPEG of its BGR pixels, as OpenCV and image_transport expect."""
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(image.rgb, cv2.COLOR_RGB2BGR),
                           [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError(f"encode_jpeg: OpenCV could not encode the frame at t = {image.stamp}")
    return JpegFrame(image.stamp, buf.tobytes())


def ros_time(t: float):
    """builtin_interfaces/Time of ``t`` seconds (rounded to the nanosecond)."""
    ns = int(round(t * 1e9))
    return _T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(t: float, frame_id: str):
    return _T["std_msgs/msg/Header"](stamp=ros_time(t), frame_id=frame_id)


def _vector3(x: float = 0.0, y: float = 0.0, z: float = 0.0):
    return _T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))


def quaternion(qx: float, qy: float, qz: float, qw: float):
    return _T["geometry_msgs/msg/Quaternion"](x=float(qx), y=float(qy), z=float(qz),
                                              w=float(qw))


def yaw_quaternion(yaw: float):
    """Rotation by ``yaw`` about +z."""
    return quaternion(0.0, 0.0, np.sin(0.5 * yaw), np.cos(0.5 * yaw))


def _pose(x: float, y: float, yaw: float):
    point = _T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0)
    return _T["geometry_msgs/msg/Pose"](position=point, orientation=yaw_quaternion(yaw))


def laser_scan(scan: LaserScan, frame_id: str, scan_time: float):
    """sensor_msgs/LaserScan; ±inf and NaN ranges keep their REP-117 meaning."""
    ranges = np.asarray(scan.ranges, np.float32)
    return _T["sensor_msgs/msg/LaserScan"](
        header=header(scan.stamp, frame_id), angle_min=float(scan.angle_min),
        angle_max=float(scan.angle_min + scan.angle_increment * (len(ranges) - 1)),
        angle_increment=float(scan.angle_increment),
        time_increment=0.0,  # the simulated scan is taken at one instant
        scan_time=float(scan_time), range_min=float(scan.range_min),
        range_max=float(scan.range_max), ranges=ranges,
        intensities=np.zeros(0, np.float32))


def imu(reading: ImuReading, frame_id: str):
    """sensor_msgs/Imu: the compass heading as a yaw orientation, the gyro's yaw rate.

    Covariances are zero, which sensor_msgs/Imu defines as "unknown".
    """
    zeros = np.zeros(9)
    return _T["sensor_msgs/msg/Imu"](
        header=header(reading.stamp, frame_id), orientation=yaw_quaternion(reading.heading),
        orientation_covariance=zeros, angular_velocity=_vector3(z=reading.yaw_rate),
        angular_velocity_covariance=zeros, linear_acceleration=_vector3(*reading.accel),
        linear_acceleration_covariance=zeros)


def compressed_image(frame: JpegFrame, frame_id: str):
    return _T["sensor_msgs/msg/CompressedImage"](
        header=header(frame.stamp, frame_id), format=JPEG_FORMAT,
        data=np.frombuffer(frame.data, np.uint8))


def odometry(t: float, frame_id: str, child_frame_id: str, x: float, y: float, yaw: float,
             v: float, omega: float):
    """nav_msgs/Odometry: pose in ``frame_id``, twist in the robot's ``child_frame_id``."""
    twist = _T["geometry_msgs/msg/Twist"](linear=_vector3(x=v), angular=_vector3(z=omega))
    return _T["nav_msgs/msg/Odometry"](
        header=header(t, frame_id), child_frame_id=child_frame_id,
        pose=_T["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(x, y, yaw),
                                                        covariance=np.zeros(36)),
        twist=_T["geometry_msgs/msg/TwistWithCovariance"](twist=twist,
                                                          covariance=np.zeros(36)))


def twist(cmd: MotorCommand):
    """geometry_msgs/Twist of a (v, omega) motor command (it has no header)."""
    return _T["geometry_msgs/msg/Twist"](linear=_vector3(x=cmd.v), angular=_vector3(z=cmd.omega))


def transform(t: float, parent: str, child: str, xyz: tuple[float, float, float],
              quat: tuple[float, float, float, float]):
    """geometry_msgs/TransformStamped of ``child`` in ``parent``."""
    tf = _T["geometry_msgs/msg/Transform"](translation=_vector3(*xyz), rotation=quaternion(*quat))
    return _T["geometry_msgs/msg/TransformStamped"](header=header(t, parent),
                                                   child_frame_id=child, transform=tf)


def planar_transform(t: float, parent: str, child: str, x: float, y: float, yaw: float):
    return transform(t, parent, child, (x, y, 0.0),
                     (0.0, 0.0, float(np.sin(0.5 * yaw)), float(np.cos(0.5 * yaw))))


def tf_message(transforms: list):
    return _T["tf2_msgs/msg/TFMessage"](transforms=list(transforms))


def pose_with_covariance(t: float, frame_id: str, x: float, y: float, yaw: float,
                         xy_variance: float):
    """geometry_msgs/PoseWithCovarianceStamped with ``xy_variance`` on x and y.

    The other entries are 0: z, roll and pitch are fixed on the plane, and
    the yaw (the route direction) is not estimated.
    """
    cov = np.zeros(36)
    cov[0] = cov[7] = float(xy_variance)
    return _T["geometry_msgs/msg/PoseWithCovarianceStamped"](
        header=header(t, frame_id),
        pose=_T["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(x, y, yaw), covariance=cov))


def pose_stamped(t: float, frame_id: str, x: float, y: float, yaw: float):
    return _T["geometry_msgs/msg/PoseStamped"](header=header(t, frame_id), pose=_pose(x, y, yaw))


def serialize(msg) -> bytes:
    """CDR bytes of a message, as rosbag2 stores it."""
    return TYPESTORE.serialize_cdr(msg, msg.__msgtype__)
