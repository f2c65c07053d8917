"""The simulator node in-process: rates move the pose as the plant says; bad input; services."""

from __future__ import annotations

import contextlib
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytestmark = pytest.mark.ros

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from helix_ros.messages import pose_from_msg, rates_to_msg, stamp_to_s  # noqa: E402
from helix_ros.qos import CLOCK_QOS, POSE_QOS, RATES_QOS  # noqa: E402
from helix_sim.params import SimConfig  # noqa: E402
from helix_sim.plant import Plant  # noqa: E402
from support.parameters import assert_refused  # noqa: E402
from support.probe import Probe, spinning  # noqa: E402
from support.ros import spin_until  # noqa: E402

EVERY_POSE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE
)


def _simulator(context, **overrides):
    from helix_sim.simulator_node import SimulatorNode

    overrides.setdefault("real_time_factor", 4.0)
    overrides.setdefault("tick_rate_hz", 250.0)
    return SimulatorNode(
        context=context,
        parameter_overrides=[Parameter(name, value=value) for name, value in overrides.items()],
    )


def _position(msg) -> np.ndarray:
    return pose_from_msg(msg.pose)[0]


def _send_rates(executor, probe, rates, sim):
    publisher = probe.publisher(Float64MultiArray, "flagella_rates", RATES_QOS)
    assert spin_until(executor, lambda: publisher.get_subscription_count() > 0, 5.0)
    msg = rates if isinstance(rates, Float64MultiArray) else rates_to_msg(rates)
    publisher.publish(msg)


def _still(poses, count=3) -> bool:
    """The last ``count`` poses have one position (the robot is not moving)."""
    if len(poses) < count:
        return False
    tail = [_position(p) for p in poses[-count:]]
    return all(np.array_equal(tail[0], p) for p in tail[1:])


def test_rates_move_the_pose_exactly_as_the_plant_says(ros_context):
    sim = _simulator(ros_context, rates_timeout_s=0.0)
    probe = Probe(ros_context)
    # Every pose: a late tick on a loaded machine publishes a burst of them (up to 0.1 s of
    # wall time x the factor), more than the graph's keep-last-5 queue holds.
    poses = probe.listen(PoseStamped, "pose", EVERY_POSE_QOS)
    rates = np.array([12.0, 10.0, 6.0])
    with spinning(ros_context, sim, probe) as executor:
        assert spin_until(executor, lambda: len(poses) >= 2, 10.0)
        _send_rates(executor, probe, rates, sim)
        assert spin_until(executor, lambda: len(poses) >= 3 and not _still(poses, 2), 10.0)
        start = len(poses) - 1
        assert spin_until(executor, lambda: len(poses) >= start + 20, 10.0)
    first, last = poses[start], poses[-1]
    assert first.header.frame_id == "world"
    dt = stamp_to_s(last.header.stamp) - stamp_to_s(first.header.stamp)
    assert dt > 0.1
    reference = Plant(SimConfig())
    reference.reset(*pose_from_msg(first.pose))
    reference.step(rates, dt)
    position, orientation = pose_from_msg(last.pose)
    assert_allclose(position, reference.position_m, atol=1e-12)
    assert_allclose(abs(orientation @ reference.orientation_xyzw), 1.0, atol=1e-9)
    # Stamps advance by the pose period of sim time.
    steps = np.diff([stamp_to_s(p.header.stamp) for p in poses[start:]])
    assert_allclose(steps, 0.01, atol=1e-6)


