"""The ``controller`` node: the staged P / fuzzy-PI mission of :mod:`helix_control.mission`
between ``pose`` and ``flagella_rates``.

Topics (relative; the node runs in ``/helix`` unless remapped with ``-r __ns:=/other``):

- subscribes ``pose`` (geometry_msgs/PoseStamped, frame ``world_frame``): one control step
  per pose, with dt from the pose stamps;
- subscribes ``goal`` (helix_msgs/Goal, latched: a late controller still gets it) and
  ``goal_pose`` (geometry_msgs/PoseStamped, RViz style: the orientation's body +X axis is the
  approach vector, default tolerances);
- publishes ``flagella_rates`` (std_msgs/Float64MultiArray, helix 1, 2, 3 [Hz], layout
  labelled ``helix``) and ``controller_state`` (helix_msgs/ControllerState) once per pose, on
  every fault, on a new goal and on cancel;
- publishes ``active_goal`` (helix_msgs/Goal, latched) each time it takes a goal, whatever
  its source (``goal``, ``goal_pose``, ``reach_pose``), stamped when taken: what the Rerun
  bridge draws;
- service ``cancel`` (std_srvs/srv/Trigger): drop the goal, zero rates, IDLE;
- action ``reach_pose`` (helix_msgs/action/ReachPose): a goal with an id, accepted or
  rejected after the same checks as the ``goal`` topic, feedback while it flies (stage,
  distance, heading error, latency; every stage change and at most every 0.1 s of wall time;
  a running stage only once a pose drives the goal, FAULT while poses are stale),
  the result at HOLD (succeeded), on cancel (canceled, IDLE) or when a newer goal from the
  action or a topic preempts it (aborted, the reason says by which goal). Every goal has an
  id (a topic goal gets a new UUID); ``controller_state.goal_id`` names the one pursued.

Safety. Bad input never reaches the core and never stops the node. The pose gate
(:mod:`helix_control.pose_gate`) refuses a non-finite pose or one whose norm overflows, a
zero quaternion, a wrong frame, a stamp not newer than the last good one, a stamp more than
``max_future_s`` ahead of the node clock and a position outside the workspace box grown by
``workspace_margin_m``; goals (topic or action) outside the ``workspace_min_m`` /
``workspace_max_m`` box, non-finite, or with a zero / overflowing approach are refused. Each
gives a FAULT state with the reason (``bad pose: ...`` / ``goal rejected: ...``), zero rates
and a throttled warning; the last good goal is kept and the next good pose carries on (from
ALIGN). Watchdogs (:mod:`helix_control.watchdog`): one on the node clock (sim time under
``use_sim_time``) faults "stale pose" with zero rates once no good pose has come for
``pose_timeout_s``; poses coming back recover it. When ``/clock`` stops the node clock stops
too and that timer cannot fire, so a steady-clock one does the same after
``wall_pose_timeout_s`` of wall time (0 = off). After a stale period the next pose is taken
whatever its stamp (a restarted simulator starts its clock again at 0).

Threads. On wall time the ``pose`` subscription is served by a thread of its own
(:mod:`helix_ros.dedicated_subscription`) and read from its serialized bytes
(:mod:`helix_ros.cdr`): the pose -> rates path skips the executor's wait-set rebuild and
the message objects. Every callback takes the node's lock, so the pose thread and the
executor never interleave inside the node. On sim time the pose stays on the executor (see
``__init__``). The action's execute callback is a coroutine on the executor that spins the
node: it starts the goal under the lock, then awaits a future that the pose path (HOLD), a
cancel or a newer goal completes, and wakes the executor with a guard condition; it never
blocks the executor.
"""

from __future__ import annotations

import functools
import math
import sys
import threading
import time
import uuid

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from helix_control.conversions import goal_from_msg, goal_from_pose_msg, goal_to_msg, state_to_msg
from helix_control.geometry import heading_error_rad
from helix_control.mission import (
    MISSION_PARAMETERS,
    Goal,
    Mission,
    MissionOutput,
    Stage,
    mission_params_from_overrides,
)
from helix_control.pose_gate import GateLimits, PoseGate
from helix_control.watchdog import PoseWatchdog
from helix_core.parameters import ParamSpec, by_name
from helix_core.rotations import quat_to_matrix
from helix_msgs.action import ReachPose
from helix_msgs.msg import ControllerState
from helix_msgs.msg import Goal as GoalMsg
from helix_ros.dedicated_subscription import DedicatedSubscription
from helix_ros.messages import checked_pose, pose_fields_from_bytes, rates_serializer, rates_to_msg
from helix_ros.node_main import run_node
from helix_ros.parameters import checked_changes, declare
from helix_ros.qos import GOAL_POSE_QOS, GOAL_QOS, POSE_SUBSCRIPTION_QOS, RATES_QOS, STATE_QOS

