"""Child process of test_nodes_pose_flood: good poses on /helix/pose, paced at ``--rate-hz``.

Why a process of its own: a flood from pytest's process pauses whenever that process's
garbage collector makes a full pass over the suite's heap (0.22 s with 8 million tracked
objects on this machine); 0.25 s without a pose is a real stale pose to the controller, not
a false one. This process has a small heap and its collector off while it floods.

Waits for a subscriber, prints ``flooding``, publishes (stamped with the wall clock, the
controller's node clock) until SIGINT or SIGTERM (or its supervisor is gone), then prints
one JSON line: ``sent`` poses, ``seconds`` flooded, ``max_gap_s`` (the longest time between
two publishes).
"""

from __future__ import annotations

import argparse
import gc
import json
import signal
import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.signals import SignalHandlerOptions

from helix_ros import lifeline
from helix_ros.messages import pose_to_msg, s_to_stamp
from helix_ros.qos import POSE_QOS

_DISCOVERY_TIMEOUT_S = 30.0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate-hz", type=float, default=10_000.0)
    args = parser.parse_args()
    stopping = []
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stopping.append(True))
    lifeline.watch(lambda text: print(text, flush=True))  # pytest killed: stop flooding
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("pose_flooder", namespace="helix")
    publisher = node.create_publisher(PoseStamped, "pose", POSE_QOS)
    deadline_s = time.monotonic() + _DISCOVERY_TIMEOUT_S
    while publisher.get_subscription_count() == 0:
        if stopping or time.monotonic() > deadline_s:
            print("no subscriber on /helix/pose", flush=True)
            return 1
        time.sleep(0.01)
    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.pose = pose_to_msg((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    period_s = 1.0 / args.rate_hz
    print("flooding", flush=True)
    gc.disable()
    sent, max_gap_s = 0, 0.0
    started_s = last_s = next_s = time.monotonic()
    while not stopping:
        now_s = time.monotonic()
        max_gap_s = max(max_gap_s, now_s - last_s)
        last_s = now_s
        msg.header.stamp = s_to_stamp(time.time())
        publisher.publish(msg)
        sent += 1
        next_s += period_s
        while time.monotonic() < next_s:
            pass
    seconds = time.monotonic() - started_s
    gc.enable()
    print(json.dumps({"sent": sent, "seconds": seconds, "max_gap_s": max_gap_s}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
