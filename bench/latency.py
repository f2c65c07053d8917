"""Latency of the controller across processes: pose published -> flagella_rates received.

    source env.sh
    python bench/latency.py [--rates 100 500] [--duration 10] [--rounds 4] [--domain-id N]
                            [--floor] [--twin]

Two subjects, alive side by side, each on a domain of its own: a plain rclpy relay
(``bench/plain_relay.py``: the stock executor, message objects, no control work; the floor
of any Python node on this machine at this moment) and the controller (the installed
executable, shipped parameters, wall clock). The machine's speed drifts within minutes, so
the subjects are measured in turn: ``--rounds`` rounds, each of one segment per rate and
subject (``duration / rounds`` seconds after a warm-up), the order alternating from round to
round (relay first, then controller first, ...). This process publishes poses at each rate
from a pacing thread and receives ``flagella_rates`` and ``controller_state``, which carries
the pose's stamp: the rates received just before a state are that pose's answer (both
subjects publish them first). Latency is taken at the DDS receipt of the rates in this
process (``MessageInfo.received_timestamp``, the system clock, as the publish time) and, in
its own column, at this process's callback, which adds this process's executor. The pose
keeps the controller in ORIENT under the fuzzy-PI stage of the proposed law (the costliest
step). Poses a subject could not keep up with are dropped by its keep-last queue, not queued:
"answered" counts them. Prints, per subject and rate over all rounds: median, 99th
percentile and maximum of the latency, the subject's CPU time per pose (from /proc), and a
backlog check (answers == poses, and the latency of the last fifth of the answers against
the first); then the controller's figures as ratios to the relay's, with the range of the
per-round median ratios. Target on loopback: median < 1 ms, p99 < 5 ms. ``--floor`` adds a
third subject, the controller's node with its control step taken out
(``bench/controller_floor.py``): what the estimator and the law add end to end. ``--twin``
adds a second copy of the relay: the ratio of two identical subjects, i.e. the spread of the
comparison itself on this machine at this moment. Not a test.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

from orient_goal import orient_goal

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

ROOT = Path(__file__).resolve().parents[1]


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _percentile(values, q):
    values = sorted(values)
    return values[min(len(values) - 1, int(math.ceil(q / 100 * len(values))) - 1)]


def measure(rate_hz: float, duration_s: float, subject_pid: int, context) -> dict:
    """One segment: poses at ``rate_hz`` for ``duration_s`` after a warm-up; the raw figures
    (latencies [s] in arrival order, the subject's CPU time [s], the poses counted)."""
    import numpy as np
    from geometry_msgs.msg import PoseStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import Float64MultiArray

    from helix_control.conversions import goal_to_msg
    from helix_msgs.msg import ControllerState
    from helix_msgs.msg import Goal as GoalMsg
    from helix_ros.messages import pose_to_msg, s_to_stamp
    from helix_ros.qos import GOAL_QOS, POSE_QOS, RATES_QOS, STATE_QOS

    node = Node(f"latency_bench_{int(rate_hz)}", namespace="helix", context=context)
    by_stamp: dict[int, int] = {}  # pose stamp [ns] -> publish time [ns]
    rates_latency, rates_callback_latency, state_latency = [], [], []
    last_rates = [-1, -1]  # newest flagella_rates: DDS receipt, callback [ns]
    lock = threading.Lock()

    def rates_callback(_msg, info):
        last_rates[:] = info["received_timestamp"], time.time_ns()

    def state_callback(msg, info):
        # The controller publishes rates, then the state stamped with the pose's stamp: the
        # state names the pose, and the rates received just before it are that pose's.
        key = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with lock:
            start = by_stamp.pop(key, None)
        if start is not None:
            state_latency.append(1e-9 * (info["received_timestamp"] - start))
            if last_rates[0] >= start:
                rates_latency.append(1e-9 * (last_rates[0] - start))
                rates_callback_latency.append(1e-9 * (last_rates[1] - start))

    node.create_subscription(Float64MultiArray, "flagella_rates", rates_callback, RATES_QOS)
    node.create_subscription(ControllerState, "controller_state", state_callback, STATE_QOS)
    pose_pub = node.create_publisher(PoseStamped, "pose", POSE_QOS)
    goal_pub = node.create_publisher(GoalMsg, "goal", GOAL_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin_until(predicate, timeout_s):
        deadline = time.monotonic() + timeout_s
        while not predicate() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        return predicate()

    if not spin_until(
        lambda: (
            pose_pub.get_subscription_count() > 0
            and goal_pub.get_subscription_count() > 0
            and node.count_publishers("/helix/flagella_rates") > 0
        ),
        20.0,
    ):
        raise SystemExit("latency: the controller did not come up")
    goal_pub.publish(goal_to_msg(orient_goal(), "world"))
    goal_pub.wait_for_all_acked()
    pose = pose_to_msg(np.zeros(3), (0.0, 0.0, 0.0, 1.0))
    warmup = max(20, int(rate_hz * 0.5))
    total = warmup + int(rate_hz * duration_s)
    cpu = {}
    stop = threading.Event()

    def publish_loop():
        period = 1.0 / rate_hz
        next_t = time.perf_counter()
        for k in range(total):
            if stop.is_set():
                return
            if k == warmup:
                with lock:
                    by_stamp.clear()  # answers to warm-up poses from now on are not counted
                    rates_latency.clear()
                    rates_callback_latency.clear()
                    state_latency.clear()
                cpu["start"] = _cpu_s(subject_pid)
            msg = PoseStamped()
            msg.header.frame_id = "world"
            t_wall = time.time()
            msg.header.stamp = s_to_stamp(t_wall)
            msg.pose = pose
            key = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            with lock:
                by_stamp[key] = time.time_ns()
            pose_pub.publish(msg)
            next_t += period
            delay = next_t - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
        cpu["end"] = _cpu_s(subject_pid)

    thread = threading.Thread(target=publish_loop, daemon=True)
    thread.start()
    spin_until(lambda: not thread.is_alive(), duration_s * 3 + 30)
    spin_until(lambda: len(state_latency) >= total - warmup, 2.0)
    stop.set()
    node.destroy_node()
    executor.shutdown()
    return {
        "poses": total - warmup,
        "rates": rates_latency,
        "callback": rates_callback_latency,
        "state": state_latency,
        "cpu_s": cpu["end"] - cpu["start"],
    }


def summarize(rate_hz: float, segments: list[dict]) -> dict:
    """The figures of one subject at one rate over its segments (times in ms)."""
    rates = [value for segment in segments for value in segment["rates"]]
    callback = [value for segment in segments for value in segment["callback"]]
    state = [value for segment in segments for value in segment["state"]]
    poses = sum(segment["poses"] for segment in segments)
    received = len(rates)
    fifth = max(1, received // 5)
    first = sorted(rates[:fifth])[fifth // 2] if received else math.nan
    last = sorted(rates[-fifth:])[fifth // 2] if received else math.nan
    return {
        "rate_hz": rate_hz,
        "poses": poses,
        "rates_received": received,
        "states_matched": len(state),
        "median_ms": 1e3 * _percentile(rates, 50),
        "p99_ms": 1e3 * _percentile(rates, 99),
        "max_ms": 1e3 * max(rates),
        "callback_median_ms": 1e3 * _percentile(callback, 50),
        "callback_p99_ms": 1e3 * _percentile(callback, 99),
        "state_median_ms": 1e3 * _percentile(state, 50),
        "state_p99_ms": 1e3 * _percentile(state, 99),
        "cpu_per_pose_ms": 1e3 * sum(segment["cpu_s"] for segment in segments) / poses,
        "first_fifth_median_ms": 1e3 * first,
        "last_fifth_median_ms": 1e3 * last,
        "segment_medians_ms": [
            1e3 * _percentile(segment["rates"], 50) if segment["rates"] else math.nan
            for segment in segments
        ],
    }


class Subject:
    """A subject process on a domain of its own, and this process's context on that domain."""

    def __init__(self, command, domain_id: int):
        import rclpy

        self.process = subprocess.Popen(
            command,
            env=dict(os.environ, PYTHONUNBUFFERED="1", ROS_DOMAIN_ID=str(domain_id)),
        )
        self.context = rclpy.Context()
        try:
            rclpy.init(context=self.context, domain_id=domain_id)
        except BaseException:
            self.process.kill()
            self.process.wait()
            raise

    def close(self) -> None:
        """Shut the context down and stop the process (SIGINT, then kill after 5 s)."""
        import signal

        import rclpy

        rclpy.try_shutdown(context=self.context)
        self.process.send_signal(signal.SIGINT)
        try:
            self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


def measure_in_rounds(commands: dict, options) -> dict:
    """Every subject started, then measured in turn (order alternating per round); the
    summary per subject and rate."""
    names = list(commands)
    subjects: dict[str, Subject] = {}
    segments: dict[tuple, list] = {(name, rate): [] for name in names for rate in options.rates}
    segment_s = options.duration / options.rounds
    try:
        for offset, name in enumerate(names):
            subjects[name] = Subject(commands[name], options.domain_id + offset)
        for round_index in range(options.rounds):
            order = names if round_index % 2 == 0 else names[::-1]
            for rate in options.rates:
                for name in order:
                    subject = subjects[name]
                    segments[name, rate].append(
                        measure(rate, segment_s, subject.process.pid, subject.context)
                    )
    finally:
        for subject in subjects.values():
            subject.close()
    return {
        name: [summarize(rate, segments[name, rate]) for rate in options.rates] for name in names
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--rates",
        nargs="+",
        type=float,
        default=[100.0, 500.0],
        help="pose rates to measure [Hz] (default 100 500)",
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=10.0,
        help="seconds of measurement per rate and subject, over all rounds (default 10)",
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=4,
        help="rounds of measurement, the subjects in turn, order alternating (default 4)",
    )
    parser.add_argument(
        "--domain-id",
        type=int,
        default=150 + 4 * (os.getpid() % 20),
        help="ROS_DOMAIN_ID of the relay; the other subjects' are the next ones (default: a "
        "multiple of 4 in 150-226, from the PID, so runs on one machine do not hear each other)",
    )
    parser.add_argument(
        "--floor",
        action="store_true",
        help="also the controller's node without its control step (bench/controller_floor.py)",
    )
    parser.add_argument(
        "--twin",
        action="store_true",
        help="also a second copy of the relay: the ratio of two identical subjects",
    )
    options = parser.parse_args(argv)
    if options.rounds < 1 or options.duration <= 0.0:
        parser.error("--rounds must be >= 1 and --duration > 0")

    import signal

    from helix_ros.node_main import use_low_latency_environment

    def on_term(signum, _frame):  # run the finally blocks (stop the subject) on SIGTERM too
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_term)
    use_low_latency_environment()  # this process is the pose source, like the simulator

    controller_exe = ROOT / "ros2_ws/install/helix_control/lib/helix_control/controller"
    config = ROOT / "ros2_ws/install/helix_control/share/helix_control/config/controller.yaml"
    controller_args = [
        "--ros-args",
        "--params-file",
        str(config),
        "-p",
        "pose_timeout_s:=60.0",  # no stale-pose FAULT while the relay is measured
        "-p",
        "wall_pose_timeout_s:=0.0",
        "--log-level",
        "warn",
    ]
    relay = [sys.executable, str(ROOT / "bench/plain_relay.py")]
    subjects = {"plain rclpy relay": relay, "controller": [str(controller_exe), *controller_args]}
    if options.floor:
        floor = [sys.executable, str(ROOT / "bench/controller_floor.py"), *controller_args]
        subjects["controller, no control step"] = floor
    if options.twin:
        subjects["plain rclpy relay, second copy"] = relay
    results = measure_in_rounds(subjects, options)
    print(
        f"pose -> flagella_rates across processes (loopback, Fast DDS "
        f"{os.environ.get('RMW_FASTRTPS_PUBLICATION_MODE', 'default')} publication, "
        f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}), {options.duration:g} s per "
        f"rate and subject in {options.rounds} rounds, in turn; latency to the DDS receipt in "
        "this process, and to its callback"
    )
    print(
        "| subject | pose rate | poses | answered | median | p99 | max | callback p50/p99 | "
        "state p50/p99 | CPU/pose | backlog (median first/last fifth) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, rows in results.items():
        for r in rows:
            growing = r["last_fifth_median_ms"] > 2 * r["first_fifth_median_ms"] + 0.5
            backlog = "GROWING" if growing else "none"
            if r["rates_received"] < r["poses"]:
                backlog += f", {r['poses'] - r['rates_received']} poses dropped"
            print(
                f"| {name} | {r['rate_hz']:g} Hz | {r['poses']} | {r['rates_received']} | "
                f"{r['median_ms']:.3f} ms | {r['p99_ms']:.3f} ms | {r['max_ms']:.2f} ms | "
                f"{r['callback_median_ms']:.3f}/{r['callback_p99_ms']:.3f} ms | "
                f"{r['state_median_ms']:.3f}/{r['state_p99_ms']:.3f} ms | "
                f"{r['cpu_per_pose_ms']:.3f} ms | {backlog} "
                f"({r['first_fifth_median_ms']:.3f}/{r['last_fifth_median_ms']:.3f} ms) |"
            )
    baseline = results["plain rclpy relay"]
    for name in list(results)[1:]:
        for base, ours in zip(baseline, results[name]):
            round_ratios = [
                a / b for a, b in zip(ours["segment_medians_ms"], base["segment_medians_ms"])
            ]
            print(
                f"{ours['rate_hz']:g} Hz: {name} / plain relay = "
                f"{ours['median_ms'] / base['median_ms']:.2f} (median; per round "
                f"{min(round_ratios):.2f}-{max(round_ratios):.2f}), "
                f"{ours['p99_ms'] / base['p99_ms']:.2f} (p99), "
                f"{ours['cpu_per_pose_ms'] / base['cpu_per_pose_ms']:.2f} (CPU per pose)"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
