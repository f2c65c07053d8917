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
- service ``cancel`` (std_srvs/srv/Trigger): drop the goal, zero rates, IDLE.

Safety. Bad input never reaches the core and never stops the node: a non-finite pose, a zero
quaternion, a wrong frame, a stamp not newer than the last good one, a stamp more than
``max_future_s`` ahead of the node clock, a goal outside the ``workspace_min_m`` /
``workspace_max_m`` box or with a non-finite / zero approach each give a FAULT state with the
reason, zero rates and a throttled warning; the last good goal is kept and the next good pose
carries on (from ALIGN). Watchdog: a timer on the node clock (sim time under
``use_sim_time``) faults "stale pose" with zero rates once no good pose has come for
``pose_timeout_s``; poses coming back recover it. When ``/clock`` stops the node clock stops
too and that timer cannot fire, so a steady-clock fallback does the same after
``wall_pose_timeout_s`` of wall time (0 = off). After a stale period the next pose is taken
whatever its stamp (a restarted simulator starts its clock again at 0).

Threads. On wall time the ``pose`` subscription is served by a thread of its own
(:mod:`helix_ros.dedicated_subscription`) and read from its serialized bytes
(:mod:`helix_ros.cdr`): the pose -> rates path skips the executor's wait-set rebuild and
the message objects. Every callback takes the node's lock, so the pose thread and the
executor never interleave inside the node. On sim time the pose stays on the executor (see
``__init__``).
"""

from __future__ import annotations

import functools
import sys
import threading
import time

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from helix_control.conversions import goal_from_msg, goal_from_pose_msg, state_to_msg
from helix_control.geometry import heading_error_rad
from helix_control.mission import (
    MISSION_PARAMETERS,
    Goal,
    Mission,
    MissionOutput,
    Stage,
    mission_params_from_overrides,
)
from helix_core.parameters import ParamSpec, by_name
from helix_core.rotations import quat_to_matrix
from helix_msgs.msg import ControllerState
from helix_msgs.msg import Goal as GoalMsg
from helix_ros.dedicated_subscription import DedicatedSubscription
from helix_ros.messages import checked_pose, pose_fields_from_bytes, rates_serializer, rates_to_msg
from helix_ros.node_main import run_node
from helix_ros.parameters import checked_changes, declare
from helix_ros.qos import GOAL_POSE_QOS, GOAL_QOS, POSE_QOS, RATES_QOS, STATE_QOS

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
)

_LOG_PERIOD_S = 1.0
_WALL_WATCHDOG_PERIOD_S = 0.1
_GOAL_REJECTED = "goal rejected: "


def _check_node_parameters(values: dict) -> None:
    """What the specs' ranges cannot say: a non-empty frame, an ordered workspace box."""
    if not values["world_frame"].strip():
        raise ValueError("world_frame must not be empty")
    low, high = values["workspace_min_m"], values["workspace_max_m"]
    if not all(a < b for a, b in zip(low, high)):
        raise ValueError(
            f"workspace_min_m {list(low)} must be below workspace_max_m {list(high)} on every axis"
        )


