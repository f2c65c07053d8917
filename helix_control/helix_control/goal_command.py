"""The ``goal`` command: send the controller a 5-DOF goal, optionally follow it to HOLD.

    goal --position X Y Z --approach x y z [--frame world] [--position-tolerance M]
         [--angle-tolerance RAD] [--wait] [--timeout S] [--use-sim-time] [--ros-args ...]

Publishes a ``helix_msgs/Goal`` on ``goal`` (latched; relative, so ``/helix/goal`` unless the
namespace is remapped with ``--ros-args -r __ns:=/robot2``) and returns once the controller
has acknowledged it (the publisher waits for a subscriber and its acknowledgement; a latched
goal lives only as long as its publisher). Positions in metres, the approach vector in the
world frame (any non-zero length), tolerances in metres and radians (0 = the controller's
defaults).

With ``--wait`` it follows ``controller_state`` and prints the stage, distance and heading
error a few times per second, and exits

- 0 when the controller reaches HOLD,
- 1 on FAULT (the reason is printed), or if the goal is cancelled,
- 2 on bad arguments (one line, no traceback),
- 3 on timeout (``--timeout`` seconds of wall time; no controller, or not there in time).

States that arrive before the controller has started on this goal (a previous goal's HOLD, a
stale-pose FAULT while the simulator comes up) are ignored, except a FAULT rejecting a goal.
``--use-sim-time`` stamps the goal in sim time (``/clock``); timeouts stay in wall time.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from helix_control.conversions import goal_to_msg
from helix_control.mission import Goal, Stage
from helix_msgs.msg import ControllerState
from helix_msgs.msg import Goal as GoalMsg
from helix_ros.qos import GOAL_QOS, STATE_QOS

EXIT_HOLD, EXIT_FAULT, EXIT_USAGE, EXIT_TIMEOUT = 0, 1, 2, 3
_PROGRESS_PERIOD_S = 0.3
_GOAL_REJECTED = "goal rejected"
_RUNNING = (Stage.ALIGN, Stage.SWIM, Stage.ORIENT)


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one clear line instead of usage + message
        raise _UsageError(message)


def number(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="goal", description="Send the helix controller a 5-DOF goal.")
    parser.add_argument(
        "--position",
        nargs=3,
        type=number,
        required=True,
        metavar=("X", "Y", "Z"),
        help="goal position, world frame [m]",
    )
    parser.add_argument(
        "--approach",
        nargs=3,
        type=number,
        required=True,
        metavar=("x", "y", "z"),
        help="approach vector (body +X at the end)",
    )
    parser.add_argument("--frame", default="world", help="frame_id of the goal (default world)")
    parser.add_argument(
        "--position-tolerance",
        type=number,
        default=0.0,
        metavar="M",
        help="position tolerance [m] (0 = controller default)",
    )
    parser.add_argument(
        "--angle-tolerance",
        type=number,
        default=0.0,
        metavar="RAD",
        help="approach tolerance [rad] (0 = controller default)",
    )
    parser.add_argument(
        "--wait",
        action="store_true",
        help="follow controller_state until HOLD (0), FAULT (1) or timeout (3)",
    )
    parser.add_argument(
        "--timeout",
        type=number,
        default=None,
        metavar="S",
        help="wall-clock limit [s] (default 10 without --wait, 300 with)",
    )
    parser.add_argument(
        "--use-sim-time", action="store_true", help="stamp the goal with sim time from /clock"
    )
    return parser


class GoalCommandNode(Node):
    """Publishes one goal and (optionally) follows the controller's state."""

    def __init__(self, goal: Goal, frame_id: str, use_sim_time: bool = False, **kwargs):
        kwargs.setdefault("namespace", "helix")
        kwargs.setdefault(
            "parameter_overrides", [Parameter("use_sim_time", value=bool(use_sim_time))]
        )
        super().__init__(f"goal_command_{os.getpid()}", **kwargs)
        self._goal = goal
        self._frame_id = frame_id
        self.outcome: int | None = None
        self.message = ""
        self._started = False
        self._last_print_s = -math.inf
        self._last_state: ControllerState | None = None
        self._goal_pub = self.create_publisher(GoalMsg, "goal", GOAL_QOS)
        self._state_sub = None

    def follow(self) -> None:
        """Subscribe to ``controller_state`` (before the goal goes out)."""
        self._state_sub = self.create_subscription(
            ControllerState, "controller_state", self.state_callback, STATE_QOS
        )

    def publish_goal(self) -> None:
        stamp = self.get_clock().now().to_msg()
        self._goal_pub.publish(goal_to_msg(self._goal, self._frame_id, stamp))

    @property
    def goal_publisher(self):
        return self._goal_pub

    def state_callback(self, msg: ControllerState) -> None:
        if self.outcome is not None:
            return
        stage = Stage(msg.stage)
        self._last_state = msg
        if stage == Stage.FAULT and msg.fault_reason.startswith(_GOAL_REJECTED):
            self._finish(EXIT_FAULT, f"FAULT: {msg.fault_reason}")
            return
        if not self._started:
            if stage not in _RUNNING:
                return  # from before this goal (old HOLD, stale pose while starting up)
            self._started = True
        if stage == Stage.HOLD:
            self._print_progress(msg, force=True)
            self._finish(
                EXIT_HOLD,
                f"HOLD: distance {msg.distance_m * 1e6:.3f} um, "
                f"approach error {math.degrees(msg.heading_error_rad):.4f} deg",
            )
        elif stage == Stage.FAULT:
            self._finish(EXIT_FAULT, f"FAULT: {msg.fault_reason}")
        elif stage == Stage.IDLE:
            self._finish(EXIT_FAULT, "IDLE: the goal was cancelled")
        else:
            self._print_progress(msg)

    def _print_progress(self, msg: ControllerState, force: bool = False) -> None:
        now = time.monotonic()
        if force or now - self._last_print_s >= _PROGRESS_PERIOD_S:
            self._last_print_s = now
            print(
                f"{msg.stage_name:<6} distance {msg.distance_m * 1e3:9.4f} mm   heading error "
                f"{math.degrees(msg.heading_error_rad):8.4f} deg   law {msg.law}",
                flush=True,
            )

    def _finish(self, outcome: int, message: str) -> None:
        self.outcome = outcome
        self.message = message


