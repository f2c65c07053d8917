"""The camera stand-in node in-process: an outage set too late is refused with the reason."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from helix_ros.messages import s_to_stamp  # noqa: E402
from support.parameters import assert_refused  # noqa: E402


def test_an_outage_that_would_begin_before_a_published_frame_is_refused(ros_context):
    from helix_sim.camera_standin_node import CameraStandinNode

    node = CameraStandinNode(
        context=ros_context,
        parameter_overrides=[Parameter("frame_drop_probability", value=0.0)],
    )
    try:
        # True poses stamped one second back: each frame is due at once (20-50 ms latency).
        now_s = node.get_clock().now().nanoseconds * 1e-9
        for k in range(30):
            msg = PoseStamped()
            msg.header.frame_id = "world"
            msg.header.stamp = s_to_stamp(now_s - 1.0 + k * 0.01)
            msg.pose.orientation.w = 1.0
            node.truth_callback(msg)
            node.release_callback()
        assert node.model.counts.released >= 5
        node.set_parameters([Parameter("outage_start_s", value=now_s - 0.9)])
        assert_refused(
            node, "outage_duration_s", 1.5, "would begin at or before the newest frame already"
        )
        assert node.model.params.outage_duration_s == 0.0
        # A start after the newest published frame is taken.
        node.set_parameters([Parameter("outage_start_s", value=now_s)])
        [result] = node.set_parameters([Parameter("outage_duration_s", value=1.5)])
        assert result.successful, result.reason
        assert node.model.params.in_outage(now_s + 1.0)
    finally:
        node.destroy_node()


def test_its_parameters_are_the_sensor_namespace_with_a_camera_s_defaults(ros_context):
    """The stand-in takes the simulator's / experiment's sensor names and ranges (issue 13's
    one namespace), with the camera's defaults, and checks a change as a whole."""
    from helix_sim.camera_model import CameraParams
    from helix_sim.camera_standin_node import CameraStandinNode
    from helix_sim.params import SENSOR_PARAMETERS

    node = CameraStandinNode(context=ros_context)
    try:
        rclpy_own = {"use_sim_time", "start_type_description_service"}
        declared = set(node._parameters) - rclpy_own
        assert declared == {spec.name for spec in SENSOR_PARAMETERS} | {"seed"}
        for spec in SENSOR_PARAMETERS:
            assert node.get_parameter(spec.name).value == getattr(CameraParams(), spec.name)
            [descriptor] = node.describe_parameters([spec.name])
            [span] = descriptor.floating_point_range
            assert (span.from_value, span.to_value) == (spec.low, spec.high)
        assert node.model.params.pose_rate_hz == 30.0
        assert_refused(node, "pose_rate_hz", 0.0, "pose_rate_hz")
        assert_refused(node, "latency_jitter_s", 0.05, "must not exceed latency_s")
        [result] = node.set_parameters([rclpy.parameter.Parameter("pose_rate_hz", value=60.0)])
        assert result.successful, result.reason
        assert node.model.params.pose_rate_hz == 60.0
        assert node.model.params.period_s == 1.0 / 60.0
    finally:
        node.destroy_node()