def _serialized(callback):
    """Run a callback under the node's lock: the pose thread and the executor share state."""

    @functools.wraps(callback)
    def locked(self, *args):
        with self._lock:
            return callback(self, *args)

    return locked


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

        self._last_stamp_s: float | None = None
        self._last_pose: tuple[tuple, tuple] | None = None  # position [m], quaternion xyzw
        self._watch_since_s: float | None = None  # node clock, last good pose (or start)
        self._last_pose_wall_s = time.monotonic()
        self._stale = False
        self._published_stage: Stage | None = None
        self._loggers: dict = {}

        self._rates_pub = self.create_publisher(Float64MultiArray, "flagella_rates", RATES_QOS)
        self._rates_bytes = rates_serializer()
        self._state_pub = self.create_publisher(ControllerState, "controller_state", STATE_QOS)
        # The pose -> rates path reads the serialized pose (helix_ros.cdr says why). On
        # wall time it has a thread of its own (helix_ros.dedicated_subscription); on sim
        # time it stays on the executor, which handles a /clock message before the pose that
        # follows it (a pose thread could run ahead of the node clock, and the future-stamp
        # check would refuse good poses).
        self._pose_thread = None
        if self.get_parameter("use_sim_time").value:
            self.create_subscription(PoseStamped, "pose", self.pose_callback, POSE_QOS, raw=True)
        else:
            self._pose_thread = DedicatedSubscription(
                self, PoseStamped, "pose", self.pose_callback, POSE_QOS, raw=True
            )
        self._goal_sub = self.create_subscription(GoalMsg, "goal", self.goal_callback, GOAL_QOS)
        self._goal_pose_sub = self.create_subscription(
            PoseStamped, "goal_pose", self.goal_pose_callback, GOAL_POSE_QOS
        )
        self._cancel_srv = self.create_service(Trigger, "cancel", self.cancel_callback)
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
            f"pose timeout {values['pose_timeout_s']:g} s; waiting for pose and goal"
        )

    @property
    def mission(self) -> Mission:
        """The core (for tests and tools; the node owns it)."""
        return self._mission

    def destroy_node(self) -> None:
        if self._pose_thread is not None:
            self._pose_thread.stop()
        super().destroy_node()

    # -- parameters ------------------------------------------------------------------------

    @_serialized
    def parameters_callback(self, parameters) -> SetParametersResult:
        """Validate a change as a whole (mission parameters by building ``MissionParams``)."""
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
        """One control step for a serialized ``geometry_msgs/PoseStamped``; the rates go out
        before anything else is built."""
        now_s = self._now_s()
        world = self._values["world_frame"]
        try:
            pose = pose_fields_from_bytes(data)
            if pose.frame_id != world:
                raise ValueError(f"pose frame '{pose.frame_id}' is not the world frame '{world}'")
            position, orientation = checked_pose(pose.position, pose.orientation)
            stamp_s = pose.sec + pose.nanosec * 1e-9
            if not self._stale and self._last_stamp_s is not None and stamp_s <= self._last_stamp_s:
                raise ValueError(
                    f"pose stamp out of order: {stamp_s:.9f} s is not after the "
                    f"last good pose's {self._last_stamp_s:.9f} s"
                )
            if now_s > 0.0 and stamp_s - now_s > self._values["max_future_s"]:
                raise ValueError(
                    f"pose stamp {stamp_s - now_s:.3f} s in the future of the "
                    f"node clock (max_future_s {self._values['max_future_s']:g})"
                )
        except ValueError as error:
            self._fault("pose", f"bad pose: {error}")
            return
        if self._stale:
            self._stale = False
            self.get_logger().info("poses are back: leaving FAULT")
        self._last_stamp_s = stamp_s
        self._last_pose = (position, orientation)
        self._watch_since_s = now_s
        self._last_pose_wall_s = time.monotonic()
        output = self._mission.update(stamp_s, position, orientation)
        self._publish_rates(output.rates_hz)
        self._publish_state(output, Time(sec=pose.sec, nanosec=pose.nanosec))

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
        self._mission.cancel()
        self._publish(
            MissionOutput(
                rates_hz=np.zeros(3), stage=Stage.IDLE, law="none", mode=self._mission.params.mode
            ),
            self._stamp_now(),
        )
        response.success = True
        response.message = (
            f"cancelled the goal (was {was.name})" if had_goal else "no goal to cancel"
        )
        self.get_logger().info(response.message)
        return response

    @_serialized
    def watchdog_callback(self) -> None:
        now_s = self._now_s()
        if now_s <= 0.0:
            return  # sim time not started yet
        if self._watch_since_s is None or now_s < self._watch_since_s:
            self._watch_since_s = now_s  # first tick, or the clock went back (sim restarted)
            return
        silent_s = now_s - self._watch_since_s
        if silent_s > self._values["pose_timeout_s"]:
            self._go_stale(
                f"stale pose: no good pose for {silent_s:.3f} s "
                f"(pose_timeout_s {self._values['pose_timeout_s']:g})"
            )

    @_serialized
    def wall_watchdog_callback(self) -> None:
        timeout = self._values["wall_pose_timeout_s"]
        silent_s = time.monotonic() - self._last_pose_wall_s
        if timeout > 0.0 and silent_s > timeout:
            self._go_stale(
                f"stale pose: no good pose for {silent_s:.3f} s of wall time "
                f"(wall_pose_timeout_s {timeout:g}; is /clock running?)"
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

    def _check_frame(self, what: str, frame_id: str) -> None:
        world = self._values["world_frame"]
        if frame_id != world:
            raise ValueError(f"{what} frame '{frame_id}' is not the world frame '{world}'")

    def _receive_goal(self, source: str, msg, to_goal) -> None:
        """Check ``msg``'s frame, convert it with ``to_goal``, then :meth:`_accept_goal`."""
        try:
            self._check_frame(source, msg.header.frame_id)
            goal = to_goal(msg)
        except ValueError as error:
            self._fault("goal", f"{_GOAL_REJECTED}{error}")
            return
        self._accept_goal(goal, source)

    def _accept_goal(self, goal: Goal, source: str) -> None:
        low, high = self._values["workspace_min_m"], self._values["workspace_max_m"]
        position = goal.position_m
        if not all(a <= p <= b for a, p, b in zip(low, position, high)):
            self._fault(
                "goal",
                f"{_GOAL_REJECTED}position {position.tolist()} m is outside "
                f"the workspace {list(low)} .. {list(high)} m",
            )
            return
        self._mission.set_goal(goal)
        self.get_logger().info(
            f"new goal from {source}: position {np.round(position * 1e3, 6).tolist()} mm, "
            f"approach {np.round(goal.approach, 6).tolist()}"
        )
        distance, heading = 0.0, 0.0
        if self._last_pose is not None:
            delta = position - np.array(self._last_pose[0])
            distance = float(np.linalg.norm(delta))
            if distance > 0.0:
                heading = heading_error_rad(quat_to_matrix(self._last_pose[1]), delta)
        # Zero rates until the next pose drives the new mission; the state says it started.
        self._publish(
            MissionOutput(
                rates_hz=np.zeros(3),
                stage=self._mission.stage,
                law="none",
                mode=self._mission.params.mode,
                heading_error_rad=heading,
                distance_m=distance,
            ),
            self._stamp_now(),
        )

    def _fault(self, kind: str, reason: str) -> None:
        if kind == "stale":  # repeats while stale: once every few seconds is enough
            self._child_logger(kind).warn(f"{reason}: FAULT, rates zero", throttle_duration_sec=5.0)
        else:
            self._warn(kind, f"{reason}: FAULT, rates zero")
        self._publish(self._mission.fault(reason), self._stamp_now())

    def _go_stale(self, reason: str) -> None:
        if not self._stale:
            self._stale = True
            # A new stream will come (maybe with a restarted clock): restart the core so the
            # next pose is taken whatever its stamp; the goal is kept.
            goal = self._mission.goal
            self._mission = Mission(self._mission.params)
            if goal is not None:
                self._mission.set_goal(goal)
            self._last_stamp_s = None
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
        self._state_pub.publish(state_to_msg(output, stamp, self._values["world_frame"]))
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