def _spin_until(executor, predicate, deadline_s: float) -> bool:
    while not predicate():
        if time.monotonic() > deadline_s:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


def run(argv: list[str], context=None) -> int:
    """The command without ``rclpy.init``: parse ``argv`` (ROS arguments removed), send the
    goal, maybe wait; return the exit code. ``context`` must be initialised."""
    try:
        options = build_parser().parse_args(argv)
        goal = Goal(
            options.position, options.approach, options.position_tolerance, options.angle_tolerance
        )
        if not options.frame.strip():
            raise ValueError("--frame must not be empty")
        if options.timeout is not None and options.timeout <= 0:
            raise ValueError("--timeout must be > 0")
    except (_UsageError, ValueError) as error:
        print(f"goal: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    timeout_s = (
        options.timeout if options.timeout is not None else (300.0 if options.wait else 10.0)
    )
    deadline_s = time.monotonic() + timeout_s
    node = GoalCommandNode(goal, options.frame, options.use_sim_time, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        if options.wait:
            node.follow()
        publisher = node.goal_publisher
        topic = publisher.topic_name
        if not _spin_until(executor, lambda: publisher.get_subscription_count() > 0, deadline_s):
            print(
                f"goal: timeout: no subscriber on {topic} within {timeout_s:g} s "
                "(is the controller running, in this namespace and ROS_DOMAIN_ID?)",
                file=sys.stderr,
            )
            return EXIT_TIMEOUT
        if options.wait:  # let the state subscription match too, so no state is missed
            _spin_until(
                executor,
                lambda: node.count_publishers(node.resolve_topic_name("controller_state")) > 0,
                deadline_s,
            )
        node.publish_goal()
        remaining = max(0.1, deadline_s - time.monotonic())
        publisher.wait_for_all_acked(Duration(seconds=min(remaining, 5.0)))
        position = ", ".join(f"{v:g}" for v in goal.position_m.tolist())
        approach = ", ".join(f"{v:.6g}" for v in goal.approach.tolist())
        print(
            f"goal: sent to {topic}: position [{position}] m, approach [{approach}], "
            f"frame '{options.frame}'",
            flush=True,
        )
        if not options.wait:
            return EXIT_HOLD
        if not _spin_until(executor, lambda: node.outcome is not None, deadline_s):
            last = node._last_state
            where = (
                f" (last stage {last.stage_name})"
                if last is not None
                else " (no controller_state received)"
            )
            print(f"goal: timeout after {timeout_s:g} s{where}", file=sys.stderr)
            return EXIT_TIMEOUT
        stream = sys.stdout if node.outcome == EXIT_HOLD else sys.stderr
        print(f"goal: {node.message}", file=stream, flush=True)
        return node.outcome
    finally:
        executor.shutdown()
        node.destroy_node()


def main(args=None):
    argv = sys.argv if args is None else args
    user_args = rclpy.utilities.remove_ros_args(argv)[1:]
    if not ({"-h", "--help"} & set(user_args)):
        # Check the arguments before touching ROS, so a typo costs no DDS start-up.
        try:
            build_parser().parse_args(user_args)
        except _UsageError as error:
            print(f"goal: error: {error}", file=sys.stderr)
            raise SystemExit(EXIT_USAGE) from None
    rclpy.init(args=argv)
    code = EXIT_FAULT
    try:
        code = run(user_args)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    finally:
        rclpy.try_shutdown()
    raise SystemExit(code)


if __name__ == "__main__":
    main()