#: The node's own parameters (the mission's are :data:`helix_control.mission.MISSION_PARAMETERS`).
NODE_PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec(
        "world_frame", "str", "world", "the only frame_id accepted on pose, goal and goal_pose"
    ),
    ParamSpec(
        "pose_timeout_s",
        "float",
        0.25,
        "node-clock time without a good pose before FAULT 'stale pose'",
        "s",
        low=0.0,
        high=60.0,
        low_exclusive=True,
    ),
    ParamSpec(
        "wall_pose_timeout_s",
        "float",
        2.0,
        "the same on the wall clock, for when /clock stops (0 = off)",
        "s",
        low=0.0,
        high=60.0,
    ),
    ParamSpec(
        "max_future_s",
        "float",
        0.5,
        "a pose stamp further than this ahead of the node clock is rejected",
        "s",
        low=0.0,
        high=10.0,
        low_exclusive=True,
    ),
    ParamSpec(
        "max_latency_s",
        "float",
        1.0,
        "a pose stamp further than this behind the node clock is from an unsynchronised "
        "clock: the estimator then predicts no latency (warning)",
        "s",
        low=0.0,
        high=10.0,
        low_exclusive=True,
    ),
    ParamSpec(
        "workspace_min_m",
        "float[3]",
        (-0.05, -0.05, -0.05),
        "lower corner of the box goals must lie in, world frame",
        "m",
        low=-1.0,
        high=1.0,
    ),
    ParamSpec(
        "workspace_max_m",
        "float[3]",
        (0.05, 0.05, 0.05),
        "upper corner of the box goals must lie in, world frame",
        "m",
        low=-1.0,
        high=1.0,
    ),
    ParamSpec(
        "workspace_margin_m",
        "float",
        0.01,
        "poses may lie this far outside the workspace box; farther is a bad pose",
        "m",
        low=0.0,
        high=1.0,
    ),
)

ACTION_NAME = "reach_pose"
_LOG_PERIOD_S = 1.0
_WALL_WATCHDOG_PERIOD_S = 0.1
_FEEDBACK_PERIOD_S = 0.1
_GOAL_REJECTED = "goal rejected: "
_BAD_POSE = "bad pose: "


def _check_node_parameters(values: dict) -> None:
    """What the specs' ranges cannot say: a non-empty frame, an ordered workspace box."""
    if not values["world_frame"].strip():
        raise ValueError("world_frame must not be empty")
    low, high = values["workspace_min_m"], values["workspace_max_m"]
    if not all(a < b for a, b in zip(low, high)):
        raise ValueError(
            f"workspace_min_m {list(low)} must be below workspace_max_m {list(high)} on every axis"
        )


def _gate_limits(values: dict) -> GateLimits:
    return GateLimits(
        world_frame=values["world_frame"],
        max_future_s=values["max_future_s"],
        max_latency_s=values["max_latency_s"],
        workspace_min_m=values["workspace_min_m"],
        workspace_max_m=values["workspace_max_m"],
        workspace_margin_m=values["workspace_margin_m"],
    )


def _serialized(callback):
    """Run a callback under the node's lock: the pose thread and the executor share state."""

    @functools.wraps(callback)
    def locked(self, *args):
        with self._lock:
            return callback(self, *args)

    return locked


def _system_time_s() -> float:
    """The system clock [s]: what the node clock reads without sim time."""
    return time.time_ns() * 1e-9


def uuid_text(goal_uuid) -> str:
    """The canonical text (8-4-4-4-12 hex) of a ``unique_identifier_msgs/UUID``."""
    return str(uuid.UUID(bytes=bytes(goal_uuid.uuid)))


