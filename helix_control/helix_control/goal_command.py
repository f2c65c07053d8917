"""The ``goal`` command: send the controller a 5-DOF goal, optionally follow it to HOLD.

    goal --position X Y Z --approach x y z [--frame world] [--position-tolerance M]
         [--angle-tolerance RAD] [--wait] [--timeout S] [--use-sim-time] [--ros-args ...]

A client of the controller's ``reach_pose`` action (helix_msgs/action/ReachPose; relative, so
``/helix/reach_pose`` unless the namespace is remapped with ``--ros-args -r __ns:=/robot2``).
It waits for the action server, sends the goal and prints the goal id the controller accepted
it under. Positions in metres, the approach vector in the world frame (any non-zero length),
tolerances in metres and radians (0 = the controller's defaults). Without ``--wait`` it
returns once the goal is accepted (the controller pursues it on its own).

With ``--wait`` it follows its own goal (by id: the action's feedback and result), printing
the stage, distance and heading error a few times per second, and exits

- 0 when the controller reaches HOLD,
- 1 on FAULT after its goal started (the reason is printed), if the goal is rejected (the
  controller's reason, from ``controller_state``), cancelled, or preempted by a newer goal,
- 2 on bad arguments (one line, no traceback),
- 3 on timeout (``--timeout`` seconds of wall time; no controller, or not there in time).

A restarted controller: the new one does not know the goal (its ``controller_state`` names
another goal id, or the action server went away and came back, and asking it for the result
answers "unknown goal"); the command then sends the same goal again, under a new id, and
follows that one. FAULTs before the goal has started, i.e. before the controller's feedback
names a running stage (it does so once a pose drives the goal), are ignored: a stale pose while
the simulator comes up or while a restarted controller discovers it. ``--use-sim-time``
stamps the goal in sim time (``/clock``); timeouts stay in wall time.
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import sys
import time
import uuid

import rclpy
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from helix_control.mission import Goal, Stage
from helix_msgs.action import ReachPose
from helix_msgs.msg import ControllerState
from helix_ros.messages import finite_norm
from helix_ros.qos import STATE_QOS

EXIT_HOLD, EXIT_FAULT, EXIT_USAGE, EXIT_TIMEOUT = 0, 1, 2, 3
ACTION_NAME = "reach_pose"
_PROGRESS_PERIOD_S = 0.3
_GOAL_REJECTED = "goal rejected"
_REASON_WAIT_S = 2.0  # after a rejection: how long to wait for the controller's reason
_CHECK_PERIOD_S = 1.0  # at most this often: ask the controller whether it knows our goal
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
        help="follow the goal (by id): HOLD (0), FAULT / rejected / aborted (1), timeout (3)",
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


def _uuid_text(goal_uuid) -> str:
    """The canonical text (8-4-4-4-12 hex) of a goal id, as ``controller_state.goal_id``."""
    return str(uuid.UUID(bytes=bytes(goal_uuid.uuid)))


class GoalCommandNode(Node):
    """Sends one ``reach_pose`` goal and follows it (by id) to its result.

    ``outcome`` is ``None`` until the command is done, then its exit code, and ``message``
    says why.
    """

    def __init__(
        self,
        goal: Goal,
        frame_id: str,
        use_sim_time: bool = False,
        wait: bool = False,
        **kwargs,
    ):
        kwargs.setdefault("namespace", "helix")
        kwargs.setdefault(
            "parameter_overrides", [Parameter("use_sim_time", value=bool(use_sim_time))]
        )
        super().__init__(f"goal_command_{os.getpid()}", **kwargs)
        self._goal = goal
        self._frame_id = frame_id
        self._wait = wait
        self.outcome: int | None = None
        self.message = ""
        self.goal_id = ""  # the controller's id of our goal (UUID text), once accepted
        self.sent = 0  # goals sent (more than one after a controller restart)
        self.last_stage = ""
        self._handle = None  # ClientGoalHandle of the goal followed
        self._sending = False
        self._started = False
        self._rejected_at_s: float | None = None
        self._rejection_reasons: list[str] = []
        self._server_was_ready = False
        self._last_check_s = -math.inf
        self._last_print_s = -math.inf
        self.client = ActionClient(self, ReachPose, ACTION_NAME)
        self._state_sub = self.create_subscription(
            ControllerState, "controller_state", self.state_callback, STATE_QOS
        )

    @property
    def action_name(self) -> str:
        return self.resolve_topic_name(ACTION_NAME)

    def state_publisher_count(self) -> int:
        return self.count_publishers(self.resolve_topic_name("controller_state"))

    # -- sending -----------------------------------------------------------------------

    def send(self) -> None:
        """Send the goal (again): a new action goal with a new id."""
        request = ReachPose.Goal()
        request.header.frame_id = self._frame_id
        request.header.stamp = self.get_clock().now().to_msg()
        px, py, pz = (float(v) for v in self._goal.position_m)
        ax, ay, az = (float(v) for v in self._goal.approach)
        request.position.x, request.position.y, request.position.z = px, py, pz
        request.approach.x, request.approach.y, request.approach.z = ax, ay, az
        request.position_tolerance_m = float(self._goal.position_tolerance_m)
        request.angle_tolerance_rad = float(self._goal.angle_tolerance_rad)
        self._handle, self.goal_id, self._started = None, "", False
        self._rejection_reasons.clear()
        self._sending = True
        self.sent += 1
        future = self.client.send_goal_async(request, feedback_callback=self.feedback_callback)
        future.add_done_callback(self._goal_response)

    def _goal_response(self, future) -> None:
        self._sending = False
        handle = future.result()
        if self.outcome is not None:
            return
        if not handle.accepted:
            self._rejected_at_s = time.monotonic()
            self._finish_rejection()
            return
        self._handle = handle
        self.goal_id = _uuid_text(handle.goal_id)
        self._server_was_ready = True
        position = ", ".join(f"{v:g}" for v in self._goal.position_m.tolist())
        approach = ", ".join(f"{v:.6g}" for v in self._goal.approach.tolist())
        print(
            f"goal: sent to {self.action_name}, accepted as {self.goal_id}: position "
            f"[{position}] m, approach [{approach}], frame '{self._frame_id}'",
            flush=True,
        )
        if not self._wait:
            self._finish(EXIT_HOLD, "")
            return
        self._ask_result(handle)

    def _ask_result(self, handle) -> None:
        self._last_check_s = time.monotonic()
        future = handle.get_result_async()
        future.add_done_callback(functools.partial(self._result_response, handle))

    def _result_response(self, handle, future) -> None:
        if self.outcome is not None or handle is not self._handle:
            return  # an older goal's answer (before a re-send)
        response = future.result()
        status, reason = response.status, response.result.reason
        if status == GoalStatus.STATUS_SUCCEEDED:
            result = response.result
            self._finish(
                EXIT_HOLD,
                f"HOLD: distance {result.final_position_error_m * 1e6:.3f} um, approach error "
                f"{math.degrees(result.final_approach_error_rad):.4f} deg, "
                f"{result.elapsed_s:.2f} s, effort {result.effort_rev:.1f} rev",
            )
        elif status == GoalStatus.STATUS_CANCELED:
            self._finish(EXIT_FAULT, f"canceled: {reason}")
        elif status == GoalStatus.STATUS_ABORTED:
            self._finish(EXIT_FAULT, f"aborted: {reason}")
        else:  # UNKNOWN: this server does not know the goal, i.e. a restarted controller
            self._resend(f"the controller does not know goal {self.goal_id} (restarted?)")

    def _resend(self, why: str) -> None:
        if self._sending or self.outcome is not None:
            return
        print(f"goal: {why}: sending the goal again", flush=True)
        self.send()

    # -- following ---------------------------------------------------------------------

    def poll(self) -> bool:
        """Called between spins: notice a controller that went away and came back."""
        if self.outcome is not None:
            return True
        if self._rejected_at_s is not None:
            if time.monotonic() - self._rejected_at_s > _REASON_WAIT_S:
                self._finish(EXIT_FAULT, "FAULT: goal rejected (no reason received)")
            return self.outcome is not None
        if self._handle is None or self._sending:
            return False
        ready = self.client.server_is_ready()
        if ready and not self._server_was_ready:
            self._resend("the controller came back")
        self._server_was_ready = ready
        return self.outcome is not None

    def state_callback(self, msg: ControllerState) -> None:
        if self.outcome is not None:
            return
        if msg.stage == Stage.FAULT and msg.fault_reason.startswith(_GOAL_REJECTED):
            self._rejection_reasons.append(msg.fault_reason)
            self._finish_rejection()
            return
        handle = self._handle
        if (
            handle is not None
            and not self._sending
            and msg.goal_id != self.goal_id
            and time.monotonic() - self._last_check_s > _CHECK_PERIOD_S
        ):
            # Another goal (or none) is pursued: preempted (the result says so) or a
            # restarted controller that never heard of ours (the result says UNKNOWN).
            self._ask_result(handle)

    def feedback_callback(self, feedback_msg) -> None:
        if self.outcome is not None or self._handle is None:
            return
        if _uuid_text(feedback_msg.goal_id) != self.goal_id:
            return
        feedback = feedback_msg.feedback
        stage = Stage(feedback.stage)
        self.last_stage = stage.name
        if stage in _RUNNING or stage == Stage.HOLD:
            self._started = True
        if stage == Stage.FAULT and self._started:
            self._finish(EXIT_FAULT, f"FAULT: {feedback.fault_reason}")
            return
        now = time.monotonic()
        if stage == Stage.HOLD or now - self._last_print_s >= _PROGRESS_PERIOD_S:
            self._last_print_s = now
            print(
                f"{stage.name:<6} distance {feedback.distance_m * 1e3:9.4f} mm   heading error "
                f"{math.degrees(feedback.heading_error_rad):8.4f} deg   latency "
                f"{feedback.latency_s * 1e3:6.2f} ms",
                flush=True,
            )

    def _finish_rejection(self) -> None:
        if self._rejected_at_s is not None and self._rejection_reasons:
            self._finish(EXIT_FAULT, f"FAULT: {self._rejection_reasons[-1]}")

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
        finite_norm("--position", options.position)
        finite_norm("--approach", options.approach)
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
    node = GoalCommandNode(
        goal, options.frame, options.use_sim_time, wait=options.wait, context=context
    )
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        if not _spin_until(executor, node.client.server_is_ready, deadline_s):
            print(
                f"goal: timeout: no action server {node.action_name} within {timeout_s:g} s "
                "(is the controller running, in this namespace and ROS_DOMAIN_ID?)",
                file=sys.stderr,
            )
            return EXIT_TIMEOUT
        # controller_state carries the reason of a rejection: match it before sending
        _spin_until(executor, lambda: node.state_publisher_count() > 0, deadline_s)
        node.send()
        if not _spin_until(executor, node.poll, deadline_s):
            where = f" (last stage {node.last_stage})" if node.last_stage else ""
            print(f"goal: timeout after {timeout_s:g} s{where}", file=sys.stderr)
            return EXIT_TIMEOUT
        if node.message:
            stream = sys.stdout if node.outcome == EXIT_HOLD else sys.stderr
            print(f"goal: {node.message}", file=stream, flush=True)
        return EXIT_FAULT if node.outcome is None else node.outcome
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
