"""Where the controller's time per pose goes, in-process, paced as ``bench/latency.py``
paces its poses.

    source env.sh
    python bench/pose_path.py [--rates 100 500] [--seconds 6] [--domain-id 88]

Builds the controller node (shipped parameters, wall clock) in this process, gives it
``bench/latency.py``'s goal (at the goal position, approach 3 degrees off the nose: ORIENT
under the fuzzy-PI stage, the costliest step) and calls its pose callback with serialized
poses stamped now, from this thread, with its pose thread stopped. Each part of the callback
is timed: the pose's bytes read, its check, the gate, the mission step (estimator and law;
the mission hands the rates out from inside it, so it includes their publish), the rates'
publish, the state's publish; one pose per period, the thread asleep in between, as the
node's pose thread is (its caches go cold while it waits). Prints the median of each part
[us], and the median time from the callback's start to the end of the rates' publish (what
``flagella_rates`` waits for). Not a test.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from orient_goal import orient_goal

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

PARTS = (
    ("pose_fields_from_bytes", "read the pose's bytes"),
    ("checked_pose", "check the pose"),
    ("admit", "gate"),
    ("update", "mission step (with the rates' publish)"),
    ("_publish_rates", "publish the rates"),
    ("_publish_state", "publish the state"),
)


def measure(node, controller_node, rate_hz: float, seconds: float) -> dict:
    """Median time of each part and of the whole callback [us]."""
    import numpy as np
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message

    from helix_ros.messages import pose_to_msg, s_to_stamp

    times: dict[str, list[int]] = {name: [] for name, _ in PARTS}
    rates_out: list[int] = []  # end of the rates' publish [ns, perf_counter]
    owners = {
        "pose_fields_from_bytes": controller_node,
        "checked_pose": controller_node,
        "admit": node._gate,
        "update": node._mission,
        "_publish_rates": node,
        "_publish_state": node,
    }
    originals = {name: getattr(owner, name) for name, owner in owners.items()}

    def timed(name):
        function = originals[name]

        def wrapper(*args, **kwargs):
            start = time.perf_counter_ns()
            result = function(*args, **kwargs)
            end = time.perf_counter_ns()
            times[name].append(end - start)
            if name == "_publish_rates":
                rates_out.append(end)
            return result

        return wrapper

    for name, owner in owners.items():
        setattr(owner, name, timed(name))
    pose = pose_to_msg(np.zeros(3), (0.0, 0.0, 0.0, 1.0))
    total = []
    period_s = 1.0 / rate_hz
    count = int(rate_hz * seconds)
    next_s = time.perf_counter()
    try:
        for _ in range(count):
            msg = PoseStamped()
            msg.header.frame_id = "world"
            msg.header.stamp = s_to_stamp(time.time())
            msg.pose = pose
            data = serialize_message(msg)
            start = time.perf_counter_ns()
            node.pose_callback(data)
            total.append(time.perf_counter_ns() - start)
            rates_out[-1] -= start
            next_s += period_s
            delay = next_s - time.perf_counter()
            if delay > 0.0:
                time.sleep(delay)
    finally:
        for name, owner in owners.items():
            setattr(owner, name, originals[name])
    skip = count // 6  # the estimator's and the law's start
    medians = {name: statistics.median(values[skip:]) / 1e3 for name, values in times.items()}
    medians["callback"] = statistics.median(total[skip:]) / 1e3
    medians["rates_out"] = statistics.median(rates_out[skip:]) / 1e3
    return medians


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rates", type=float, nargs="+", default=[100.0, 500.0])
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--domain-id", type=int, default=88)
    args = parser.parse_args()

    import rclpy

    from helix_control import controller_node
    from helix_control.conversions import goal_to_msg
    from helix_control.mission import Stage

    print(f"command: python bench/pose_path.py --rates {' '.join(map(str, args.rates))}")
    context = rclpy.Context()
    context.init(domain_id=args.domain_id)
    try:
        for rate_hz in args.rates:
            node = controller_node.ControllerNode(context=context)
            try:
                node._pose_thread.stop()  # this thread calls the callback
                node.goal_callback(goal_to_msg(orient_goal(), "world"))
                medians = measure(node, controller_node, rate_hz, args.seconds)
                stage = node.mission.stage
            finally:
                node.destroy_node()
            if stage != Stage.ORIENT:
                raise SystemExit(f"pose_path: the mission left ORIENT ({stage.name})")
            print(f"\n{rate_hz:g} Hz, ORIENT, fuzzy-PI: median per pose")
            print("| part | us |")
            print("|---|---|")
            for name, label in (*PARTS, ("callback", "whole callback")):
                print(f"| {label} | {medians[name]:.1f} |")
            out_us = medians["rates_out"]
            print(f"rates out after {out_us:.0f} us (median, from the callback's start)")
    finally:
        context.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
