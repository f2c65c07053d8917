"""helix_msgs: the generated classes have the documented fields, and travel intact over DDS."""

from __future__ import annotations

import pathlib
import subprocess
import sys

import pytest

from support.ros import spin_until

pytestmark = pytest.mark.ros

HERE = pathlib.Path(__file__).parent


@pytest.fixture(autouse=True)
def _needs_ros(ros_context):
    """Every test here needs the built interfaces (skip, or fail under `make test`)."""


def test_goal_fields():
    from helix_msgs.msg import Goal

    assert Goal.get_fields_and_field_types() == {
        "header": "std_msgs/Header",
        "position": "geometry_msgs/Point",
        "approach": "geometry_msgs/Vector3",
        "position_tolerance_m": "double",
        "angle_tolerance_rad": "double",
    }


def test_controller_state_fields_and_stage_constants():
    from helix_msgs.msg import ControllerState

    assert ControllerState.get_fields_and_field_types() == {
        "header": "std_msgs/Header",
        "stage": "uint8",
        "stage_name": "string",
        "law": "string",
        "mission_mode": "string",
        "heading_error_rad": "double",
        "distance_m": "double",
        "errors": "double[3]",
        "kp": "double",
        "ki": "double",
        "rates_hz": "double[3]",
        "fault_reason": "string",
        "goal_id": "string",
        "estimated_latency_s": "double",
        "pose_rate_hz": "double",
        "innovation_position_m": "double",
        "innovation_angle_rad": "double",
    }
    stages = [
        ControllerState.IDLE,
        ControllerState.ALIGN,
        ControllerState.SWIM,
        ControllerState.ORIENT,
        ControllerState.HOLD,
        ControllerState.FAULT,
    ]
    assert stages == [0, 1, 2, 3, 4, 5]


def test_reach_pose_action_fields():
    from helix_msgs.action import ReachPose

    assert ReachPose.Goal.get_fields_and_field_types() == {
        "header": "std_msgs/Header",
        "position": "geometry_msgs/Point",
        "approach": "geometry_msgs/Vector3",
        "position_tolerance_m": "double",
        "angle_tolerance_rad": "double",
    }
    assert ReachPose.Result.get_fields_and_field_types() == {
        "reason": "string",
        "final_stage": "uint8",
        "final_position_error_m": "double",
        "final_approach_error_rad": "double",
        "elapsed_s": "double",
        "effort_rev": "double",
    }
    assert ReachPose.Feedback.get_fields_and_field_types() == {
        "stage": "uint8",
        "stage_name": "string",
        "distance_m": "double",
        "heading_error_rad": "double",
        "latency_s": "double",
        "fault_reason": "string",
    }


def test_reset_pose_service_fields():
    from helix_msgs.srv import ResetPose

    assert ResetPose.Request.get_fields_and_field_types() == {
        "use_initial_pose": "boolean",
        "pose": "geometry_msgs/Pose",
    }
    assert ResetPose.Response.get_fields_and_field_types() == {
        "success": "boolean",
        "message": "string",
    }


def test_messages_cross_processes_intact(ros_context, ros_env):
    """A Goal and a ControllerState published by another OS process arrive field for field."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from helix_msgs.msg import ControllerState, Goal

    sys.path.insert(0, str(HERE))
    from publish_samples import LATCHED
    from sample_messages import sample_goal, sample_state

    received: dict[str, object] = {}
    node = rclpy.create_node("sample_listener", context=ros_context)
    node.create_subscription(Goal, "goal", lambda m: received.setdefault("goal", m), LATCHED)
    node.create_subscription(
        ControllerState, "controller_state", lambda m: received.setdefault("state", m), LATCHED
    )
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    ros_env["PYTHONPATH"] = f"{HERE}:{ros_env.get('PYTHONPATH', '')}"
    child = subprocess.Popen(
        [sys.executable, str(HERE / "publish_samples.py")],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        arrived = spin_until(executor, lambda: len(received) == 2, timeout_s=30.0)
    finally:
        child.terminate()
        output, _ = child.communicate(timeout=10)
        executor.shutdown()
        node.destroy_node()
    assert arrived, f"samples did not arrive over DDS; publisher said:\n{output}"
    # Generated messages compare every field (arrays included) in __eq__.
    assert received["goal"] == sample_goal()
    assert received["state"] == sample_state()
    assert received["state"].errors.tolist() == [0.1, -0.04, -0.06]
