"""ROS side of the bring-up: is the graph connected, and the main job's own node.

:func:`missing_connections` reads the ROS graph (which node has a subscription or a
publisher on which topic), so the main job and the graph tests wait on the graph itself, not
on log lines. :class:`MainJobMonitor` sends the goal and records what the main job reports:
the controller states of the mission, the poses, and the bridge's ``~/status``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from rclpy.parameter import Parameter

from helix_bringup.graph import NodeSpec
from helix_bringup.summary import PoseSample, StateSample
from helix_control.conversions import goal_to_msg
from helix_control.mission import Goal, Stage
from helix_msgs.msg import ControllerState
from helix_msgs.msg import Goal as GoalMsg
from helix_rerun.rerun_bridge_node import STATUS_QOS, recorder_qos
from helix_ros.messages import pose_from_msg, stamp_to_s
from helix_ros.qos import GOAL_QOS, POSE_QOS, POSE_SUBSCRIPTION_QOS, STATE_QOS

_GOAL_REJECTED = "goal rejected"


def missing_connections(node: Node, specs: Sequence[NodeSpec]) -> list[str]:
    """What of the graph ``node`` does not see yet: one line per missing endpoint
    (e.g. ``controller: no subscription on /helix/pose``); empty when all are there."""
    missing = []
    for spec in specs:
        namespace = f"/{spec.namespace}"
        for kind, topics, lookup in (
            ("subscription", spec.subscribes, node.get_subscriptions_info_by_topic),
            ("publisher", spec.publishes, node.get_publishers_info_by_topic),
        ):
            for topic in topics:
                full = f"{namespace}/{topic}"
                if not any(
                    info.node_name == spec.name and info.node_namespace == namespace
                    for info in lookup(full)
                ):
                    missing.append(f"{spec.name}: no {kind} on {full}")
    return missing


def status_values(msg: DiagnosticStatus) -> dict[str, str]:
    """A ``DiagnosticStatus``'s key-value pairs as a dict."""
    return {pair.key: pair.value for pair in msg.values}


@dataclass
class Progress:
    """What the monitor has seen of the mission since the goal was sent."""

    goal_stamp_s: float | None = None
    started: bool = False
    states: list[StateSample] = field(default_factory=list)  # first ALIGN .. HOLD/FAULT
    last_state: StateSample | None = None
    hold: StateSample | None = None
    fault: StateSample | None = None
    rejected: str = ""
    last_pose: PoseSample | None = None
    poses: list[PoseSample] = field(default_factory=list)  # measured, during the mission
    truths: list[PoseSample] = field(default_factory=list)  # true (noisy or late sensor), same

    @property
    def running(self) -> bool:
        """The goal is out and neither HOLD nor FAULT has come."""
        return self.goal_stamp_s is not None and self.hold is None and self.fault is None

    def wants_pose(self, stamp_s: float) -> bool:
        """A pose belongs to the mission: after the goal, up to the HOLD/FAULT stamp (a pose
        may arrive after the state that answered it)."""
        end = self.hold or self.fault
        return self.goal_stamp_s is not None and (end is None or stamp_s <= end.stamp_s)

    bridge: dict[str, str] | None = None  # the last ~/status of the bridge


def _state_sample(msg: ControllerState) -> StateSample:
    return StateSample(
        stamp_to_s(msg.header.stamp),
        int(msg.stage),
        msg.stage_name,
        msg.law,
        float(msg.heading_error_rad),
        float(msg.distance_m),
        float(msg.kp),
        float(msg.ki),
        tuple(float(v) for v in msg.rates_hz),
        msg.fault_reason,
    )


class MainJobMonitor(Node):
    """Sends one goal; records states, poses and the bridge's status (on sim time).

    States and poses come through deep reader queues (``recorder_qos``, like the bridge's):
    on a loaded machine the summary is late, never thinned (a depth-10 queue once lost every
    ALIGN state of a test's probe).
    """

    def __init__(self, namespace: str, goal: Goal, bridge_name: str = "rerun_bridge", **kwargs):
        super().__init__(
            "main_job",
            namespace=namespace,
            parameter_overrides=[Parameter("use_sim_time", value=True)],
            **kwargs,
        )
        self.goal = goal
        self.progress = Progress()
        self._goal_publisher = self.create_publisher(GoalMsg, "goal", GOAL_QOS)
        self.create_subscription(
            ControllerState, "controller_state", self.state_callback, recorder_qos(STATE_QOS)
        )
        self.create_subscription(
            PoseStamped, "pose", self.pose_callback, recorder_qos(POSE_SUBSCRIPTION_QOS)
        )
        self.create_subscription(
            PoseStamped, "pose_truth", self.truth_callback, recorder_qos(POSE_QOS)
        )
        self.create_subscription(
            DiagnosticStatus, f"{bridge_name}/status", self.status_callback, STATUS_QOS
        )

    def now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def send_goal(self) -> None:
        stamp = self.get_clock().now().to_msg()
        self.progress.goal_stamp_s = stamp_to_s(stamp)
        self._goal_publisher.publish(goal_to_msg(self.goal, "world", stamp))

    def state_callback(self, msg: ControllerState) -> None:
        p = self.progress
        sample = _state_sample(msg)
        p.last_state = sample
        if not p.running or p.goal_stamp_s is None:
            return
        if sample.stage == Stage.FAULT and sample.fault_reason.startswith(_GOAL_REJECTED):
            p.rejected = sample.fault_reason
            return
        if not p.started:
            # states from before the goal (IDLE, a stale-pose FAULT at start-up) don't count
            if sample.stage != Stage.ALIGN or sample.stamp_s < p.goal_stamp_s:
                return
            p.started = True
        p.states.append(sample)
        if sample.stage == Stage.HOLD:
            p.hold = sample
        elif sample.stage == Stage.FAULT:
            p.fault = sample

    def _pose_sample(self, msg: PoseStamped) -> PoseSample | None:
        try:
            position, orientation = pose_from_msg(msg)
        except ValueError:
            return None
        return PoseSample(
            stamp_to_s(msg.header.stamp),
            tuple(np.asarray(position, float).tolist()),
            tuple(np.asarray(orientation, float).tolist()),
        )

    def pose_callback(self, msg: PoseStamped) -> None:
        sample = self._pose_sample(msg)
        if sample is not None:
            self.progress.last_pose = sample
            if self.progress.wants_pose(sample.stamp_s):
                self.progress.poses.append(sample)

    def truth_callback(self, msg: PoseStamped) -> None:
        sample = self._pose_sample(msg)
        if sample is not None and self.progress.wants_pose(sample.stamp_s):
            self.progress.truths.append(sample)

    def status_callback(self, msg: DiagnosticStatus) -> None:
        self.progress.bridge = status_values(msg)

    def recorded(self, stage: str, stamp_s: float) -> bool:
        """The bridge has put ``stage`` (stamped ``stamp_s`` or later) into the recording."""
        status = self.progress.bridge or {}
        return (
            status.get("last_stage") == stage
            and int(status.get("last_stage_stamp_ns", "0")) >= round(stamp_s * 1e9) - 1
        )
