"""helix_control.conversions: round trips and the reasons bad messages are refused."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytestmark = pytest.mark.ros
pytest.importorskip("rclpy")
from support.ros import ros_available_reason  # noqa: E402

if ros_available_reason():
    pytest.skip(ros_available_reason(), allow_module_level=True)

from geometry_msgs.msg import PoseStamped  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from helix_control import conversions as cv  # noqa: E402
from helix_control.mission import Goal, Mission, Stage  # noqa: E402
from helix_ros import messages as msgs  # noqa: E402


def test_pose_round_trip_normalises_the_quaternion():
    position, q = msgs.pose_from_msg(msgs.pose_to_msg([1e-3, -2e-3, 3e-3], [0, 0, 2.0, 0]))
    assert_allclose(position, [1e-3, -2e-3, 3e-3])
    assert_allclose(q, [0, 0, 1, 0])
    stamped = PoseStamped()
    stamped.pose = msgs.pose_to_msg([0, 0, 0], [0, 0, 0, 1])
    assert_allclose(msgs.pose_from_msg(stamped)[1], [0, 0, 0, 1])


@pytest.mark.parametrize(
    "position, q, match",
    [
        ([math.nan, 0, 0], [0, 0, 0, 1], "position is not finite"),
        ([0, 0, 0], [0, math.inf, 0, 1], "orientation is not finite"),
        ([0, 0, 0], [0, 0, 0, 0], "zero norm"),
    ],
)
def test_bad_poses_raise_with_a_reason(position, q, match):
    with pytest.raises(ValueError, match=match):
        msgs.pose_from_msg(msgs.pose_to_msg(position, q))


@pytest.mark.parametrize("t_s", [0.0, 1.5, 1e-9, 12345.999999999, 1.9999999999])
def test_stamp_round_trip(t_s):
    stamp = msgs.s_to_stamp(t_s)
    assert 0 <= stamp.nanosec < 1_000_000_000
    assert msgs.stamp_to_s(stamp) == pytest.approx(t_s, abs=1e-9)


@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf])
def test_bad_times_are_refused(bad):
    with pytest.raises(ValueError, match="time must be finite"):
        msgs.s_to_stamp(bad)


def test_goal_round_trip_and_goal_pose():
    goal = Goal([-0.01, -0.015, 0.02], [4, 7, -4], 1e-6, 1e-3)
    msg = cv.goal_to_msg(goal, "world", 2.5)
    assert msg.header.frame_id == "world" and msgs.stamp_to_s(msg.header.stamp) == 2.5
    back = cv.goal_from_msg(msg)
    assert_allclose(back.position_m, goal.position_m)
    assert_allclose(back.approach, np.array([4, 7, -4]) / 9)
    assert (back.position_tolerance_m, back.angle_tolerance_rad) == (1e-6, 1e-3)
    pose = PoseStamped()
    half = math.pi / 4  # yaw 90 degrees
    pose.pose = msgs.pose_to_msg([0, 0, 0.01], [0, 0, math.sin(half), math.cos(half)])
    assert_allclose(cv.goal_from_pose_msg(pose).approach, [0, 1, 0], atol=1e-12)


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("position.x", math.nan, "goal position is not finite"),
        ("approach.z", math.inf, "goal approach is not finite"),
        ("approach", None, "approach vector is zero"),
        ("position_tolerance_m", -1.0, "position_tolerance_m must be finite"),
        ("angle_tolerance_rad", math.nan, "angle_tolerance_rad must be finite"),
    ],
)
def test_bad_goals_raise_with_a_reason(field, value, match):
    msg = cv.goal_to_msg(Goal([0, 0, 0], [1, 0, 0]), "world")
    if field == "approach":
        msg.approach.x = 0.0
    elif "." in field:
        setattr(getattr(msg, field.split(".")[0]), field.split(".")[1], value)
    else:
        setattr(msg, field, value)
    with pytest.raises(ValueError, match=match):
        cv.goal_from_msg(msg)


def test_rates_layout_and_checks():
    msg = msgs.rates_to_msg([1.0, -2.0, 3.0])
    [dim] = msg.layout.dim
    assert (dim.label, dim.size, dim.stride) == ("helix", 3, 3)
    assert_allclose(msgs.rates_from_msg(msg), [1, -2, 3])
    assert_allclose(msgs.rates_from_msg(Float64MultiArray(data=[1.0, 2.0, 3.0])), [1, 2, 3])
    for data, match in (([1.0, 2.0], "3 values"), ([1.0, math.nan, 3.0], "not finite")):
        with pytest.raises(ValueError, match=match):
            msgs.rates_from_msg(Float64MultiArray(data=data))


def test_state_message_carries_the_output():
    out = Mission().fault("stale pose")
    msg = cv.state_to_msg(out, 3.25, "world")
    assert msg.stage == Stage.FAULT and msg.stage_name == "FAULT"
    assert msg.fault_reason == "stale pose" and msgs.stamp_to_s(msg.header.stamp) == 3.25
    assert list(msg.rates_hz) == [0.0, 0.0, 0.0]
