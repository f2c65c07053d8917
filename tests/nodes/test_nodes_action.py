"""The controller's ``reach_pose`` action in-process: ids, accept / reject with the reason,
feedback, result, cancel, preemption by a newer action or topic goal; each bad goal followed
by a good one."""

from __future__ import annotations

import math
import uuid

import numpy as np
import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy")
from action_msgs.msg import GoalStatus  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402

from helix_control.conversions import goal_to_msg  # noqa: E402
from helix_control.mission import Goal, MissionParams, Stage  # noqa: E402
from helix_msgs.action import ReachPose  # noqa: E402
from helix_ros.messages import rates_from_msg  # noqa: E402
from support.controller_rig import FIG6_GOAL, rig_for  # noqa: E402

HERE_GOAL = Goal((0.0, 0.0, 0.0), (1.0, 0.0, 0.0))  # at the pose and facing it: HOLD at once


def _request(goal: Goal = FIG6_GOAL, frame: str = "world", **changes) -> ReachPose.Goal:
    msg = goal_to_msg(goal, frame)
    request = ReachPose.Goal(
        header=msg.header,
        position=msg.position,
        approach=msg.approach,
        position_tolerance_m=msg.position_tolerance_m,
        angle_tolerance_rad=msg.angle_tolerance_rad,
    )
    for path, value in changes.items():
        head, _, last = path.rpartition(".")
        setattr(getattr(request, head) if head else request, last, value)
    return request


class ActionRig:
    """A controller rig plus an action client on the probe."""

    def __init__(self, rig):
        self.rig = rig
        self.client = ActionClient(rig.probe, ReachPose, "reach_pose")
        self.feedback: list = []
        assert rig.spin_until(self.client.server_is_ready, 10.0)

    def send(self, request):
        future = self.client.send_goal_async(request, feedback_callback=self.feedback.append)
        assert self.rig.spin_until(future.done)
        return future.result()

    def result(self, handle):
        future = handle.get_result_async()
        assert self.rig.spin_until(future.done)
        return future.result()

    def states_with_goal(self, goal_id: str) -> list:
        return [s for s in self.rig.states if s.goal_id == goal_id]


@pytest.fixture
def arig(ros_context):
    with rig_for(ros_context) as rig:
        yield ActionRig(rig)


def _id(handle) -> str:
    return str(uuid.UUID(bytes=bytes(handle.goal_id.uuid)))


def test_goal_reaches_hold_with_feedback_result_and_its_id_in_the_state(arig):
    arig.rig.pose()
    handle = arig.send(_request(HERE_GOAL))
    assert handle.accepted
    goal_id = _id(handle)
    assert arig.rig.spin_until(lambda: arig.states_with_goal(goal_id))
    for _ in range(MissionParams().hold_confirm_frames):  # HOLD is confirmed on this many
        arig.rig.pose()
    response = arig.result(handle)
    assert response.status == GoalStatus.STATUS_SUCCEEDED
    result = response.result
    assert result.reason.startswith("HOLD") and result.final_stage == Stage.HOLD
    assert result.final_position_error_m == pytest.approx(0.0, abs=1e-12)
    assert result.final_approach_error_rad == pytest.approx(0.0, abs=1e-9)
    assert arig.rig.states[-1].stage == Stage.HOLD and arig.rig.states[-1].goal_id == goal_id
    assert arig.rig.spin_until(lambda: any(f.feedback.stage == Stage.HOLD for f in arig.feedback))
    assert all(_id(f) == goal_id for f in arig.feedback)