@pytest.mark.parametrize(
    "bad",
    [
        [math.nan, 1.0, 1.0],
        [1.0, math.inf, 1.0],
        [10.0, 10.0],
        [10.0, 10.0, 10.0, 10.0],
    ],
    ids=["nan", "inf", "two-values", "four-values"],
)
def test_bad_rates_stop_the_helices_and_good_rates_restart_them(ros_context, bad):
    sim = _simulator(ros_context, rates_timeout_s=0.0)
    probe = Probe(ros_context)
    poses = probe.listen(PoseStamped, "pose", POSE_QOS)
    with spinning(ros_context, sim, probe) as executor:
        _send_rates(executor, probe, [10.0, 10.0, 10.0], sim)
        assert spin_until(executor, lambda: len(poses) > 3 and not _still(poses), 10.0)
        _send_rates(executor, probe, Float64MultiArray(data=bad), sim)
        assert spin_until(executor, lambda: _still(poses, 4), 10.0), "bad rates must stop it"
        assert_allclose(sim.plant.rates_hz, 0.0)
        _send_rates(executor, probe, [10.0, 10.0, 10.0], sim)
        assert spin_until(executor, lambda: not _still(poses, 2), 10.0), "good rates move it"


def test_stale_rates_go_to_zero(ros_context):
    sim = _simulator(ros_context, rates_timeout_s=0.2)
    probe = Probe(ros_context)
    poses = probe.listen(PoseStamped, "pose", POSE_QOS)
    with spinning(ros_context, sim, probe) as executor:
        _send_rates(executor, probe, [10.0, 10.0, 10.0], sim)
        assert spin_until(executor, lambda: len(poses) > 3 and not _still(poses), 10.0)
        moving_at = stamp_to_s(poses[-1].header.stamp)
        assert spin_until(executor, lambda: _still(poses, 5), 10.0)
    stopped_at = stamp_to_s(poses[-5].header.stamp)
    assert stopped_at - moving_at < 0.2 + 0.05  # no rates for rates_timeout_s of sim time


def test_clock_and_pose_stamps_are_sim_time_and_increase(ros_context):
    sim = _simulator(ros_context, real_time_factor=8.0)
    probe = Probe(ros_context)
    clocks = probe.listen(Clock, "/clock", CLOCK_QOS)
    poses = probe.listen(PoseStamped, "pose", POSE_QOS)
    with spinning(ros_context, sim, probe) as executor:
        assert spin_until(executor, lambda: len(poses) >= 30 and len(clocks) >= 30, 10.0)
    clock_s = [stamp_to_s(c.clock) for c in clocks]
    assert all(b > a for a, b in zip(clock_s, clock_s[1:]))
    stamps = [stamp_to_s(p.header.stamp) for p in poses]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    assert stamps[-1] <= sim.sim_time_s


def test_latency_shows_as_old_stamps_and_truth_is_published(ros_context):
    sim = _simulator(ros_context, latency_s=0.05, rates_timeout_s=0.0)
    probe = Probe(ros_context)
    poses = probe.listen(PoseStamped, "pose", POSE_QOS)
    truths = probe.listen(PoseStamped, "pose_truth", POSE_QOS)
    with spinning(ros_context, sim, probe) as executor:
        _send_rates(executor, probe, [10.0, 10.0, 10.0], sim)
        assert spin_until(executor, lambda: len(truths) >= 30 and len(poses) >= 30, 10.0)
    truth_by_stamp = {round(stamp_to_s(t.header.stamp), 6): t for t in truths}
    matched = 0
    for pose in poses[-10:]:
        truth = truth_by_stamp.get(round(stamp_to_s(pose.header.stamp), 6))
        if truth is not None:
            matched += 1
            assert_allclose(_position(pose), _position(truth), atol=1e-15)
    assert matched >= 5
    lag = stamp_to_s(truths[-1].header.stamp) - stamp_to_s(poses[-1].header.stamp)
    assert lag == pytest.approx(0.05, abs=1e-6)


def test_no_truth_topic_traffic_without_noise(ros_context):
    sim = _simulator(ros_context)
    probe = Probe(ros_context)
    poses = probe.listen(PoseStamped, "pose", POSE_QOS)
    truths = probe.listen(PoseStamped, "pose_truth", POSE_QOS)
    with spinning(ros_context, sim, probe) as executor:
        assert spin_until(executor, lambda: len(poses) >= 20, 10.0)
    assert truths == []


