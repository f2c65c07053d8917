"""The controller node in-process: rates that turn the nose toward the goal, every bad input
one by one (then a good message handled normally), the watchdogs, parameters, latched goal."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from helix_control.conversions import goal_to_msg  # noqa: E402
from helix_control.geometry import heading_error_rad  # noqa: E402
from helix_control.mission import Goal, Stage  # noqa: E402
from helix_msgs.msg import Goal as GoalMsg  # noqa: E402
from helix_ros.messages import pose_to_msg, rates_from_msg, s_to_stamp  # noqa: E402
from helix_ros.qos import CLOCK_QOS, GOAL_QOS  # noqa: E402
from helix_sim.params import SimConfig  # noqa: E402
from helix_sim.plant import Plant  # noqa: E402
from support.controller_rig import FIG6_GOAL, IDENTITY, Rig, make_controller, rig_for  # noqa: E402
from support.parameters import assert_refused  # noqa: E402
from support.probe import Probe, spinning  # noqa: E402


@pytest.fixture
def rig(ros_context):
    with rig_for(ros_context) as rig:
        yield rig


@pytest.mark.parametrize(
    "goal_position",
    [
        (0.0, 0.01, 0.0),
        (0.0, -0.01, 0.0),
        (0.0, 0.0, 0.01),
        (0.0, 0.0, -0.01),
        (-0.01, 0.002, 0.001),
        (-0.010, -0.015, 0.020),
    ],
    ids=["left", "right", "up", "down", "behind", "fig6"],
)
def test_rates_turn_the_nose_toward_the_goal(rig, goal_position):
    rig.pose()
    state = rig.goal(Goal(goal_position, (1.0, 0.0, 0.0)))
    assert state.stage == Stage.ALIGN
    state = rig.pose()
    assert state.stage == Stage.ALIGN and state.law in ("p", "fuzzy_pi")
    rates = rates_from_msg(rig.rates[-1])
    assert abs(rates.sum()) < 1e-9 * max(1.0, abs(rates).max()), "ALIGN is a pure rotation"
    # What the plant does with these rates: the heading error to the goal shrinks.
    plant = Plant(SimConfig())
    direction = np.asarray(goal_position)
    before = heading_error_rad(plant.rotation, direction)
    assert state.heading_error_rad == pytest.approx(before, abs=1e-9)
    plant.step(rates, 0.02)
    assert heading_error_rad(plant.rotation, direction) < before - 1e-4


def test_a_best_effort_localizer_is_answered(rig):
    """A camera driver publishing ``SensorDataQoS`` (best effort) matches the controller's pose
    subscription (REP 2003; a reliable subscription would match no such publisher): its
    poses are answered. Best effort drops what it sends before the match, hence the repeats."""
    camera = rig.probe.create_publisher(PoseStamped, "pose", qos_profile_sensor_data)
    sent = set()

    def answered() -> bool:
        msg = rig.pose_msg()
        sent.add((msg.header.stamp.sec, msg.header.stamp.nanosec))
        camera.publish(msg)
        return any(
            (state.header.stamp.sec, state.header.stamp.nanosec) in sent for state in rig.states
        )

    assert rig.spin_until(answered, timeout_s=20.0), "no pose of the best-effort publisher answered"
    assert [state.stage for state in rig.states] == [Stage.IDLE] * len(rig.states)


def test_a_late_started_controller_receives_the_latched_goal(ros_context):
    probe = Probe(ros_context)
    goal_pub = probe.publisher(GoalMsg, "goal", GOAL_QOS)
    goal_pub.publish(goal_to_msg(FIG6_GOAL, "world"))
    controller = make_controller(ros_context, pose_timeout_s=30.0, wall_pose_timeout_s=0.0)
    with spinning(ros_context, controller, probe) as executor:
        rig = Rig(executor, probe, controller)
        assert rig.spin_until(lambda: controller.mission.goal is not None)
        state = rig.pose()
    assert state.stage == Stage.ALIGN
    assert state.distance_m == pytest.approx(math.dist((0, 0, 0), FIG6_GOAL.position_m))
    assert np.abs(rates_from_msg(rig.rates[-1])).max() > 1.0


def test_goal_pose_uses_the_orientations_x_axis_as_approach(rig):
    msg = PoseStamped()
    msg.header.frame_id = "world"
    half = math.radians(90.0) / 2  # yaw 90 degrees: body +X along world +Y
    msg.pose = pose_to_msg((0.001, 0.002, 0.003), (0.0, 0.0, math.sin(half), math.cos(half)))
    state = rig.send(rig.goal_pose_pub, msg)
    assert state.stage == Stage.ALIGN
    goal = rig.controller.mission.goal
    np.testing.assert_allclose(goal.position_m, (0.001, 0.002, 0.003))
    np.testing.assert_allclose(goal.approach, (0.0, 1.0, 0.0), atol=1e-12)


def _bad_goal(**changes):
    msg = goal_to_msg(FIG6_GOAL, "world")
    for path, value in changes.items():
        target = msg
        *head, last = path.split(".")
        for part in head:
            target = getattr(target, part)
        setattr(target, last, value)
    return msg


BAD_POSES = {
    "nan-position": (dict(position=(math.nan, 0.0, 0.0)), "position is not finite"),
    "inf-position": (dict(position=(0.0, -math.inf, 0.0)), "position is not finite"),
    "nan-orientation": (dict(orientation=(0.0, math.nan, 0.0, 1.0)), "orientation is not"),
    "zero-quaternion": (dict(orientation=(0.0, 0.0, 0.0, 0.0)), "zero norm"),
    "wrong-frame": (dict(frame="map"), "frame 'map' is not the world frame 'world'"),
    "empty-frame": (dict(frame=""), "frame '' is not the world frame"),
    "same-stamp": ("same", "out of order"),
    "older-stamp": ("older", "out of order"),
    "future-stamp": ("future", "in the future"),
    "far-outside-workspace": (dict(position=(1e10, 0.0, 0.0)), "outside the workspace"),
    "just-outside-margin": (dict(position=(0.0, 0.0, -0.0601)), "outside the workspace"),
    "position-norm-overflows": (dict(position=(1e300, 1e300, 0.0)), "position norm is not finite"),
    "quaternion-norm-overflows": (
        dict(orientation=(1e300, 0.0, 0.0, 0.0)),
        "orientation quaternion norm is not finite",
    ),
}


@pytest.mark.parametrize("case", BAD_POSES, ids=list(BAD_POSES))
def test_bad_pose_faults_with_the_reason_then_the_next_good_pose_works(rig, case):
    change, reason = BAD_POSES[case]
    rig.goal()
    rig.pose()
    good = rig.pose()
    assert good.stage == Stage.ALIGN
    if change == "same":
        kwargs = dict(stamp_s=rig.t_s)
    elif change == "older":
        kwargs = dict(stamp_s=rig.t_s - 0.5)
    elif change == "future":
        kwargs = dict(stamp_s=time.time() + 100.0)
    else:
        kwargs = change
    state = rig.pose(**kwargs)
    assert state.stage == Stage.FAULT
    assert reason in state.fault_reason and state.fault_reason.startswith("bad pose")
    assert np.all(rates_from_msg(rig.rates[-1]) == 0.0)
    assert rig.controller.context.ok()
    after = rig.pose()
    assert after.stage == Stage.ALIGN and after.fault_reason == ""
    assert after.distance_m == pytest.approx(good.distance_m)
    assert np.abs(rates_from_msg(rig.rates[-1])).max() > 1.0


BAD_GOALS = {
    "nan-position": (_bad_goal(**{"position.x": math.nan}), "goal position is not finite"),
    "inf-position": (_bad_goal(**{"position.z": math.inf}), "goal position is not finite"),
    "nan-approach": (_bad_goal(**{"approach.y": math.nan}), "goal approach is not finite"),
    "zero-approach": (
        _bad_goal(**{"approach.x": 0.0, "approach.y": 0.0, "approach.z": 0.0}),
        "approach vector is zero",
    ),
    "wrong-frame": (_bad_goal(**{"header.frame_id": "map"}), "frame 'map' is not the world"),
    "outside-workspace": (_bad_goal(**{"position.x": 0.5}), "outside the workspace"),
    "negative-tolerance": (_bad_goal(position_tolerance_m=-1.0), "position_tolerance_m"),
    "nan-tolerance": (_bad_goal(angle_tolerance_rad=math.nan), "angle_tolerance_rad"),
    "approach-norm-overflows": (
        _bad_goal(**{"approach.x": 1e300, "approach.y": 0.0, "approach.z": 0.0}),
        "goal approach norm is not finite",
    ),
    "position-norm-overflows": (
        _bad_goal(**{"position.x": 1e300, "position.y": 1e300}),
        "goal position norm is not finite",
    ),
    "far-outside-workspace": (_bad_goal(**{"position.y": 1e10}), "outside the workspace"),
}


@pytest.mark.parametrize("case", BAD_GOALS, ids=list(BAD_GOALS))
def test_bad_goal_faults_keeps_the_last_good_goal_then_works(rig, case):
    msg, reason = BAD_GOALS[case]
    rig.pose()
    rig.goal(Goal((0.0, 0.01, 0.0), (1.0, 0.0, 0.0)))
    good = rig.pose()
    state = rig.goal_raw(msg)
    assert state.stage == Stage.FAULT
    assert state.fault_reason.startswith("goal rejected: ") and reason in state.fault_reason
    assert np.all(rates_from_msg(rig.rates[-1]) == 0.0)
    after = rig.pose()
    assert after.stage == Stage.ALIGN
    assert after.distance_m == pytest.approx(good.distance_m)  # still the last good goal
    np.testing.assert_allclose(rig.controller.mission.goal.position_m, (0.0, 0.01, 0.0))
    state = rig.goal()  # and a good goal is taken normally
    assert state.stage == Stage.ALIGN
    np.testing.assert_allclose(rig.controller.mission.goal.position_m, FIG6_GOAL.position_m)


def test_bad_goal_pose_faults(rig):
    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.pose = pose_to_msg((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0))
    state = rig.send(rig.goal_pose_pub, msg)
    assert state.stage == Stage.FAULT and "zero norm" in state.fault_reason
    msg.pose = pose_to_msg((0.0, 0.0, 0.01), IDENTITY)
    assert rig.send(rig.goal_pose_pub, msg).stage == Stage.ALIGN


def test_cancel_service_goes_idle_with_zero_rates(rig):
    rig.goal()
    assert rig.pose().stage == Stage.ALIGN
    client = rig.probe.create_client(Trigger, "cancel")
    assert rig.spin_until(client.service_is_ready)
    future = client.call_async(Trigger.Request())
    assert rig.spin_until(future.done)
    assert future.result().success and "ALIGN" in future.result().message
    assert rig.states[-1].stage == Stage.IDLE
    assert np.all(rates_from_msg(rig.rates[-1]) == 0.0)
    assert rig.pose().stage == Stage.IDLE


def test_watchdog_faults_on_stale_pose_and_recovers(ros_context):
    controller = make_controller(ros_context, pose_timeout_s=0.2)
    probe = Probe(ros_context)
    with spinning(ros_context, controller, probe) as executor:
        rig = Rig(executor, probe, controller)
        rig.goal()
        assert rig.pose().stage == Stage.ALIGN
        assert rig.spin_until(lambda: rig.states[-1].stage == Stage.FAULT, 5.0)
        assert "stale pose" in rig.states[-1].fault_reason
        assert rig.spin_until(lambda: np.all(rates_from_msg(rig.rates[-1]) == 0.0))
        # A new stream (say a restarted simulator, its clock back at zero) is taken.
        state = rig.pose(stamp_s=0.5)
        assert state.stage == Stage.ALIGN
        assert np.abs(rates_from_msg(rig.rates[-1])).max() > 1.0


def test_sim_time_watchdog_and_wall_clock_fallback(ros_context):
    controller = make_controller(
        ros_context, use_sim_time=True, pose_timeout_s=0.2, wall_pose_timeout_s=0.5
    )
    probe = Probe(ros_context)
    clock_pub = probe.publisher(Clock, "/clock", CLOCK_QOS)
    with spinning(ros_context, controller, probe) as executor:
        rig = Rig(executor, probe, controller)
        assert rig.spin_until(lambda: clock_pub.get_subscription_count() > 0)
        sim_s = [10.0]

        def tick(step_s=0.01):
            sim_s[0] += step_s
            clock_pub.publish(Clock(clock=s_to_stamp(sim_s[0])))

        tick()
        assert rig.spin_until(lambda: controller.get_clock().now().nanoseconds > 0)
        rig.goal()
        state = rig.pose(stamp_s=sim_s[0])
        assert state.stage == Stage.ALIGN
        # Sim time runs on without poses: the node-clock watchdog fires.
        assert rig.spin_until(lambda: (tick(), rig.states[-1].stage == Stage.FAULT)[1], 5.0)
        assert "stale pose" in rig.states[-1].fault_reason
        assert "wall time" not in rig.states[-1].fault_reason
        tick()
        assert rig.pose(stamp_s=sim_s[0]).stage == Stage.ALIGN
        # Now /clock stops as well: only the wall-clock fallback can see it.
        assert rig.spin_until(lambda: rig.states[-1].stage == Stage.FAULT, 5.0)
        assert "wall time" in rig.states[-1].fault_reason
        assert rig.spin_until(lambda: np.all(rates_from_msg(rig.rates[-1]) == 0.0))
        tick()
        assert rig.pose(stamp_s=sim_s[0]).stage == Stage.ALIGN


@pytest.mark.parametrize(
    "name, value, reason",
    [
        ("law", "pid", "law must be one of"),
        ("mode", 3, "Wrong parameter type, expected 'Type.STRING' got 'Type.INTEGER'"),
        ("p_gain", -1.0, "Parameter p_gain out of range Min: 0.0, Max: 10000.0"),
        ("p_gain", 0.0, "p_gain must be in (0, 10000] Hz, got 0.0"),
        ("p_gain", 60, "Wrong parameter type, expected 'Type.DOUBLE' got 'Type.INTEGER'"),
        ("p_gain", math.nan, "Parameter p_gain out of range"),
        ("align_threshold_rad", 2.0, "Parameter align_threshold_rad out of range"),
        ("realign_angle_rad", 0.1, "realign_angle_rad must exceed align_threshold_rad"),
        ("omega_max_hz", "fast", "Wrong parameter type, expected 'Type.DOUBLE'"),
        ("pose_timeout_s", 0.0, "pose_timeout_s must be in (0, 60] s, got 0.0"),
        ("wall_pose_timeout_s", -1.0, "Parameter wall_pose_timeout_s out of range"),
        ("workspace_min_m", [0.0, 0.0, 1.0], "must be below workspace_max_m"),
        ("workspace_max_m", [1.0, 1.0], "workspace_max_m must be 3 numbers"),
        ("workspace_max_m", [1.0, 1.0, 5.0], r"workspace_max_m[2] must be in [-1, 1] m"),
        ("world_frame", "", "world_frame must not be empty"),
    ],
)
def test_invalid_parameters_are_refused_with_a_reason(ros_context, name, value, reason):
    controller = make_controller(ros_context)
    try:
        assert_refused(controller, name, value, reason)
    finally:
        controller.destroy_node()


@pytest.mark.parametrize("use_sim_time", [False, True])
def test_use_sim_time_is_fixed_at_start_and_the_pose_path_reads_the_node_clock(
    ros_context, use_sim_time
):
    """It chose the pose path (a thread of its own on wall time, the executor on sim time),
    so a change is refused and the clock stays as it was; the pose path's time is the node
    clock's (the system clock, read directly, without sim time)."""
    controller = make_controller(ros_context, use_sim_time=use_sim_time)
    try:
        [result] = controller.set_parameters([Parameter("use_sim_time", value=not use_sim_time)])
        assert not result.successful and "fixed at start" in result.reason
        assert controller.get_parameter("use_sim_time").value is use_sim_time
        assert controller.get_clock().ros_time_is_active is use_sim_time
        assert (controller._pose_thread is None) is use_sim_time
        before = controller.get_clock().now().nanoseconds * 1e-9
        pose_now_s = controller._pose_now_s()
        after = controller.get_clock().now().nanoseconds * 1e-9
        assert before <= pose_now_s <= after
        [same] = controller.set_parameters([Parameter("use_sim_time", value=use_sim_time)])
        assert same.successful
    finally:
        controller.destroy_node()


