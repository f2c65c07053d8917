"""Message <-> core conversions for poses, helix rates and stamps: small pure functions.

Frames and units follow REP 103: positions in metres in the world frame, orientation as a
world-from-body quaternion ``[x, y, z, w]`` whose body +X axis is the approach vector, helix
rates in Hz in the order helix 1, 2, 3, time in seconds.

Every ``*_from_msg`` function raises ``ValueError`` with a one-line reason for data a core must
not see (non-finite numbers, zero-norm quaternions, wrong array lengths); the nodes turn that
reason into a FAULT state and a throttled log line. Needs the ROS message packages and
``rclpy.serialization``, not a running graph.
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseStamped
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

from helix_ros.cdr import PoseFields, TrailingDoubles, read_pose_stamped

#: Label of the single dimension of the ``flagella_rates`` array: values are helix 1, 2, 3 [Hz].
RATES_LABEL = "helix"
RATES_SIZE = 3
_NS_PER_S = 1_000_000_000


def finite_values(name: str, values) -> np.ndarray:
    array = np.array(values, dtype=float)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} is not finite: {array.tolist()}")
    return array


def finite_norm(name: str, values) -> float:
    """The Euclidean norm of finite ``values``, computed plainly (as the cores normalise).

    Raises ``ValueError`` when it is not finite: components such as 1e300 are finite, but
    their norm overflows to inf, and normalising by it would give a zero vector.
    """
    norm = math.sqrt(sum(float(v) * float(v) for v in values))
    if not math.isfinite(norm):
        raise ValueError(f"{name} norm is not finite (it overflows): {[float(v) for v in values]}")
    return norm


def checked_pose(position, orientation) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``(position_m, orientation_xyzw)`` as float tuples, the quaternion normalised.

    Plain floats and ``math`` (no arrays): this runs on every pose of the controller.
    Raises ``ValueError`` for non-finite numbers, a position or quaternion whose norm is not
    finite (overflows), or a quaternion of (near) zero norm.
    """
    position = tuple(float(v) for v in position)
    orientation = tuple(float(v) for v in orientation)
    if not all(map(math.isfinite, position)):
        raise ValueError(f"position is not finite: {list(position)}")
    if not all(map(math.isfinite, orientation)):
        raise ValueError(f"orientation is not finite: {list(orientation)}")
    finite_norm("position", position)
    norm = finite_norm("orientation quaternion", orientation)
    if norm < 1e-9:
        raise ValueError("orientation quaternion has zero norm")
    return position, tuple(v / norm for v in orientation)


def pose_from_msg(pose) -> tuple[np.ndarray, np.ndarray]:
    """``(position_m, orientation_xyzw)`` of a ``geometry_msgs/Pose`` (or ``PoseStamped``).

    The quaternion is normalised. Raises ``ValueError`` like :func:`checked_pose`.
    """
    if hasattr(pose, "pose"):
        pose = pose.pose
    p, q = pose.position, pose.orientation
    position, orientation = checked_pose((p.x, p.y, p.z), (q.x, q.y, q.z, q.w))
    return np.array(position), np.array(orientation)


def pose_fields_from_bytes(data: bytes) -> PoseFields:
    """The fields of a serialized ``geometry_msgs/PoseStamped`` (a raw subscription's data).

    :func:`helix_control.cdr.read_pose_stamped` reads plain CDR directly; any other
    encoding goes through rclpy's deserializer. Raises ``ValueError`` if neither can read it.
    """
    try:
        return read_pose_stamped(data)
    except ValueError:
        pass
    try:
        msg = deserialize_message(data, PoseStamped)
    except Exception as error:  # rclpy raises its own error types for undecodable data
        raise ValueError(
            f"cannot deserialize a PoseStamped of {len(data)} bytes: {error}"
        ) from None
    p, q = msg.pose.position, msg.pose.orientation
    return PoseFields(
        msg.header.stamp.sec,
        msg.header.stamp.nanosec,
        msg.header.frame_id,
        (p.x, p.y, p.z),
        (q.x, q.y, q.z, q.w),
    )


def pose_to_msg(position_m, orientation_xyzw) -> Pose:
    """A ``geometry_msgs/Pose`` from a position [m] and a quaternion ``[x, y, z, w]``."""
    msg = Pose()
    x, y, z = (float(v) for v in position_m)
    qx, qy, qz, qw = (float(v) for v in orientation_xyzw)
    msg.position.x, msg.position.y, msg.position.z = x, y, z
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = qx, qy, qz, qw
    return msg


def stamp_to_s(stamp) -> float:
    """Seconds of a ``builtin_interfaces/Time``."""
    return stamp.sec + stamp.nanosec * 1e-9


def s_to_stamp(t_s: float) -> Time:
    """A ``builtin_interfaces/Time`` of ``t_s`` seconds (rounded to the nanosecond).

    Raises ``ValueError`` for a non-finite or negative time.
    """
    t_s = float(t_s)
    if not math.isfinite(t_s) or t_s < 0.0:
        raise ValueError(f"time must be finite and >= 0, got {t_s!r}")
    total_ns = int(round(t_s * _NS_PER_S))
    return Time(sec=total_ns // _NS_PER_S, nanosec=total_ns % _NS_PER_S)


def rates_to_msg(rates_hz) -> Float64MultiArray:
    """``flagella_rates``: helix 1, 2, 3 [Hz], one dimension labelled ``"helix"`` (size 3,
    stride 3)."""
    values = [float(v) for v in rates_hz]
    if len(values) != RATES_SIZE:
        raise ValueError(f"rates must have {RATES_SIZE} values, got {len(values)}")
    layout = MultiArrayLayout(
        dim=[MultiArrayDimension(label=RATES_LABEL, size=RATES_SIZE, stride=RATES_SIZE)],
        data_offset=0,
    )
    return Float64MultiArray(layout=layout, data=values)


def rates_serializer() -> TrailingDoubles | None:
    """Serialized ``flagella_rates`` messages without building message objects:
    ``serializer.pack(rates_hz)`` gives the bytes of ``rates_to_msg(rates_hz)``. ``None``
    if this middleware's serialization is not plain CDR (then publish ``rates_to_msg``)."""
    sentinel = (1.25, -2.5, 3.75)
    try:
        return TrailingDoubles(serialize_message(rates_to_msg(sentinel)), sentinel)
    except ValueError:
        return None


def rates_from_msg(msg: Float64MultiArray) -> np.ndarray:
    """The helix rates [Hz] of a ``flagella_rates`` message, shape (3,).

    The layout may be empty (``ros2 topic pub ... "{data: [1, 2, 3]}"``); ``data_offset``
    must be 0. Raises ``ValueError`` for a wrong length or non-finite values.
    """
    if msg.layout.data_offset != 0:
        raise ValueError(f"rates layout data_offset must be 0, got {msg.layout.data_offset}")
    data = msg.data
    if len(data) != RATES_SIZE:
        raise ValueError(
            f"rates must have {RATES_SIZE} values (helix 1, 2, 3 [Hz]), got {len(data)}"
        )
    return finite_values("rates", data)