@contextlib.contextmanager
def _moving_simulator(context):
    """A simulator whose helices turn (10 Hz each), its poses, and ``call(reset_request)``."""
    from helix_msgs.srv import ResetPose

    sim = _simulator(context, rates_timeout_s=0.0)
    probe = Probe(context)
    poses = probe.listen(PoseStamped, "pose", POSE_QOS)
    client = probe.create_client(ResetPose, "reset")
    with spinning(context, sim, probe) as executor:

        def call(request):
            assert spin_until(executor, client.service_is_ready, 5.0)
            future = client.call_async(request)
            assert spin_until(executor, future.done, 5.0)
            return future.result()

        _send_rates(executor, probe, [10.0, 10.0, 10.0], sim)
        assert spin_until(executor, lambda: len(poses) > 3 and not _still(poses), 10.0)
        yield sim, poses, call, executor


def test_reset_service(ros_context):
    from helix_msgs.srv import ResetPose
    from helix_ros.messages import pose_to_msg

    with _moving_simulator(ros_context) as (sim, poses, call, executor):
        target = np.array([0.001, -0.002, 0.003])
        q = np.array([0.0, 0.0, math.sin(0.3), math.cos(0.3)])
        response = call(ResetPose.Request(use_initial_pose=False, pose=pose_to_msg(target, q)))
        assert response.success, response.message
        # Reset stops the helices, so the robot stays at the given pose.
        # poses sent before the reset may still be in flight: wait for the new pose
        assert spin_until(
            executor,
            lambda: np.allclose(_position(poses[-1]), target, rtol=0.0, atol=1e-15),
            5.0,
        )
        assert_allclose(abs(pose_from_msg(poses[-1].pose)[1] @ q), 1.0, atol=1e-12)
        stamps = [stamp_to_s(p.header.stamp) for p in poses]
        assert all(b > a for a, b in zip(stamps, stamps[1:])), "sim time never goes back"
        for bad in (
            pose_to_msg([math.nan, 0, 0], [0, 0, 0, 1]),
            pose_to_msg([0, 0, 0], [0, 0, 0, 0]),
        ):
            response = call(ResetPose.Request(use_initial_pose=False, pose=bad))
            assert not response.success and "refused" in response.message
        response = call(ResetPose.Request(use_initial_pose=True))
        assert response.success
        # poses sent before the reset may still be in flight: wait for the new pose
        assert spin_until(
            executor,
            lambda: np.allclose(_position(poses[-1]), 0.0, rtol=0.0, atol=1e-15),
            5.0,
        )


@pytest.mark.parametrize(
    "name, value, reason",
    [
        ("pose_rate_hz", -1.0, "Parameter pose_rate_hz out of range"),
        ("pose_rate_hz", 0.0, "pose_rate_hz must be in (0, 10000] Hz"),
        ("pose_rate_hz", math.nan, "Parameter pose_rate_hz out of range"),
        ("pose_rate_hz", 5000.0, "must not exceed integration_rate_hz"),
        ("real_time_factor", "fast", "Wrong parameter type, expected 'Type.DOUBLE'"),
        ("real_time_factor", 1e6, "Parameter real_time_factor out of range"),
        ("latency_s", 1e9, "Parameter latency_s out of range"),
        ("c1", -1.0, "Parameter c1 out of range"),
        ("flow_mps", [0.0, 1.0], "flow_mps must be 3 numbers"),
        ("flow_mps", [0.0, math.inf, 0.0], "flow_mps[1] must be in [-0.1, 0.1] m/s, got inf"),
        ("thrust_efficiency", [1.0, -1.0, 1.0], "thrust_efficiency[1] must be in [0, 2]"),
        ("model", "quantum", "model must be one of"),
        ("seed", -3, "Parameter seed out of range"),
        ("seed", 1.5, "Wrong parameter type, expected 'Type.INTEGER'"),
        ("printed_yaw_sign", 1, "Wrong parameter type, expected 'Type.BOOL'"),
        ("initial_orientation_xyzw", [0.0, 0.0, 0.0, 0.0], "non-zero"),
        ("world_frame", " ", "world_frame"),
    ],
)
def test_invalid_parameters_are_refused_with_a_reason(ros_context, name, value, reason):
    sim = _simulator(ros_context)
    try:
        assert_refused(sim, name, value, reason)
    finally:
        sim.destroy_node()


