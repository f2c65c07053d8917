"""A flood of good poses (paced at 10 kHz from another process) never gives the controller a
false 'stale pose' FAULT nor a bad-pose one; when the flood stops, the watchdog still faults.
The controller is the installed executable with the shipped parameters (wall clock)."""

from __future__ import annotations

import threading
import time

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.graph]

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402

from helix_control.mission import Stage  # noqa: E402
from helix_msgs.msg import ControllerState  # noqa: E402
from helix_ros.messages import pose_to_msg, s_to_stamp  # noqa: E402
from helix_ros.qos import POSE_QOS, STATE_QOS  # noqa: E402
from support.node_commands import node_command  # noqa: E402
from support.probe import Probe, spinning  # noqa: E402
from support.processes import running  # noqa: E402
from support.ros import spin_until  # noqa: E402

FLOOD_RATE_HZ = 10_000.0
FLOOD_S = 3.0


def _flood(publisher, stop: threading.Event, sent: list) -> None:
    """Good poses at up to FLOOD_RATE_HZ, stamped with the wall clock (the node clock)."""
    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.pose = pose_to_msg((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    period_s = 1.0 / FLOOD_RATE_HZ
    next_s = time.monotonic()
    while not stop.is_set():
        msg.header.stamp = s_to_stamp(time.time())
        publisher.publish(msg)
        sent[0] += 1
        next_s += period_s
        while time.monotonic() < next_s:
            pass


def test_pose_flood_gives_no_false_stale_fault(ros_context, ros_env):
    controller = node_command("helix_control", "controller")
    probe = Probe(ros_context)
    deep = QoSProfile(
        history=STATE_QOS.history,
        depth=100_000,
        reliability=STATE_QOS.reliability,
        durability=STATE_QOS.durability,
    )
    states = probe.listen(ControllerState, "controller_state", deep)
    poses = probe.publisher(PoseStamped, "pose", POSE_QOS)
    stop, sent = threading.Event(), [0]
    with running(controller, env=ros_env) as (child,), spinning(ros_context, probe) as executor:
        assert spin_until(executor, lambda: poses.get_subscription_count() > 0, 30.0)
        flooder = threading.Thread(target=_flood, args=(poses, stop, sent), daemon=True)
        flooder.start()
        try:
            # the controller answers the flood: IDLE states stamped by our poses
            assert spin_until(executor, lambda: any(s.stage == Stage.IDLE for s in states), 30.0)
            start = len(states)
            started_s = time.monotonic()
            spin_until(executor, lambda: False, FLOOD_S)
            during = states[start:]
            flood_rate_hz = sent[0] / (time.monotonic() - started_s)
        finally:
            stop.set()
            flooder.join()
        faults = [s.fault_reason for s in during if s.stage == Stage.FAULT]
        answered = sum(1 for s in during if s.stage == Stage.IDLE)
        print(f"flood {flood_rate_hz:.0f} poses/s sent, {answered} answered in {FLOOD_S:g} s")
        assert faults == [], faults[:5]
        assert answered > 100
        # the flood stops: now the stale-pose FAULT is real and comes within the timeout
        assert spin_until(
            executor,
            lambda: any(s.fault_reason.startswith("stale pose") for s in states[start:]),
            10.0,
        ), child.output()
