"""Child process of test_interfaces: publish the sample messages once a subscriber matches.

Both topics are latched (reliable, transient local), so the samples reach the other process
even if it matches late. Exits after ``--linger-s`` or when the parent is gone.
"""

from __future__ import annotations

import argparse
import time

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sample_messages import sample_goal, sample_state

from helix_msgs.msg import ControllerState, Goal

LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--linger-s", type=float, default=20.0)
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node("sample_publisher")
    node.create_publisher(Goal, "goal", LATCHED).publish(sample_goal())
    node.create_publisher(ControllerState, "controller_state", LATCHED).publish(sample_state())
    print("published", flush=True)
    deadline = time.monotonic() + args.linger_s
    while rclpy.ok() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