def test_valid_parameter_changes_apply(ros_context):
    sim = _simulator(ros_context)
    try:
        results = sim.set_parameters(
            [Parameter("c1", value=0.03), Parameter("flow_mps", value=[0.0, 1e-6, 0.0])]
        )
        assert all(r.successful for r in results)
        assert sim.plant.config.plant.c1 == 0.03
        assert sim.plant.config.disturbance.flow_mps == (0.0, 1e-6, 0.0)
        [result] = sim.set_parameters([Parameter("real_time_factor", value=2.0)])
        assert result.successful
    finally:
        sim.destroy_node()


def test_shipped_yaml_loads_and_remaps_apply(ros_context):
    from helix_sim.simulator_node import SimulatorNode
    from support.nodes_doc import SIM_YAML

    sim = SimulatorNode(
        context=ros_context,
        cli_args=[
            "--ros-args",
            "--params-file",
            str(SIM_YAML),
            "-p",
            "pose_rate_hz:=50.0",
            "-r",
            "__ns:=/robot2",
        ],
    )
    try:
        assert sim.get_fully_qualified_name() == "/robot2/simulator"
        assert sim.get_parameter("pose_rate_hz").value == 50
        assert sim.get_parameter("c1").value == pytest.approx(0.0213)
        assert list(sim.get_parameter("flow_mps").value) == [0.0, 0.0, 0.0]
    finally:
        sim.destroy_node()


def test_invalid_parameter_file_stops_start_up_with_the_reason(ros_context, tmp_path):
    from helix_sim.simulator_node import SimulatorNode

    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    thrust_efficiency: [1.0, 1.0]\n")
    with pytest.raises(ValueError, match="thrust_efficiency must be 3 numbers"):
        SimulatorNode(context=ros_context, cli_args=["--ros-args", "--params-file", str(bad)])


@pytest.mark.parametrize(
    "position, orientation, reason",
    [
        ((1e300, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), "position [1e+300, 0.0, 0.0] m is not within"),
        ((0.0, 0.5, 0.0), (0.0, 0.0, 0.0, 1.0), "reset_position_limit_m"),
        ((0.0, 0.0, 0.0), (1e300, 0.0, 0.0, 0.0), "orientation must have a finite, non-zero norm"),
        ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), "orientation must have a finite, non-zero norm"),
        ((math.nan, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), "is not within"),
    ],
    ids=["position-1e300", "outside-limit", "quaternion-1e300", "zero-quaternion", "nan"],
)
def test_a_refused_reset_changes_nothing_then_a_good_one_works(
    ros_context, position, orientation, reason
):
    from helix_msgs.srv import ResetPose
    from helix_ros.messages import pose_to_msg

    with _moving_simulator(ros_context) as (sim, poses, call, executor):
        plant, sim_time_s = sim.plant, sim.sim_time_s
        request = ResetPose.Request(use_initial_pose=False, pose=pose_to_msg(position, orientation))
        response = call(request)
        assert not response.success
        assert response.message.startswith("reset refused: ") and reason in response.message
        assert sim.plant is plant and sim.sim_time_s >= sim_time_s  # no new plant, no rewind
        n = len(poses)
        assert spin_until(executor, lambda: len(poses) > n + 2, 5.0)  # poses go on, moving
        assert not _still(poses)
        assert all(np.all(np.isfinite(_position(p))) for p in poses)
        target = (0.001, 0.0, -0.002)
        response = call(
            ResetPose.Request(
                use_initial_pose=False, pose=pose_to_msg(target, (0.0, 0.0, 0.0, 1.0))
            )
        )
        assert response.success, response.message
        assert sim.plant is not plant and sim.sim_time_s >= sim_time_s
        # poses sent before the reset may still be in flight: wait for the new pose
        assert spin_until(
            executor,
            lambda: np.allclose(_position(poses[-1]), target, rtol=0.0, atol=1e-15),
            5.0,
        )