class _ActionGoal:
    """A ``reach_pose`` goal the controller has started: what its result needs."""

    def __init__(self, goal_handle, goal: Goal | None, accepted_s: float):
        self.handle = goal_handle
        self.goal = goal
        self.goal_id = uuid_text(goal_handle.goal_id)
        self.accepted_s = accepted_s
        self.done = Future()  # completed (under the node lock) when the goal ends
        self.result = ReachPose.Result()
        self.outcome = ""  # "succeed", "canceled" or "abort" once ended
        self.effort_rev = 0.0
        self._last_step: tuple[float, float] | None = None  # stamp [s], sum |rates| [Hz]
        self.feedback_stage: int | None = None
        self.feedback_wall_s = -math.inf

    def add_step(self, stamp_s: float, rates_hz) -> None:
        """Effort: sum |w_i| held from one pose to the next [Hz x s = rev]."""
        if self._last_step is not None:
            self.effort_rev += self._last_step[1] * (stamp_s - self._last_step[0])
        self._last_step = (stamp_s, float(np.abs(rates_hz).sum()))


class ControllerNode(Node):
    """``pose`` + ``goal`` -> :class:`~helix_control.mission.Mission` -> ``flagella_rates``."""

    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", "helix")
        super().__init__("controller", **kwargs)
        self._lock = threading.Lock()
        self._specs = by_name(MISSION_PARAMETERS + NODE_PARAMETERS)
        declared = declare(self, self._specs.values())
        values = {spec.name: declared[spec.name] for spec in NODE_PARAMETERS}
        _check_node_parameters(values)  # ValueError: a bad params file stops start-up
        self._values = values
        params = mission_params_from_overrides(
            {spec.name: declared[spec.name] for spec in MISSION_PARAMETERS}
        )
        self._mission = Mission(params)
        self._gate = PoseGate(_gate_limits(values))
        self._clock_watchdog = PoseWatchdog(values["pose_timeout_s"])
        self._wall_watchdog_core = PoseWatchdog(values["wall_pose_timeout_s"])

        self._last_pose: tuple[tuple, tuple] | None = None  # position [m], quaternion xyzw
        self._stale_reason = ""  # why poses are stale (FAULT until one comes), "" = live
        self._published_stage: Stage | None = None
        self._loggers: dict = {}
        self._goal_id = ""  # id of the goal pursued ("" without one)
        self._active: _ActionGoal | None = None  # the reach_pose goal pursued, if any
        self._started: dict[str, _ActionGoal] = {}  # reach_pose goals started, not returned

        self._rates_pub = self.create_publisher(Float64MultiArray, "flagella_rates", RATES_QOS)
        self._rates_bytes = rates_serializer()
        self._state_pub = self.create_publisher(ControllerState, "controller_state", STATE_QOS)
        self._active_goal_pub = self.create_publisher(GoalMsg, "active_goal", GOAL_QOS)
        # The pose -> rates path reads the serialized pose (helix_ros.cdr says why). On
        # wall time it has a thread of its own (helix_ros.dedicated_subscription); on sim
        # time it stays on the executor, which handles a /clock message before the pose that
        # follows it (a pose thread could run ahead of the node clock, and the future-stamp
        # check would refuse good poses). Hence use_sim_time is fixed at start.
        self._pose_thread = None
        self._use_sim_time = bool(self.get_parameter("use_sim_time").value)
        if self._use_sim_time:
            self._pose_now_s = self._now_s
            self.create_subscription(
                PoseStamped, "pose", self.pose_callback, POSE_SUBSCRIPTION_QOS, raw=True
            )
        else:
            # The node clock without sim time is the system clock; read directly, it costs
            # ~8 us on a cold pose instead of ~75 us through rclpy's Clock.now().
            self._pose_now_s = _system_time_s
            self._pose_thread = DedicatedSubscription(
                self, PoseStamped, "pose", self.pose_callback, POSE_SUBSCRIPTION_QOS, raw=True
            )
        self._goal_sub = self.create_subscription(GoalMsg, "goal", self.goal_callback, GOAL_QOS)
        self._goal_pose_sub = self.create_subscription(
            PoseStamped, "goal_pose", self.goal_pose_callback, GOAL_POSE_QOS
        )
        self._cancel_srv = self.create_service(Trigger, "cancel", self.cancel_callback)
        # Wakes the executor when a goal ends on the pose thread, so the execute coroutine
        # that awaits it returns the result at once.
        self._wake = self.create_guard_condition(lambda: None)
        self._action_server = ActionServer(
            self,
            ReachPose,
            ACTION_NAME,
            execute_callback=self.execute_callback,
            goal_callback=self.action_goal_callback,
            cancel_callback=self.action_cancel_callback,
        )
        self._watchdog = None
        self._start_watchdog()
        self._wall_watchdog = self.create_timer(
            _WALL_WATCHDOG_PERIOD_S,
            self.wall_watchdog_callback,
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )
        self.add_on_set_parameters_callback(self.parameters_callback)
        self.get_logger().info(
            f"law {params.law}, mode {params.mode}, frame '{values['world_frame']}', "
            f"pose timeout {values['pose_timeout_s']:g} s; waiting for pose and goal "
            f"(topics goal, goal_pose; action {self.resolve_topic_name(ACTION_NAME)})"
        )

    @property
    def mission(self) -> Mission:
        """The core (for tests and tools; the node owns it)."""
        return self._mission

    @property
    def goal_id(self) -> str:
        """Id of the goal pursued ("" without one)."""
        return self._goal_id

    def destroy_node(self) -> None:
        if self._pose_thread is not None:
            self._pose_thread.stop()
        self._action_server.destroy()
        super().destroy_node()

    # -- parameters ------------------------------------------------------------------------

    @_serialized
    def parameters_callback(self, parameters) -> SetParametersResult:
        """Validate a change as a whole (mission parameters by building ``MissionParams``).
        ``use_sim_time`` is refused: it chose the pose path at start."""
        for parameter in parameters:
            if parameter.name == "use_sim_time" and parameter.value != self._use_sim_time:
                reason = "use_sim_time is fixed at start (it chooses the pose path): restart"
                self._warn("parameter", f"parameter change refused: {reason}")
                return SetParametersResult(successful=False, reason=reason)
        try:
            changes = checked_changes(self._specs, parameters, {})
            values = {**self._values, **{k: v for k, v in changes.items() if k in self._values}}
            mission_changes = {k: v for k, v in changes.items() if k not in self._values}
            _check_node_parameters(values)
            params = mission_params_from_overrides(mission_changes, base=self._mission.params)
        except ValueError as error:
            self._warn("parameter", f"parameter change refused: {error}")
            return SetParametersResult(successful=False, reason=str(error))
        timeout_changed = values["pose_timeout_s"] != self._values["pose_timeout_s"]
        self._values = values
        self._gate.limits = _gate_limits(values)
        self._clock_watchdog.timeout_s = values["pose_timeout_s"]
        self._wall_watchdog_core.timeout_s = values["wall_pose_timeout_s"]
        if params != self._mission.params:
            self._mission.set_params(params)
        if timeout_changed:
            self._start_watchdog()
        return SetParametersResult(successful=True)

    def _start_watchdog(self) -> None:
        if self._watchdog is not None:
            self.destroy_timer(self._watchdog)
        period = min(0.05, self._values["pose_timeout_s"] / 4.0)
        self._watchdog = self.create_timer(period, self.watchdog_callback)  # node clock

    # -- callbacks -------------------------------------------------------------------------

    @_serialized
    def pose_callback(self, data: bytes) -> None:
        """One control step for a serialized ``geometry_msgs/PoseStamped``; the mission hands
        the rates out to be published as soon as it has them, before it builds its output."""
        now_s = self._pose_now_s()
        try:
            pose = pose_fields_from_bytes(data)
            position, orientation = checked_pose(pose.position, pose.orientation)
            stamp_s = pose.sec + pose.nanosec * 1e-9
            self._gate.admit(pose.frame_id, stamp_s, position, now_s)
        except ValueError as error:
            self._fault("pose", f"{_BAD_POSE}{error}")
            return
        if self._stale_reason:
            self._stale_reason = ""
            self.get_logger().info("poses are back: leaving FAULT")
        self._last_pose = (position, orientation)
        self._clock_watchdog.feed()
        self._wall_watchdog_core.feed()
        # The rates act from now on: the estimator predicts the pose to then.
        act_s, clocks_agree = self._gate.act_time_s(stamp_s, now_s)
        if not clocks_agree:
            self._warn(
                "clock",
                f"pose stamp {now_s - stamp_s:.3f} s behind the node clock (max_latency_s "
                f"{self._values['max_latency_s']:g}): clocks not synchronised? latency not "
                "compensated",
            )
        output = self._mission.update(
            stamp_s, position, orientation, now_s=act_s, on_rates=self._publish_rates
        )
        if output.stage == Stage.FAULT:  # the core refused what the gate let through
            self._fault("pose", f"{_BAD_POSE}{output.fault_reason}")
            return
        self._publish_state(output, Time(sec=pose.sec, nanosec=pose.nanosec))
        if self._active is not None:
            self._action_step(self._active, output, stamp_s, now_s - stamp_s)

    @_serialized
    def goal_callback(self, msg: GoalMsg) -> None:
        self._receive_goal("goal", msg, goal_from_msg)

    @_serialized
    def goal_pose_callback(self, msg: PoseStamped) -> None:
        self._receive_goal("goal_pose", msg, goal_from_pose_msg)

    @_serialized
    def cancel_callback(self, request, response):
        was = self._mission.stage
        had_goal = self._mission.goal is not None
        self._cancel_mission()
        self._end_active("abort", "cancelled by the cancel service")
        response.success = True
        response.message = (
            f"cancelled the goal (was {was.name})" if had_goal else "no goal to cancel"
        )
        self.get_logger().info(response.message)
        return response

    @_serialized
    def action_goal_callback(self, request) -> GoalResponse:
        """Accept a ``reach_pose`` goal that passes the goal topic's checks; a refused one is
        a FAULT with the reason (``goal rejected: ...``), like a refused topic goal."""
        try:
            self._checked_goal(ACTION_NAME, request, goal_from_msg)
        except ValueError as error:
            self._fault("goal", f"{_GOAL_REJECTED}{error}")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    @_serialized
    def action_cancel_callback(self, goal_handle) -> CancelResponse:
        """Cancel the goal pursued (zero rates, IDLE) or one not started yet; a goal that
        has already ended cannot be cancelled."""
        record = self._started.get(uuid_text(goal_handle.goal_id))
        if record is None:
            return CancelResponse.ACCEPT  # not started: execute_callback ends it canceled
        if record.outcome:
            return CancelResponse.REJECT
        self._cancel_mission()
        self._end_active("canceled", "canceled by the action client")
        return CancelResponse.ACCEPT

    async def execute_callback(self, goal_handle):
        """Pursue a ``reach_pose`` goal: start it, await its end, report the result.

        A coroutine on the executor: the await yields, so the executor keeps serving the
        node; the goal's end (HOLD on the pose path, cancel, preemption) completes
        ``record.done`` under the node lock and triggers ``self._wake``.
        """
        with self._lock:
            record = self._start_action_goal(goal_handle)
        await record.done
        with self._lock:
            self._started.pop(record.goal_id, None)
            outcome, result = record.outcome, record.result
        if outcome == "succeed":
            goal_handle.succeed()
        elif outcome == "canceled" and goal_handle.is_cancel_requested:
            goal_handle.canceled()
        else:
            goal_handle.abort()
        return result

    @_serialized
    def watchdog_callback(self) -> None:
        now_s = self._now_s()
        if now_s <= 0.0:
            return  # sim time not started yet
        silent_s = self._clock_watchdog.tick(now_s)
        if silent_s is not None:
            self._go_stale(
                f"stale pose: no good pose for {silent_s:.3f} s "
                f"(pose_timeout_s {self._values['pose_timeout_s']:g})"
            )

    @_serialized
    def wall_watchdog_callback(self) -> None:
        silent_s = self._wall_watchdog_core.tick(time.monotonic())
        if silent_s is not None:
            self._go_stale(
                f"stale pose: no good pose for {silent_s:.3f} s of wall time "
                f"(wall_pose_timeout_s {self._values['wall_pose_timeout_s']:g}; "
                "is /clock running?)"
            )

    # -- helpers ---------------------------------------------------------------------------

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _stamp_now(self):
        return self.get_clock().now().to_msg()

    def _warn(self, kind: str, text: str) -> None:
        """A warning throttled per kind of problem (so one kind cannot hide another)."""
        self._child_logger(kind).warn(text, throttle_duration_sec=_LOG_PERIOD_S)

    def _child_logger(self, kind: str):
        logger = self._loggers.get(kind)
        if logger is None:
            logger = self._loggers[kind] = self.get_logger().get_child(kind)
        return logger

    def _checked_goal(self, source: str, msg, to_goal) -> Goal:
        """``msg`` as a core goal, or ``ValueError`` with the reason: frame, conversion
        (finite, norms, non-zero approach), workspace box."""
        world = self._values["world_frame"]
        if msg.header.frame_id != world:
            raise ValueError(
                f"{source} frame '{msg.header.frame_id}' is not the world frame '{world}'"
            )
        goal = to_goal(msg)
        limits = self._gate.limits
        if not limits.in_workspace(goal.position_m):
            raise ValueError(
                f"position {goal.position_m.tolist()} m is outside the workspace "
                f"{limits.workspace_text()}"
            )
        return goal

    def _receive_goal(self, source: str, msg, to_goal) -> None:
        """A topic goal: check it, then pursue it under a new id."""
        try:
            goal = self._checked_goal(source, msg, to_goal)
        except ValueError as error:
            self._fault("goal", f"{_GOAL_REJECTED}{error}")
            return
        self._accept_goal(goal, source, str(uuid.uuid4()))

    def _start_action_goal(self, goal_handle) -> _ActionGoal:
        """Start an accepted ``reach_pose`` goal (or end it at once if it cannot start)."""
        record = _ActionGoal(goal_handle, None, self._now_s())
        self._started[record.goal_id] = record
        if goal_handle.is_cancel_requested:
            self._end(record, "canceled", "canceled before it started")
            return record
        try:
            record.goal = self._checked_goal(ACTION_NAME, goal_handle.request, goal_from_msg)
        except ValueError as error:  # parameters changed since it was accepted
            self._end(record, "abort", f"{_GOAL_REJECTED}{error}")
            return record
        self._accept_goal(record.goal, ACTION_NAME, record.goal_id, record)
        return record

    def _accept_goal(
        self, goal: Goal, source: str, goal_id: str, record: _ActionGoal | None = None
    ) -> None:
        """Pursue ``goal`` from ALIGN under ``goal_id``; a ``reach_pose`` goal pursued until
        now ends aborted (preempted)."""
        self._end_active("abort", f"preempted by goal {goal_id} from {source}")
        self._mission.set_goal(goal)
        self._goal_id = goal_id
        self._active = record
        self._active_goal_pub.publish(
            goal_to_msg(goal, self._values["world_frame"], self._stamp_now())
        )
        position = goal.position_m
        self.get_logger().info(
            f"new goal {goal_id} from {source}: position "
            f"{np.round(position * 1e3, 6).tolist()} mm, "
            f"approach {np.round(goal.approach, 6).tolist()}"
        )
        if self._stale_reason:  # the goal is kept; FAULT until poses come back
            output = self._mission.fault(self._stale_reason)
        else:  # zero rates until the next pose drives the new mission (from ALIGN)
            distance, heading = 0.0, 0.0
            if self._last_pose is not None:
                delta = position - np.array(self._last_pose[0])
                distance = float(np.linalg.norm(delta))
                if distance > 0.0:
                    heading = heading_error_rad(quat_to_matrix(self._last_pose[1]), delta)
            output = MissionOutput(
                rates_hz=np.zeros(3),
                stage=self._mission.stage,
                law="none",
                mode=self._mission.params.mode,
                heading_error_rad=heading,
                distance_m=distance,
            )
        self._publish(output, self._stamp_now())
        # A running stage in the feedback means a pose drives the goal: none before the first.
        if record is not None and (self._stale_reason or self._last_pose is not None):
            self._send_feedback(record, output, 0.0)

    def _cancel_mission(self) -> None:
        self._mission.cancel()
        self._goal_id = ""
        self._publish(
            MissionOutput(
                rates_hz=np.zeros(3), stage=Stage.IDLE, law="none", mode=self._mission.params.mode
            ),
            self._stamp_now(),
        )

    def _action_step(self, record: _ActionGoal, output: MissionOutput, stamp_s, latency_s):
        record.add_step(stamp_s, output.rates_hz)
        self._send_feedback(record, output, latency_s)
        if output.stage == Stage.HOLD:
            self._end_active(
                "succeed",
                f"HOLD: distance {output.distance_m * 1e6:.3f} um, approach error "
                f"{math.degrees(output.heading_error_rad):.4f} deg",
            )

    def _send_feedback(self, record: _ActionGoal, output: MissionOutput, latency_s: float):
        """Feedback on every stage change, otherwise at most every ``_FEEDBACK_PERIOD_S``."""
        wall_s = time.monotonic()
        stage = int(output.stage)
        if stage == record.feedback_stage and wall_s - record.feedback_wall_s < _FEEDBACK_PERIOD_S:
            return
        record.feedback_stage, record.feedback_wall_s = stage, wall_s
        record.handle.publish_feedback(
            ReachPose.Feedback(
                stage=stage,
                stage_name=Stage(stage).name,
                distance_m=float(output.distance_m),
                heading_error_rad=float(output.heading_error_rad),
                latency_s=float(latency_s),
                fault_reason=str(output.fault_reason),
            )
        )

    def _end_active(self, outcome: str, reason: str) -> None:
        """End the ``reach_pose`` goal pursued (if any) with ``outcome`` and ``reason``."""
        record, self._active = self._active, None
        if record is not None:
            self._end(record, outcome, reason)

    def _end(self, record: _ActionGoal, outcome: str, reason: str) -> None:
        record.outcome = outcome
        result = record.result
        result.reason = reason
        result.final_stage = int(self._mission.stage)
        result.elapsed_s = max(0.0, self._now_s() - record.accepted_s)
        result.effort_rev = record.effort_rev
        if record.goal is not None and self._last_pose is not None:
            position, orientation = self._last_pose
            result.final_position_error_m = float(
                np.linalg.norm(record.goal.position_m - np.array(position))
            )
            result.final_approach_error_rad = float(
                heading_error_rad(quat_to_matrix(orientation), record.goal.approach)
            )
        self.get_logger().info(f"reach_pose goal {record.goal_id} ends ({outcome}): {reason}")
        record.done.set_result(outcome)
        self._wake.trigger()

    def _fault(self, kind: str, reason: str) -> None:
        if kind == "stale":  # repeats while stale: once every few seconds is enough
            self._child_logger(kind).warn(f"{reason}: FAULT, rates zero", throttle_duration_sec=5.0)
        else:
            self._warn(kind, f"{reason}: FAULT, rates zero")
        output = self._mission.fault(reason)
        self._publish(output, self._stamp_now())
        if self._active is not None:
            self._send_feedback(self._active, output, 0.0)

    def _go_stale(self, reason: str) -> None:
        if not self._stale_reason:
            # A new stream will come (maybe with a restarted clock): restart the core so the
            # next pose is taken whatever its stamp; the goal is kept.
            goal = self._mission.goal
            self._mission = Mission(self._mission.params)
            if goal is not None:
                self._mission.set_goal(goal)
            self._gate.restart()
        self._stale_reason = reason
        self._fault("stale", reason)

    def _publish(self, output: MissionOutput, stamp) -> None:
        self._publish_rates(output.rates_hz)
        self._publish_state(output, stamp)

    def _publish_rates(self, rates_hz) -> None:
        if self._rates_bytes is None:
            self._rates_pub.publish(rates_to_msg(rates_hz))
        else:
            self._rates_pub.publish(self._rates_bytes.pack(rates_hz))

    def _publish_state(self, output: MissionOutput, stamp) -> None:
        msg = state_to_msg(output, stamp, self._values["world_frame"])
        msg.goal_id = self._goal_id
        self._state_pub.publish(msg)
        previous, self._published_stage = self._published_stage, output.stage
        if output.stage != previous:
            detail = f": {output.fault_reason}" if output.fault_reason else ""
            logger = self._child_logger("stage")
            if Stage.FAULT in (previous, output.stage):  # may flap with bad input: throttled
                self._child_logger("stage_fault").info(
                    f"stage {output.stage.name}{detail}", throttle_duration_sec=_LOG_PERIOD_S
                )
            else:
                logger.info(f"stage {output.stage.name}")


def main(args=None) -> int:
    return run_node(ControllerNode, "controller", args)


if __name__ == "__main__":
    sys.exit(main())