def test_a_flying_goal_gives_feedback_with_distance_heading_and_latency(arig):
    arig.rig.pose()
    handle = arig.send(_request())
    assert handle.accepted
    for _ in range(3):
        arig.rig.pose()
    assert arig.rig.spin_until(lambda: any(f.feedback.stage == Stage.ALIGN for f in arig.feedback))
    feedback = [f.feedback for f in arig.feedback if f.feedback.stage == Stage.ALIGN][-1]
    assert feedback.stage_name == "ALIGN"
    assert feedback.distance_m == pytest.approx(math.dist((0, 0, 0), FIG6_GOAL.position_m))
    assert 0.0 < feedback.heading_error_rad <= math.pi
    assert math.isfinite(feedback.latency_s)


def test_no_running_feedback_before_a_pose_drives_the_goal(arig):
    """A controller without a pose yet (just started) accepts the goal but says nothing
    running about it until a pose comes: a client (the ``goal`` command) takes a running
    stage as "started" and a FAULT after it as the mission's end."""
    handle = arig.send(_request())  # no pose so far
    assert handle.accepted
    assert arig.rig.spin_until(lambda: arig.states_with_goal(_id(handle)))
    assert arig.feedback == []
    arig.rig.pose()
    assert arig.rig.spin_until(lambda: arig.feedback)
    assert [f.feedback.stage for f in arig.feedback] == [Stage.ALIGN]


def test_a_goal_taken_while_poses_are_stale_stays_fault_until_a_pose_comes(ros_context):
    with rig_for(ros_context, pose_timeout_s=0.2) as rig:
        arig = ActionRig(rig)
        rig.pose()
        assert rig.spin_until(lambda: rig.states[-1].fault_reason.startswith("stale pose"), 5.0)
        handle = arig.send(_request())
        assert handle.accepted
        assert rig.spin_until(lambda: arig.states_with_goal(_id(handle)))
        state = arig.states_with_goal(_id(handle))[0]
        assert state.stage == Stage.FAULT and state.fault_reason.startswith("stale pose")
        assert np.all(rates_from_msg(rig.rates[-1]) == 0.0)
        assert rig.spin_until(lambda: arig.feedback)
        assert all(f.feedback.stage == Stage.FAULT for f in arig.feedback)
        assert rig.pose(stamp_s=0.5).stage == Stage.ALIGN  # a new stream drives the goal
        assert rig.spin_until(lambda: arig.feedback[-1].feedback.stage == Stage.ALIGN)


BAD_REQUESTS = {
    "outside-workspace": (dict(**{"position.x": 0.5}), "outside the workspace"),
    "wrong-frame": (dict(**{"header.frame_id": "map"}), "frame 'map' is not the world frame"),
    "zero-approach": (
        {"approach.x": 0.0, "approach.y": 0.0, "approach.z": 0.0},
        "approach vector is zero",
    ),
    "approach-norm-overflows": (
        {"approach.x": 1e300, "approach.y": 0.0, "approach.z": 0.0},
        "goal approach norm is not finite",
    ),
    "nan-position": ({"position.y": math.nan}, "goal position is not finite"),
    "negative-tolerance": ({"position_tolerance_m": -1.0}, "position_tolerance_m"),
}


@pytest.mark.parametrize("case", BAD_REQUESTS, ids=list(BAD_REQUESTS))
def test_a_bad_goal_is_rejected_with_the_reason_then_a_good_one_is_accepted(arig, case):
    changes, reason = BAD_REQUESTS[case]
    arig.rig.pose()
    first = arig.send(_request(Goal((0.0, 0.01, 0.0), (1.0, 0.0, 0.0))))
    assert first.accepted
    first_id = _id(first)
    handle = arig.send(_request(**changes))
    assert not handle.accepted
    assert arig.rig.spin_until(
        lambda: arig.rig.states[-1].fault_reason.startswith("goal rejected: ")
    )
    state = arig.rig.states[-1]
    assert state.stage == Stage.FAULT and reason in state.fault_reason
    assert np.all(rates_from_msg(arig.rig.rates[-1]) == 0.0)
    assert state.goal_id == first_id  # the last good goal is kept
    np.testing.assert_allclose(arig.rig.controller.mission.goal.position_m, (0.0, 0.01, 0.0))
    assert arig.rig.pose().stage == Stage.ALIGN
    good = arig.send(_request())
    assert good.accepted
    assert arig.rig.spin_until(lambda: arig.rig.states[-1].goal_id == _id(good))


