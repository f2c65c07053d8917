"""The rerun_bridge node in-process: published messages -> the .rrd, read back with Rerun's reader.

Each step publishes /clock, a pose (and a true pose), the rates and the controller state, and
spins until the bridge has logged all of them, so nothing is dropped and nothing is timed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from rrd_contents import read_recording

from support.ros import spin_until

pytestmark = pytest.mark.ros

STAGES = ["ALIGN"] * 8 + ["SWIM"] * 8 + ["ORIENT"] * 8 + ["HOLD"] * 6
STAGE_VALUES = {"IDLE": 0, "ALIGN": 1, "SWIM": 2, "ORIENT": 3, "HOLD": 4, "FAULT": 5}
T0_NS = 3_000_000_011  # not a round number of seconds: stamps must survive exactly


def _pose_msg(stamp_ns, position, quat):
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PoseStamped

    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.header.stamp = Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in position)
    (
        msg.pose.orientation.x,
        msg.pose.orientation.y,
        msg.pose.orientation.z,
        msg.pose.orientation.w,
    ) = (float(v) for v in quat)
    return msg


def _make_graph(ros_context, parameters):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from helix_rerun.rerun_bridge_node import RerunBridge

    overrides = [Parameter(name, value=value) for name, value in parameters.items()]
    bridge = RerunBridge(context=ros_context, namespace="/helix", parameter_overrides=overrides)
    publisher = Node("bridge_test_publisher", context=ros_context, namespace="/helix")
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(bridge)
    executor.add_node(publisher)
    return bridge, publisher, executor


@pytest.mark.parametrize("localizer_qos", ["reliable", "sensor_data"])
def test_bridge_records_published_messages_at_their_stamps(ros_context, tmp_path, localizer_qos):
    """Every message at its stamp; the measured pose also from a camera driver's best-effort
    ``SensorDataQoS`` publisher (the bridge subscribes ``pose`` best effort, REP 2003)."""
    from builtin_interfaces.msg import Time
    from rclpy.qos import qos_profile_sensor_data
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64MultiArray

    from helix_msgs.msg import ControllerState, Goal
    from helix_ros.messages import rates_to_msg
    from helix_ros.qos import CLOCK_QOS, GOAL_QOS, POSE_QOS, RATES_QOS, STATE_QOS

    path = tmp_path / "bridge.rrd"
    bridge, node, executor = _make_graph(
        ros_context,
        {
            "sink": "save",
            "recording_path": str(path),
            "use_sim_time": True,
            "trail_min_step_m": 0.0,
        },
    )
    try:
        clock_pub = node.create_publisher(Clock, "/clock", CLOCK_QOS)
        pose_qos = POSE_QOS if localizer_qos == "reliable" else qos_profile_sensor_data
        pose_pub = node.create_publisher(
            type(_pose_msg(0, [0] * 3, [0, 0, 0, 1])), "pose", pose_qos
        )
        truth_pub = node.create_publisher(
            type(_pose_msg(0, [0] * 3, [0, 0, 0, 1])), "pose_truth", POSE_QOS
        )
        rates_pub = node.create_publisher(Float64MultiArray, "flagella_rates", RATES_QOS)
        state_pub = node.create_publisher(ControllerState, "controller_state", STATE_QOS)
        goal_pub = node.create_publisher(Goal, "goal", GOAL_QOS)
        pubs = (pose_pub, truth_pub, rates_pub, state_pub, goal_pub)
        assert spin_until(
            executor,
            lambda: (
                all(p.get_subscription_count() >= 1 for p in pubs)
                and clock_pub.get_subscription_count() >= 1
            ),
            20.0,
        )

        goal = Goal()
        goal.header.frame_id = "world"
        goal.header.stamp = Time(sec=T0_NS // 10**9, nanosec=T0_NS % 10**9)
        goal.position.x, goal.position.y, goal.position.z = -0.010, -0.015, 0.020
        goal.approach.x, goal.approach.y, goal.approach.z = 4.0, 7.0, -4.0
        goal_pub.publish(goal)
        assert spin_until(executor, lambda: bridge.logged["goal"] == 1, 10.0)

        stamps, positions, quats, rates, truths = [], [], [], [], []
        for k, stage in enumerate(STAGES):
            stamp = T0_NS + 10_000_000 * k + 7 * k
            clock_pub.publish(Clock(clock=Time(sec=stamp // 10**9, nanosec=stamp % 10**9)))
            assert spin_until(
                executor, lambda stamp=stamp: bridge.get_clock().now().nanoseconds == stamp, 10.0
            )
            angle = 0.05 * k
            position = np.array([-3e-4 * k, -4.5e-4 * k, 6e-4 * k])
            quat = np.array([0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2)])
            truth = position + [1e-6, -2e-6, 3e-6]
            rate = [10.0 + k, -5.0 - 0.5 * k, -5.0 - 0.25 * k]
            pose_pub.publish(_pose_msg(stamp, position, quat))
            truth_pub.publish(_pose_msg(stamp, truth, quat))
            rates_pub.publish(rates_to_msg(rate))
            state = ControllerState()
            state.header.stamp = Time(sec=stamp // 10**9, nanosec=stamp % 10**9)
            state.stage, state.stage_name, state.law = STAGE_VALUES[stage], stage, "p"
            state.heading_error_rad, state.distance_m = 0.5 / (1 + k), 0.027 - 8e-4 * k
            state.kp, state.ki = 24.0 - k * 0.1, 0.01 * k
            state_pub.publish(state)
            done = k + 1
            assert spin_until(
                executor,
                lambda done=done: all(
                    bridge.logged[t] == done
                    for t in ("pose", "pose_truth", "flagella_rates", "controller_state")
                ),
                10.0,
            )
            stamps.append(stamp)
            positions.append(position)
            quats.append(quat)
            rates.append(rate)
            truths.append(truth)

        # bad messages are skipped, the node keeps running
        pose_pub.publish(_pose_msg(stamps[-1] + 1, [math.nan, 0, 0], [0, 0, 0, 1]))
        bad_rates = Float64MultiArray(data=[1.0, 2.0])
        rates_pub.publish(bad_rates)
        bad_state = ControllerState()
        bad_state.stage, bad_state.heading_error_rad = 2, math.nan
        state_pub.publish(bad_state)
        assert spin_until(executor, lambda: bridge.skipped_messages == 3, 10.0)
        bridge.close()
    finally:
        executor.shutdown()
        bridge.destroy_node()
        node.destroy_node()

    rec = read_recording(path)
    assert rec.has_footer, "the recording must be complete (footer written on close)"
    assert rec.blueprints == 2  # the default, and the one framing the first goal
    assert rec.timeline_type == "duration[ns]"  # use_sim_time -> duration timeline

    times, translations = rec.series("world/robot", "Transform3D:translation")
    assert times == stamps  # the message stamps, to the nanosecond
    assert_allclose(np.array(translations).reshape(-1, 3), positions, rtol=1e-6, atol=1e-9)
    _, logged_quats = rec.series("world/robot", "Transform3D:quaternion")
    assert_allclose(np.array(logged_quats).reshape(-1, 4), quats, atol=1e-7)

    times, truth_translations = rec.series("world/truth", "Transform3D:translation")
    assert times == stamps
    assert_allclose(np.array(truth_translations).reshape(-1, 3), truths, rtol=1e-6, atol=1e-9)

    assert rec.static["plots/rates"]["SeriesLines:names"] == [
        "helix 1 [Hz]",
        "helix 2 [Hz]",
        "helix 3 [Hz]",
    ]
    times, logged_rates = rec.series("plots/rates", "Scalars:scalars")
    assert times == stamps  # node clock = the /clock just published
    assert_allclose(logged_rates, rates)

    times, heading = rec.series("plots/heading_error_deg", "Scalars:scalars")
    assert times == stamps
    assert_allclose(np.ravel(heading), [math.degrees(0.5 / (1 + k)) for k in range(len(STAGES))])
    _, distance = rec.series("plots/distance_mm", "Scalars:scalars")
    assert_allclose(np.ravel(distance), [1e3 * (0.027 - 8e-4 * k) for k in range(len(STAGES))])
    _, kp = rec.series("plots/kp", "Scalars:scalars")
    assert_allclose(np.ravel(kp), [24.0 - 0.1 * k for k in range(len(STAGES))])

    log = [(t, c["TextLog:text"][0]) for t, c in rec.rows["log/stage"]]
    assert [text.split()[0] for _, text in log] == ["ALIGN", "SWIM", "ORIENT", "HOLD"]
    assert [t for t, _ in log] == [stamps[0], stamps[8], stamps[16], stamps[24]]

    _, goal_points = rec.series("world/goal", "Points3D:positions")
    assert_allclose(goal_points[-1][0], [-0.010, -0.015, 0.020], rtol=1e-6)
    times, goal_arrow = rec.series("world/goal/approach", "Arrows3D:vectors")
    assert times == [T0_NS]
    direction = np.array(goal_arrow[-1][0]) / np.linalg.norm(goal_arrow[-1][0])
    assert_allclose(direction, np.array([4.0, 7.0, -4.0]) / 9.0, atol=1e-6)

    notes = [c["TextLog:text"][0] for _, c in rec.rows["log/bridge"]]
    assert len(notes) == 3 and all(n.startswith("skipped bad") for n in notes)
