"""Message <-> core conversions of the helix graph: small pure functions, no node state.

Frames and units follow REP 103: positions in metres in the world frame, orientation as a
world-from-body quaternion ``[x, y, z, w]`` whose body +X axis is the approach vector, helix
rates in Hz in the order helix 1, 2, 3, time in seconds.

Every ``*_from_msg`` function raises ``ValueError`` with a one-line reason for data the core
must not see (non-finite numbers, zero-norm quaternions or approach vectors, wrong array
lengths); the nodes turn that reason into a FAULT state and a throttled log line.

The second half maps the cores' parameter specs to ROS parameters (``parameter_descriptor``,
``parameter_default``, ``parameter_value``), so the nodes declare and check every parameter
from one list.

Importing this module needs the ROS message packages (``geometry_msgs``, ``std_msgs``,
``builtin_interfaces``, ``helix_msgs``, ``rcl_interfaces``) and ``rclpy.serialization``, but
not a running ROS graph.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseStamped
from helix_msgs.msg import ControllerState
from helix_msgs.msg import Goal as GoalMsg
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

from helix_control.cdr import PoseFields, TrailingDoubles, read_pose_stamped
from helix_control.mission import Goal, MissionOutput, Stage
from helix_control.rotations import quat_to_matrix

#: Label of the single dimension of the ``flagella_rates`` array: values are helix 1, 2, 3 [Hz].
RATES_LABEL = "helix"
RATES_SIZE = 3
_NS_PER_S = 1_000_000_000


def _finite(name: str, values) -> np.ndarray:
    array = np.array(values, dtype=float)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} is not finite: {array.tolist()}")
    return array


def checked_pose(position, orientation) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``(position_m, orientation_xyzw)`` as float tuples, the quaternion normalised.

    Plain floats and ``math`` (no arrays): this runs on every pose of the controller.
    Raises ``ValueError`` for non-finite numbers or a quaternion of (near) zero norm.
    """
    position = tuple(float(v) for v in position)
    orientation = tuple(float(v) for v in orientation)
    if not all(map(math.isfinite, position)):
        raise ValueError(f"position is not finite: {list(position)}")
    if not all(map(math.isfinite, orientation)):
        raise ValueError(f"orientation is not finite: {list(orientation)}")
    norm = math.sqrt(sum(v * v for v in orientation))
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
        raise ValueError(f"cannot deserialize a PoseStamped of {len(data)} bytes: "
                         f"{error}") from None
    p, q = msg.pose.position, msg.pose.orientation
    return PoseFields(msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id,
                      (p.x, p.y, p.z), (q.x, q.y, q.z, q.w))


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


def goal_from_msg(msg: GoalMsg) -> Goal:
    """The core :class:`~helix_control.mission.Goal` of a ``helix_msgs/Goal``.

    Raises ``ValueError`` (reason in the message) for a non-finite position, a non-finite or
    zero approach vector, or negative / non-finite tolerances. The frame is not checked here
    (the controller compares ``msg.header.frame_id`` with its ``world_frame``).
    """
    p, a = msg.position, msg.approach
    position = _finite("goal position", (p.x, p.y, p.z))
    approach = _finite("goal approach", (a.x, a.y, a.z))
    if float(np.linalg.norm(approach)) < 1e-12:
        raise ValueError("goal approach vector is zero")
    for name in ("position_tolerance_m", "angle_tolerance_rad"):
        value = getattr(msg, name)
        if not math.isfinite(value) or value < 0.0:
            raise ValueError(f"goal {name} must be finite and >= 0, got {value!r}")
    return Goal(position, approach, float(msg.position_tolerance_m),
                float(msg.angle_tolerance_rad))


def goal_from_pose_msg(msg) -> Goal:
    """A goal from a ``geometry_msgs/PoseStamped`` (as RViz's "2D/3D goal pose" publishes):
    the position is the goal position, the orientation's body +X axis the approach vector;
    default tolerances. Raises ``ValueError`` like :func:`pose_from_msg`."""
    position, orientation = pose_from_msg(msg)
    approach = quat_to_matrix(orientation)[:, 0]
    return Goal(position, approach)


def goal_to_msg(goal: Goal, frame_id: str, stamp=None) -> GoalMsg:
    """A ``helix_msgs/Goal`` of a core goal; ``stamp`` is a ``Time`` or seconds (default 0)."""
    msg = GoalMsg()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp if isinstance(stamp, Time) else s_to_stamp(stamp)
    px, py, pz = (float(v) for v in goal.position_m)
    ax, ay, az = (float(v) for v in goal.approach)
    msg.position.x, msg.position.y, msg.position.z = px, py, pz
    msg.approach.x, msg.approach.y, msg.approach.z = ax, ay, az
    msg.position_tolerance_m = float(goal.position_tolerance_m)
    msg.angle_tolerance_rad = float(goal.angle_tolerance_rad)
    return msg