def test_lockstep_a_late_answer_acts_but_does_not_shift_the_loop(ros_context):
    """In lockstep every pose's steps use the answer stamped with that pose. An answer that
    misses the lockstep timeout acts when it comes but releases no later pose (taking it as
    the next pose's answer would run the rest of the mission one period behind)."""
    from helix_msgs.msg import ControllerState
    from helix_ros.qos import STATE_QOS

    sim = _simulator(ros_context, lockstep=True, lockstep_timeout_s=0.05, rates_timeout_s=0.0)
    probe = Probe(ros_context)
    states = probe.publisher(ControllerState, "controller_state", STATE_QOS)
    rates_pub = probe.publisher(Float64MultiArray, "flagella_rates", RATES_QOS)
    steps: list[tuple[float, float]] = []  # (sim time at the step's start, helix 1 rate [Hz])
    plant_step = sim.plant.step

    def recording_step(rates, dt_s):
        steps.append((sim.sim_time_s, float(rates[0])))
        plant_step(rates, dt_s)

    sim.plant.step = recording_step
    stamps: list[float] = []  # of the poses answered in order, index = pose number
    late = 20  # the pose whose answer comes only with the next pose's
    held: list[ControllerState] = []

    def answer(msg: PoseStamped) -> None:
        if states.get_subscription_count() == 0:
            return  # count the poses from when the simulator can hear the answers
        index = len(stamps)
        stamps.append(stamp_to_s(msg.header.stamp))
        state = ControllerState()
        state.header.stamp = msg.header.stamp
        state.rates_hz = [0.1 * index] * 3
        if index == late:
            held.append(state)
            return
        for queued in [*held, state]:  # as a controller sends them: rates, then state
            rates_pub.publish(rates_to_msg(queued.rates_hz))
            states.publish(queued)
        held.clear()

    probe.create_subscription(PoseStamped, "pose", answer, POSE_QOS)
    with spinning(ros_context, sim, probe) as executor:
        assert spin_until(executor, lambda: len(stamps) >= late + 12, 20.0)

    def rates_between(k: int) -> set[float]:
        """The helix 1 rates [Hz] of the steps from pose ``k`` to pose ``k + 1``."""
        return {round(r, 9) for t, r in steps if stamps[k] - 1e-9 <= t < stamps[k + 1] - 1e-9}

    assert rates_between(late) == {round(0.1 * (late - 1), 9)}  # held on after the timeout
    for k in [*range(late - 8, late), *range(late + 1, late + 10)]:
        assert rates_between(k) == {round(0.1 * k, 9)}, k


def test_each_frame_goes_out_at_its_release_time_not_at_the_next_pose_time(ros_context):
    """33 ms of latency at 100 Hz: every pose is published 33 ms (to the 1 ms integration
    step) after its stamp, as the sensor model releases it headless, not at the next 10 ms
    pose time (40 ms)."""
    sim = _simulator(ros_context, latency_s=0.033, rates_timeout_s=0.0)
    probe = Probe(ros_context)
    poses = probe.listen(PoseStamped, "pose", EVERY_POSE_QOS)
    truths = probe.listen(PoseStamped, "pose_truth", EVERY_POSE_QOS)
    with spinning(ros_context, sim, probe) as executor:
        assert spin_until(executor, lambda: len(truths) >= 30 and len(poses) >= 30, 10.0)
    lags = [stamp_to_s(t.header.stamp) - stamp_to_s(p.header.stamp) for p, t in zip(poses, truths)]
    assert_allclose(lags, 0.033, atol=1e-6)
    stamps = np.diff([stamp_to_s(p.header.stamp) for p in poses])
    assert_allclose(stamps, 0.01, atol=1e-6)
