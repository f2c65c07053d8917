"""Goal and controller-state messages <-> the controller core: small pure functions.

Frames and units follow REP 103 (see :mod:`helix_ros.messages` for poses, rates and stamps).
Every ``*_from_msg`` function raises ``ValueError`` with a one-line reason for data the core
must not see; the controller turns that reason into a FAULT state and a throttled log line.
"""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time

from helix_control.mission import Goal, MissionOutput, Stage
from helix_core.rotations import quat_to_matrix
from helix_msgs.msg import ControllerState
from helix_msgs.msg import Goal as GoalMsg
from helix_ros.messages import finite_norm, finite_values, pose_from_msg, s_to_stamp


def goal_from_msg(msg) -> Goal:
    """The core :class:`~helix_control.mission.Goal` of a ``helix_msgs/Goal`` (or of a
    ``helix_msgs/action/ReachPose`` goal: the same fields).

    Raises ``ValueError`` (reason in the message) for a non-finite position, a non-finite or
    zero approach vector, a position or approach whose norm is not finite (1e300 overflows),
    or negative / non-finite tolerances. The frame is not checked here (the controller
    compares ``msg.header.frame_id`` with its ``world_frame``).
    """
    p, a = msg.position, msg.approach
    position = finite_values("goal position", (p.x, p.y, p.z))
    approach = finite_values("goal approach", (a.x, a.y, a.z))
    finite_norm("goal position", position)
    if finite_norm("goal approach", approach) < 1e-12:
        raise ValueError("goal approach vector is zero")
    for name in ("position_tolerance_m", "angle_tolerance_rad"):
        value = getattr(msg, name)
        if not math.isfinite(value) or value < 0.0:
            raise ValueError(f"goal {name} must be finite and >= 0, got {value!r}")
    return Goal(position, approach, float(msg.position_tolerance_m), float(msg.angle_tolerance_rad))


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
    msg.estimated_latency_s = float(output.latency_s)
    msg.pose_rate_hz = float(output.pose_rate_hz)
    msg.innovation_position_m = float(output.innovation_m)
    msg.innovation_angle_rad = float(output.innovation_rad)
    return msg
