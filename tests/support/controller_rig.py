"""The controller node in-process with a probe that feeds it poses and goals (for the node
tests): ``Rig`` records every controller_state and flagella_rates message."""

from __future__ import annotations

import contextlib

import numpy as np
from geometry_msgs.msg import PoseStamped
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from helix_control.conversions import goal_to_msg
from helix_control.mission import Goal, Stage
from helix_msgs.msg import ControllerState
from helix_msgs.msg import Goal as GoalMsg
from helix_ros.messages import pose_to_msg, s_to_stamp
from helix_ros.qos import GOAL_POSE_QOS, GOAL_QOS, POSE_QOS, RATES_QOS, STATE_QOS
from support.probe import Probe, spinning
from support.ros import spin_until

IDENTITY = (0.0, 0.0, 0.0, 1.0)
FIG6_GOAL = Goal((-0.010, -0.015, 0.020), (4 / 9, 7 / 9, -4 / 9))


def make_controller(context, **overrides):
    from helix_control.controller_node import ControllerNode

    return ControllerNode(
        context=context,
        parameter_overrides=[Parameter(name, value=value) for name, value in overrides.items()],
    )


class Rig:
    """A controller and a probe that feeds it poses and goals and records what it says."""

    def __init__(self, executor, probe, controller):
        self.executor, self.probe, self.controller = executor, probe, controller
        self.states = probe.listen(ControllerState, "controller_state", STATE_QOS)
        self.rates = probe.listen(Float64MultiArray, "flagella_rates", RATES_QOS)
        self.pose_pub = probe.publisher(PoseStamped, "pose", POSE_QOS)
        self.goal_pub = probe.publisher(GoalMsg, "goal", GOAL_QOS)
        self.goal_pose_pub = probe.publisher(PoseStamped, "goal_pose", GOAL_POSE_QOS)
        self.t_s = 1.0
        self.position = np.zeros(3)
        self.orientation = np.array(IDENTITY)
        assert spin_until(
            executor,
            lambda: (
                self.pose_pub.get_subscription_count() > 0
                and self.goal_pub.get_subscription_count() > 0
                and self.goal_pose_pub.get_subscription_count() > 0
                and probe.count_publishers("/helix/controller_state") > 0
                and probe.count_publishers("/helix/flagella_rates") > 0
            ),
            10.0,
        )

    def spin_until(self, predicate, timeout_s=5.0) -> bool:
        return spin_until(self.executor, predicate, timeout_s)

    def pose_msg(self, position=None, orientation=None, stamp_s=None, frame="world"):
        msg = PoseStamped()
        msg.header.frame_id = frame
        if stamp_s is None:
            self.t_s += 0.01
            stamp_s = self.t_s
        msg.header.stamp = s_to_stamp(stamp_s)
        msg.pose = pose_to_msg(
            self.position if position is None else position,
            self.orientation if orientation is None else orientation,
        )
        return msg

    def send(self, publisher, msg):
        """Publish and spin until the controller has answered this message with a state (and
        its rates); return that state."""
        states, rates = len(self.states), len(self.rates)
        if isinstance(msg, PoseStamped) and publisher is self.pose_pub:

            def answers(state):
                if state.stage != Stage.FAULT:
                    return state.header.stamp == msg.header.stamp
                return state.fault_reason.startswith("bad pose")
        else:

            def answers(state):
                return (state.stage == Stage.ALIGN and state.law == "none") or (
                    state.stage == Stage.FAULT and state.fault_reason.startswith("goal rejected")
                )

        publisher.publish(msg)
        found = []

        def answered():
            found[:] = [state for state in self.states[states:] if answers(state)]
            # rates and state go out in pairs: equal counts mean rates[-1] is states[-1]'s
            return bool(found) and len(self.rates) - rates >= len(self.states) - states

        assert self.spin_until(answered), "no answer on controller_state / flagella_rates"
        return found[-1]

    def pose(self, **kwargs):
        return self.send(self.pose_pub, self.pose_msg(**kwargs))

    def goal(self, goal=FIG6_GOAL, frame="world"):
        return self.send(self.goal_pub, goal_to_msg(goal, frame))

    def goal_raw(self, msg):
        return self.send(self.goal_pub, msg)


@contextlib.contextmanager
def rig_for(context, **overrides):
    """A :class:`Rig` around a new controller (watchdogs out of the way by default: the
    tests pause between poses while discovery runs)."""
    overrides = {"pose_timeout_s": 30.0, "wall_pose_timeout_s": 0.0, **overrides}
    controller = make_controller(context, **overrides)
    probe = Probe(context)
    with spinning(context, controller, probe) as executor:
        yield Rig(executor, probe, controller)