def test_cancel_ends_the_goal_canceled_idle_with_zero_rates(arig):
    arig.rig.pose()
    handle = arig.send(_request())
    assert arig.rig.pose().stage == Stage.ALIGN
    future = handle.cancel_goal_async()
    assert arig.rig.spin_until(future.done)
    assert len(future.result().goals_canceling) == 1
    response = arig.result(handle)
    assert response.status == GoalStatus.STATUS_CANCELED
    assert "canceled" in response.result.reason
    assert arig.rig.states[-1].stage == Stage.IDLE and arig.rig.states[-1].goal_id == ""
    assert np.all(rates_from_msg(arig.rig.rates[-1]) == 0.0)
    assert arig.rig.pose().stage == Stage.IDLE
    again = arig.send(_request())  # a good goal after the cancel flies again
    assert again.accepted and arig.rig.pose().stage == Stage.ALIGN


def test_a_newer_goal_preempts_the_older_which_ends_aborted_with_the_reason(arig):
    arig.rig.pose()
    older = arig.send(_request())
    newer = arig.send(_request(Goal((0.0, 0.01, 0.0), (0.0, 1.0, 0.0))))
    response = arig.result(older)
    assert response.status == GoalStatus.STATUS_ABORTED
    assert response.result.reason == f"preempted by goal {_id(newer)} from reach_pose"
    # a topic goal preempts the action goal too; it gets an id of its own
    state = arig.rig.goal(FIG6_GOAL)
    response = arig.result(newer)
    assert response.status == GoalStatus.STATUS_ABORTED
    assert response.result.reason == f"preempted by goal {state.goal_id} from goal"
    assert str(uuid.UUID(state.goal_id)) == state.goal_id
    assert arig.rig.pose().goal_id == state.goal_id


def test_topic_goals_get_ids_and_the_cancel_service_aborts_an_action_goal(arig):
    first = arig.rig.goal(FIG6_GOAL)
    second = arig.rig.goal(Goal((0.0, 0.01, 0.0), (1.0, 0.0, 0.0)))
    assert first.goal_id and second.goal_id and first.goal_id != second.goal_id
    handle = arig.send(_request())
    from std_srvs.srv import Trigger

    client = arig.rig.probe.create_client(Trigger, "cancel")
    assert arig.rig.spin_until(client.service_is_ready)
    future = client.call_async(Trigger.Request())
    assert arig.rig.spin_until(future.done) and future.result().success
    response = arig.result(handle)
    assert response.status == GoalStatus.STATUS_ABORTED
    assert response.result.reason == "cancelled by the cancel service"


def test_the_goal_taken_is_republished_latched_on_active_goal_whatever_its_source(arig):
    from helix_msgs.msg import Goal as GoalMsg
    from helix_ros.qos import GOAL_QOS

    taken = arig.rig.probe.listen(GoalMsg, "active_goal", GOAL_QOS)
    arig.rig.pose()
    arig.rig.goal(FIG6_GOAL)  # topic
    assert arig.rig.spin_until(lambda: len(taken) == 1)
    np.testing.assert_allclose(
        [taken[0].position.x, taken[0].position.y, taken[0].position.z], FIG6_GOAL.position_m
    )
    assert not arig.send(_request(**{"position.x": 0.5})).accepted  # refused: not taken
    handle = arig.send(_request(Goal((0.0, 0.01, 0.0), (1.0, 0.0, 0.0))))  # action
    assert handle.accepted
    assert arig.rig.spin_until(lambda: len(taken) == 2)
    assert taken[1].header.frame_id == "world" and taken[1].position.y == 0.01
    assert len(taken) == 2
