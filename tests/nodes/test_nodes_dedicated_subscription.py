"""``DedicatedSubscription``: served by its own thread, never by an executor; survives a
raising callback; ends on ``stop()`` and on context shutdown. And the controller uses it on
wall time (poses answered with nobody spinning the node), not on sim time."""

from __future__ import annotations

import threading
import time

import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy")
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import Float64MultiArray, Int32  # noqa: E402

from helix_ros.dedicated_subscription import DedicatedSubscription  # noqa: E402
from helix_ros.messages import pose_to_msg, rates_from_msg, s_to_stamp  # noqa: E402
from helix_ros.qos import POSE_QOS, RATES_QOS  # noqa: E402
from support.probe import Probe, spinning  # noqa: E402
from support.ros import spin_until  # noqa: E402
from support.waiting import wait_until  # noqa: E402

QOS = 10


class Recorder:
    def __init__(self, fail_on=()):
        self.values, self.threads, self.fail_on = [], set(), set(fail_on)

    def __call__(self, msg):
        self.threads.add(threading.current_thread().name)
        if msg.data in self.fail_on:
            raise RuntimeError(f"callback refuses {msg.data}")
        self.values.append(msg.data)


def _publish_until(executor, publisher, value, recorder, timeout_s=10.0) -> bool:
    """Publish ``value`` until it shows up (the first ones may precede discovery)."""
    deadline = time.monotonic() + timeout_s
    while value not in recorder.values and time.monotonic() < deadline:
        publisher.publish(Int32(data=value))
        spin_until(executor, lambda: value in recorder.values, 0.1)
    return value in recorder.values


def test_served_by_its_thread_not_by_the_executor(ros_context):
    node = Node("served", context=ros_context)
    recorder = Recorder()
    dedicated = DedicatedSubscription(node, Int32, "numbers", recorder, QOS)
    probe = Probe(ros_context, namespace="/")
    publisher = probe.publisher(Int32, "numbers", QOS)
    with spinning(ros_context, probe, node) as executor:  # the executor spins the node too
        assert _publish_until(executor, publisher, 1, recorder)
        for value in range(2, 20):
            publisher.publish(Int32(data=value))
        assert spin_until(executor, lambda: 19 in recorder.values, 10.0)
        assert recorder.threads == {"served:numbers"}
        assert dedicated.subscription.topic_name == "/numbers"
        dedicated.stop()


def test_a_raising_callback_does_not_end_the_thread(ros_context):
    node = Node("served", context=ros_context)
    recorder = Recorder(fail_on={2})
    dedicated = DedicatedSubscription(node, Int32, "numbers", recorder, QOS)
    probe = Probe(ros_context, namespace="/")
    publisher = probe.publisher(Int32, "numbers", QOS)
    with spinning(ros_context, probe) as executor:
        assert _publish_until(executor, publisher, 1, recorder)
        publisher.publish(Int32(data=2))
        publisher.publish(Int32(data=3))
        assert spin_until(executor, lambda: 3 in recorder.values, 10.0)
        assert 2 not in recorder.values
        dedicated.stop()
    node.destroy_node()


def test_stop_and_shutdown_end_the_thread(ros_context):
    node = Node("served", context=ros_context)
    stopped = DedicatedSubscription(node, Int32, "a", Recorder(), QOS)
    on_shutdown = DedicatedSubscription(node, Int32, "b", Recorder(), QOS)
    stopped.stop()
    assert not stopped._thread.is_alive()
    assert on_shutdown._thread.is_alive()
    rclpy.try_shutdown(context=ros_context)
    assert wait_until(lambda: not on_shutdown._thread.is_alive(), 5.0, step_s=0.005)


def _pose(t_s: float):
    from geometry_msgs.msg import PoseStamped

    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.header.stamp = s_to_stamp(t_s)
    msg.pose = pose_to_msg((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    return msg


def test_wall_time_controller_answers_poses_without_being_spun(ros_context):
    from geometry_msgs.msg import PoseStamped

    from helix_control.controller_node import ControllerNode

    controller = ControllerNode(context=ros_context)  # never added to an executor
    probe = Probe(ros_context)
    rates = probe.listen(Float64MultiArray, "flagella_rates", RATES_QOS)
    pose_pub = probe.publisher(PoseStamped, "pose", POSE_QOS)
    try:
        with spinning(ros_context, probe) as executor:
            assert spin_until(executor, lambda: pose_pub.get_subscription_count() > 0, 10.0)
            t0 = time.time()
            for k in range(5):
                pose_pub.publish(_pose(t0 + 0.01 * k))
            assert spin_until(executor, lambda: len(rates) >= 5, 10.0)
            assert all(rates_from_msg(msg).tolist() == [0.0, 0.0, 0.0] for msg in rates)
            thread = controller._pose_thread._thread
    finally:
        controller.destroy_node()
    assert not thread.is_alive()


def test_sim_time_controller_keeps_the_pose_on_the_executor(ros_context):
    from helix_control.controller_node import ControllerNode

    controller = ControllerNode(
        context=ros_context, parameter_overrides=[Parameter("use_sim_time", value=True)]
    )
    try:
        assert controller._pose_thread is None
        assert "/helix/pose" in {sub.topic_name for sub in controller.subscriptions}
    finally:
        controller.destroy_node()