def test_valid_parameter_changes_reach_the_mission(ros_context):
    controller = make_controller(ros_context)
    try:
        results = controller.set_parameters(
            [
                Parameter("law", value="p"),
                Parameter("p_gain", value=80.0),
                Parameter("pose_timeout_s", value=0.5),
            ]
        )
        assert all(r.successful for r in results)
        assert controller.mission.params.law == "p"
        assert controller.mission.params.p_gain == 80.0
    finally:
        controller.destroy_node()


def test_shipped_yaml_loads(ros_context):
    from helix_control.controller_node import ControllerNode
    from support.nodes_doc import CONTROLLER_YAML

    controller = ControllerNode(
        context=ros_context,
        cli_args=["--ros-args", "--params-file", str(CONTROLLER_YAML), "-p", "law:=fuzzy_pi"],
    )
    try:
        assert controller.mission.params.law == "fuzzy_pi"
        assert controller.mission.params.position_tolerance_m == 5e-6
        assert controller.get_parameter("world_frame").value == "world"
    finally:
        controller.destroy_node()


def test_invalid_parameter_file_stops_start_up_with_the_reason(ros_context, tmp_path):
    from helix_control.controller_node import ControllerNode

    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    law: pid\n")
    with pytest.raises(ValueError, match="law must be one of"):
        ControllerNode(context=ros_context, cli_args=["--ros-args", "--params-file", str(bad)])


def test_descriptors_show_static_types_and_ranges(ros_context):
    """What `ros2 param describe /helix/controller p_gain` shows comes from the spec."""
    from rcl_interfaces.msg import ParameterType

    controller = make_controller(ros_context)
    try:
        gain, law, box = controller.describe_parameters(["p_gain", "law", "workspace_min_m"])
        assert gain.type == ParameterType.PARAMETER_DOUBLE and not gain.dynamic_typing
        [span] = gain.floating_point_range
        assert (span.from_value, span.to_value) == (0.0, 1e4)
        assert "[Hz]" in gain.description and "(0, 10000]" in gain.description
        assert law.type == ParameterType.PARAMETER_STRING
        assert "one of p, pi, fuzzy_pi, proposed" in law.additional_constraints
        assert box.type == ParameterType.PARAMETER_DOUBLE_ARRAY
        assert box.additional_constraints == "[-1, 1] (each element)"
    finally:
        controller.destroy_node()