def rates_to_msg(rates_hz) -> Float64MultiArray:
    """``flagella_rates``: helix 1, 2, 3 [Hz], one dimension labelled ``"helix"`` (size 3,
    stride 3)."""
    values = [float(v) for v in rates_hz]
    if len(values) != RATES_SIZE:
        raise ValueError(f"rates must have {RATES_SIZE} values, got {len(values)}")
    layout = MultiArrayLayout(
        dim=[MultiArrayDimension(label=RATES_LABEL, size=RATES_SIZE, stride=RATES_SIZE)],
        data_offset=0)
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
        raise ValueError(f"rates must have {RATES_SIZE} values (helix 1, 2, 3 [Hz]), "
                         f"got {len(data)}")
    return _finite("rates", data)


def state_to_msg(output: MissionOutput, stamp, frame_id: str) -> ControllerState:
    """A ``helix_msgs/ControllerState`` of one mission step; ``stamp`` is a ``Time`` or
    seconds. Non-finite numbers are published as they are (NaN stays NaN)."""
    msg = ControllerState()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp if isinstance(stamp, Time) else s_to_stamp(stamp)
    stage = Stage(output.stage)
    msg.stage = int(stage)
    msg.stage_name = stage.name
    msg.law = str(output.law)
    msg.mission_mode = str(output.mode)
    msg.heading_error_rad = float(output.heading_error_rad)
    msg.distance_m = float(output.distance_m)
    msg.errors = [float(v) for v in output.errors]
    msg.kp = float(output.kp)
    msg.ki = float(output.ki)
    msg.rates_hz = [float(v) for v in output.rates_hz]
    msg.fault_reason = str(output.fault_reason)
    return msg


# -- ROS parameters <-> core values ----------------------------------------------------------
#
# The cores describe their parameters with spec tuples (``helix_sim.params.PARAMETERS``,
# ``helix_control.mission.MISSION_PARAMETERS``) whose entries have ``name``, ``type_name``,
# ``unit``, ``default`` and ``description``; the nodes' own parameters use
# :class:`NodeParameter`, which has the same fields. ``type_name`` is ``float``, ``int``,
# ``bool``, ``str`` or ``float[N]`` (a DOUBLE_ARRAY of N values).


@dataclass(frozen=True)
class NodeParameter:
    """A parameter of a node itself (not of a core); same fields as the cores' specs."""

    name: str
    type_name: str
    unit: str
    default: object
    description: str


def parameter_descriptor(spec) -> ParameterDescriptor:
    """The ``ParameterDescriptor`` of a spec: description with the unit, dynamic typing (so
    ``-p real_time_factor:=5`` is accepted as 5.0; the node's set-callback checks types)."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    choices = getattr(spec, "choices", ())
    extra = f" (one of: {', '.join(choices)})" if choices else ""
    return ParameterDescriptor(name=spec.name, description=f"{spec.description}{unit}{extra}",
                               dynamic_typing=True)


def parameter_default(spec):
    """The default of a spec as a ROS parameter value (tuples become lists)."""
    if isinstance(spec.default, tuple):
        return [float(v) for v in spec.default]
    return spec.default


def parameter_value(spec, value):
    """The core value of ROS parameter ``value`` for ``spec``; raises ``ValueError`` with a
    reason for the wrong type, a wrong array length or non-finite numbers.

    Integers are accepted for ``float`` (and integer arrays for ``float[N]``); booleans never
    count as numbers.
    """
    type_name = spec.type_name
    if type_name == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{spec.name} must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"{spec.name} must be finite, got {value!r}")
        return value
    if type_name == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{spec.name} must be an integer, got {value!r}")
        return int(value)
    if type_name == "bool":
        if not isinstance(value, bool):
            raise ValueError(f"{spec.name} must be true or false, got {value!r}")
        return value
    if type_name == "str":
        if not isinstance(value, str):
            raise ValueError(f"{spec.name} must be a string, got {value!r}")
        return value
    if type_name.startswith("float[") and type_name.endswith("]"):
        size = int(type_name[6:-1])
        if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") \
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
            raise ValueError(f"{spec.name} must be an array of {size} numbers, got {value!r}")
        values = tuple(float(v) for v in value)
        if len(values) != size:
            raise ValueError(f"{spec.name} must have {size} values, got {len(values)}")
        if not all(map(math.isfinite, values)):
            raise ValueError(f"{spec.name} must be finite, got {list(values)}")
        return values
    raise ValueError(f"{spec.name}: unknown parameter type {type_name!r}")  # pragma: no cover
