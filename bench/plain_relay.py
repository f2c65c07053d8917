"""The baseline of ``bench/latency.py``: the plain rclpy way with no control work.

One node, ``rclpy.spin`` (the stock executor), message objects: each ``pose`` is answered with
zero ``flagella_rates`` and a ``controller_state`` carrying the pose's stamp, exactly the
messages the controller sends. What it costs is the floor of any Python node on this machine;
the controller's figures are read against it. Subscribes ``goal`` so the benchmark finds it
like the controller. Not a test.
"""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    from geometry_msgs.msg import PoseStamped
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray

    from helix_msgs.msg import ControllerState
    from helix_msgs.msg import Goal as GoalMsg
    from helix_ros.messages import rates_to_msg
    from helix_ros.node_main import run_node
    from helix_ros.qos import GOAL_QOS, POSE_SUBSCRIPTION_QOS, RATES_QOS, STATE_QOS

    def make_relay() -> Node:
        node = Node("plain_relay", namespace="helix")
        rates_pub = node.create_publisher(Float64MultiArray, "flagella_rates", RATES_QOS)
        state_pub = node.create_publisher(ControllerState, "controller_state", STATE_QOS)

        def answer(pose: PoseStamped) -> None:
            rates_pub.publish(rates_to_msg((0.0, 0.0, 0.0)))
            state = ControllerState()
            state.header = pose.header
            state_pub.publish(state)

        node.create_subscription(PoseStamped, "pose", answer, POSE_SUBSCRIPTION_QOS)
        node.create_subscription(GoalMsg, "goal", lambda _goal: None, GOAL_QOS)
        return node

    return run_node(make_relay, "plain_relay")  # the helix nodes' environment and spin


if __name__ == "__main__":
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    raise SystemExit(main())
