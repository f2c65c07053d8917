"""The controller behind a camera-like localizer, over DDS: the Fig. 6 mission and an outage.

Four OS processes, the installed executables, in /helix on the test's own domain, sim time:

- ``simulator`` with its sensor model off, so its ``pose`` is the truth, at half real time;
- ``camera_standin`` watching that truth (``-r pose_truth:=pose``) and publishing
  ``camera/pose`` at 30 Hz with 2 um / 2 mrad noise, 20-50 ms latency (sim time) and 5 %
  dropped frames;
- ``controller`` fed from the camera (``-r pose:=camera/pose``) with its shipped defaults
  (gains, tolerances, the estimator); only ``pose_timeout_s`` is raised, see below;
- the ``goal`` command with ``--wait``.

The test listens to the truth, the camera, the rates and the controller state. It asserts
HOLD with the true errors within 10 um and 0.1 deg, five missions in a row (the simulator's
``reset`` puts the robot back at the start; the controller keeps its goal and flies it
again), then switches the camera off (its outage parameters) and asserts FAULT "stale pose"
with zero rates within ``pose_timeout_s`` plus a margin, and a new HOLD once frames return.
The figures it measures go to the log (``-s`` or ``-rA`` shows them) and into docs/localizer.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from camera_headless import FIG6_APPROACH, FIG6_POSITION_M, ISSUE_APPROACH_DEG, ISSUE_POSITION_M

from helix_bringup.graph import GraphOptions, graph_nodes, node_command
from support.processes import Child, executable, running
from support.ros import spin_until

pytestmark = [pytest.mark.ros, pytest.mark.graph]

# Half real time: the watchdog (sim time) must not trip on a CPU stall of a loaded 2-core
# machine. At 2x real time it did (0.28 s without a frame mid-mission); at 1x, beside two busy
# loops, in 1 of 14 runs (0.55 s of sim time without a good pose in mission 1). At 0.5x a
# stall of 1 s of wall time is 0.5 s of sim time.
REAL_TIME_FACTOR = 0.5
# The simulator's tick at 250 Hz (no 1 kHz /clock: less load on every sim-time node). The
# camera's releases and the watchdog move in /clock steps (at most 10 ms of sim time), so the
# latency seen is 20-60 ms.
TICK_RATE_HZ = 250.0
CAMERA = {
    "pose_rate_hz": 30.0,
    "position_noise_m": 2e-6,
    "angle_noise_rad": 0.002,
    "latency_s": 0.035,
    "latency_jitter_s": 0.015,
    "frame_drop_probability": 0.05,
    "seed": 1,
}
# Twice the controller's default (0.25 s): on the 2-core CI machine a process of the graph
# once stalled long enough (0.28 s without a frame) to fault the mission at the default.
POSE_TIMEOUT_S = 0.5
WATCHDOG_PERIOD_S = 0.05  # min(0.05, pose_timeout_s / 4)
FAULT_MARGIN_S = 0.25  # sim time, for message delivery and /clock steps
OUTAGE_S = 1.5
OUTAGE_LEAD_S = 0.2
HOLD_FOR_S = 1.0
# What every mission behind the camera must end within, true errors: issue 13's 10 um and
# 0.1 deg. Headless behind this camera 2 of 7000 missions end beyond 0.1 deg with the shipped
# defaults (0.1031 and 0.1026 deg), i.e. 0.14 % of five-mission runs:
# `python tests/localizer/camera_headless.py --seeds 7000 --jobs 2`. The report line prints
# each mission's figure.
POSITION_TOLERANCE_M = ISSUE_POSITION_M
APPROACH_TOLERANCE_RAD = math.radians(ISSUE_APPROACH_DEG)
MISSIONS = 5
HOLD, FAULT = 4, 5


def _ros_args(*pairs, remaps=()):
    args = ["--ros-args", "-r", "__ns:=/helix", "-p", "use_sim_time:=true"]
    for remap in remaps:
        args += ["-r", remap]
    for name, value in pairs:
        args += ["-p", f"{name}:={value}"]
    return args


def _commands():
    """Simulator and controller from the graph spec (the controller with its shipped gains and
    tolerances, its pose remapped onto the camera), the camera stand-in beside them."""
    options = GraphOptions(
        real_time_factor=REAL_TIME_FACTOR,
        extra={
            "simulator": {"tick_rate_hz": TICK_RATE_HZ},  # it owns the clock
            "controller": {"pose_timeout_s": POSE_TIMEOUT_S},
        },
    )
    simulator, controller = graph_nodes(options)
    camera = [
        executable("helix_sim", "camera_standin"),
        *_ros_args(*CAMERA.items(), remaps=["pose_truth:=pose"]),
    ]
    return (
        node_command(simulator),
        camera,
        node_command(controller, ("-r", "pose:=camera/pose")),
    )


class Recorder:
    """Messages with the probe's sim time at receipt."""

    def __init__(self, node):
        from geometry_msgs.msg import PoseStamped
        from std_msgs.msg import Float64MultiArray

        from helix_msgs.msg import ControllerState
        from helix_ros.qos import POSE_QOS, RATES_QOS, STATE_QOS

        self.node = node
        self.truth, self.frames, self.states, self.rates = [], [], [], []
        node.create_subscription(PoseStamped, "pose", self._into(self.truth), POSE_QOS)
        node.create_subscription(PoseStamped, "camera/pose", self._into(self.frames), POSE_QOS)
        node.create_subscription(
            ControllerState, "controller_state", self._into(self.states), STATE_QOS
        )
        node.create_subscription(
            Float64MultiArray, "flagella_rates", self._into(self.rates), RATES_QOS
        )

    def _into(self, store):
        def callback(msg):
            now_s = self.node.get_clock().now().nanoseconds * 1e-9
            if now_s > 0.0:  # before the first /clock the probe's sim time reads 0
                store.append((now_s, msg))

        return callback

    def stage_held_for(self, stage: int, duration_s: float, after_s: float = -math.inf) -> bool:
        """The latest states are all ``stage`` for ``duration_s`` (state stamps, sim time)."""
        if not self.states or self.states[-1][1].stage != stage:
            return False
        last = _stamp(self.states[-1][1])
        for _, msg in reversed(self.states):
            if msg.stage != stage or _stamp(msg) < after_s:
                return False
            if last - _stamp(msg) >= duration_s:
                return True
        return False


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def _true_errors(truth_msg):
    from helix_control.geometry import heading_error_rad
    from helix_core.rotations import quat_to_matrix
    from helix_ros.messages import pose_from_msg

    position, orientation = pose_from_msg(truth_msg)
    distance = float(np.linalg.norm(position - np.array(FIG6_POSITION_M)))
    return distance, heading_error_rad(quat_to_matrix(orientation), np.array(FIG6_APPROACH))


def _check_mission(recorder, report, number: int, after_s: float) -> None:
    """The mission that started after ``after_s`` (sim time) is in HOLD within the true
    tolerances; one report line with its time and errors."""
    position_error_m, approach_error_rad = _true_errors(recorder.truth[-1][1])
    states = [msg for _, msg in recorder.states if _stamp(msg) >= after_s]
    start = next(_stamp(m) for m in states if m.stage_name == "ALIGN")
    first_hold = next(_stamp(m) for m in states if m.stage == HOLD and _stamp(m) > start)
    stages = [m.stage_name for m in states]
    changes = sum(a != b for a, b in zip(stages, stages[1:]))
    report.append(
        f"mission {number}: HOLD {first_hold - start:.2f} s (sim) after ALIGN, "
        f"{changes} stage changes; true errors after {HOLD_FOR_S:g} s of "
        f"HOLD: position {position_error_m * 1e6:.2f} um, approach "
        f"{math.degrees(approach_error_rad):.3f} deg"
    )
    assert position_error_m < POSITION_TOLERANCE_M, report
    assert approach_error_rad < APPROACH_TOLERANCE_RAD, report


def _reset_simulator(node, executor) -> None:
    from helix_msgs.srv import ResetPose

    client = node.create_client(ResetPose, "reset")
    try:
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(ResetPose.Request(use_initial_pose=True))
        assert spin_until(executor, future.done, 10.0)
        assert future.result().success, future.result().message
    finally:
        node.destroy_client(client)


def _start_outage(node, executor) -> tuple[float, int]:
    """Set an outage of OUTAGE_S starting OUTAGE_LEAD_S after the probe's clock; returns its
    start [s, sim time] and how many calls it took. The stand-in refuses a start at or before
    a frame it has already published (a loaded stand-in can get the call that late); then try
    a later start, with twice the lead each time."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(node, "/helix/camera_standin")
    assert client.wait_for_services(timeout_sec=10.0)
    reasons = []
    for attempt in range(5):
        start = node.get_clock().now().nanoseconds * 1e-9 + OUTAGE_LEAD_S * 2**attempt
        values = {"outage_start_s": start, "outage_duration_s": OUTAGE_S}
        future = client.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        assert spin_until(executor, future.done, 10.0)
        results = future.result().results
        if all(r.successful for r in results):
            return start, attempt + 1
        # The service sets the two one after the other: the start passes, the window may not.
        reasons += [r.reason for r in results if not r.successful]
        assert all("choose a later outage_start_s" in r for r in reasons), reasons
    raise AssertionError(f"the camera refused every outage start: {reasons}")


def test_fig6_mission_and_outage_behind_a_camera_like_localizer(ros_context, ros_env, capsys):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    node = Node(
        "localizer_probe",
        namespace="/helix",
        context=ros_context,
        parameter_overrides=[Parameter("use_sim_time", value=True)],
    )
    recorder = Recorder(node)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    report = []
    goal_child = None
    try:
        with running(*_commands(), env=ros_env) as children:

            def alive():
                return all(child.poll() is None for child in children)

            def logs():
                return "\n".join(f"--- {c.command[0]}\n{c.output()[-3000:]}" for c in children)

            assert spin_until(
                executor,
                lambda: not alive() or (recorder.frames and recorder.states and recorder.truth),
                60.0,
            ), logs()
            assert alive(), logs()

            # -- the mission ---------------------------------------------------------------
            goal_child = Child(
                [
                    executable("helix_control", "goal"),
                    "--position",
                    *map(repr, FIG6_POSITION_M),
                    "--approach",
                    *map(repr, FIG6_APPROACH),
                    "--wait",
                    "--use-sim-time",
                    "--timeout",
                    "120",
                    "--ros-args",
                    "-r",
                    "__ns:=/helix",
                ],
                ros_env,
            )
            assert spin_until(
                executor, lambda: goal_child.poll() is not None or not alive(), 150.0
            ), logs()
            assert goal_child.poll() == 0, goal_child.output() + logs()
            assert spin_until(
                executor, lambda: recorder.stage_held_for(HOLD, HOLD_FOR_S) or not alive(), 60.0
            ), logs()
            _check_mission(recorder, report, 1, after_s=-math.inf)
            for mission in range(2, MISSIONS + 1):
                reset_at = node.get_clock().now().nanoseconds * 1e-9
                _reset_simulator(node, executor)
                assert spin_until(
                    executor,
                    lambda reset_at=reset_at: (
                        (
                            recorder.stage_held_for(HOLD, HOLD_FOR_S, after_s=reset_at)
                            and any(
                                m.stage_name == "ALIGN" and _stamp(m) >= reset_at
                                for _, m in recorder.states
                            )
                        )
                        or not alive()
                    ),
                    120.0,
                ), logs()
                _check_mission(recorder, report, mission, after_s=reset_at)

            # -- what the controller was fed -----------------------------------------------
            frame_stamps = np.array([_stamp(m) for _, m in recorder.frames])
            latencies = np.array([t - _stamp(m) for t, m in recorder.frames])
            truth_stamps = {
                m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in recorder.truth
            }
            assert np.all(np.diff(frame_stamps) > 0), "camera stamps increase"
            assert all(m.header.frame_id == "world" for _, m in recorder.frames)
            first_truth = min(truth_stamps)
            shown = [
                m.header.stamp.sec * 10**9 + m.header.stamp.nanosec in truth_stamps
                for _, m in recorder.frames
                if m.header.stamp.sec * 10**9 + m.header.stamp.nanosec > first_truth
            ]
            assert np.mean(shown) > 0.95, "frames carry the stamps of true poses"
            span_s = frame_stamps[-1] - frame_stamps[0]
            receipts = np.array([t for t, _ in recorder.frames])
            report.append(
                f"camera: {len(frame_stamps)} frames in {span_s:.1f} s (sim): "
                f"{(len(frame_stamps) - 1) / span_s:.1f} Hz received; latency at "
                f"the probe {latencies.min() * 1e3:.0f}/"
                f"{np.median(latencies) * 1e3:.0f}/{latencies.max() * 1e3:.0f} ms "
                "(min/median/max, sim time); longest gap between frames "
                f"{np.diff(receipts).max() * 1e3:.0f} ms"
            )

            # -- a camera outage -------------------------------------------------------------
            frames_before, states_before = len(recorder.frames), len(recorder.states)
            outage_start, calls = _start_outage(node, executor)
            assert spin_until(
                executor,
                lambda: (
                    any(m.stage == FAULT for _, m in recorder.states[states_before:]) or not alive()
                ),
                30.0,
            ), logs()
            fault_index = next(
                i
                for i, (_, m) in enumerate(recorder.states)
                if i >= states_before and m.stage == FAULT
            )
            fault = recorder.states[fault_index][1]
            assert fault.fault_reason.startswith("stale pose"), fault.fault_reason
            assert "pose_timeout_s" in fault.fault_reason, fault.fault_reason  # sim-time one
            assert list(fault.rates_hz) == [0.0, 0.0, 0.0]
            last_receipt, last_frame = max(
                ((t, m) for t, m in recorder.frames if t <= recorder.states[fault_index][0]),
                key=lambda frame: frame[0],
            )
            reaction_s = _stamp(fault) - last_receipt
            since_stamp_s = _stamp(fault) - _stamp(last_frame)
            report.append(
                f"outage (set in {calls} call(s)): last frame (stamped "
                f"{_stamp(last_frame):.3f} s) received at "
                f"{last_receipt:.3f} s, FAULT '{fault.fault_reason}' at "
                f"{_stamp(fault):.3f} s: {reaction_s:.3f} s after the receipt, "
                f"{since_stamp_s:.3f} s after the stamp (pose_timeout_s "
                f"{POSE_TIMEOUT_S:g})"
            )
            # Not early: the controller received the last frame after its stamp, so the FAULT
            # comes at least pose_timeout_s after that stamp (less a /clock step of the
            # controller's clock). The probe's own receipt is no bound here: a loaded probe
            # records it late. Not late: within the watchdog period plus a margin of the
            # probe's receipt, which can only be later than the controller's.
            assert since_stamp_s >= POSE_TIMEOUT_S - 0.02, report
            assert reaction_s <= POSE_TIMEOUT_S + WATCHDOG_PERIOD_S + FAULT_MARGIN_S, report
            late = [
                m
                for _, m in recorder.frames[frames_before:]
                if outage_start <= _stamp(m) < outage_start + OUTAGE_S
            ]
            assert not late, "no frame is stamped inside the outage"

            # Zero rates from the FAULT on until the camera is back.
            fault_receipt = recorder.states[fault_index][0]
            assert spin_until(
                executor,
                lambda: any(_stamp(m) >= outage_start + OUTAGE_S for _, m in recorder.frames),
                30.0,
            ), logs()
            back, first_back = next(
                (t, _stamp(m)) for t, m in recorder.frames if _stamp(m) >= outage_start + OUTAGE_S
            )
            during = [tuple(m.data) for t, m in recorder.rates if fault_receipt <= t < back]

            # -- recovery --------------------------------------------------------------------
            assert spin_until(
                executor,
                lambda: recorder.stage_held_for(HOLD, HOLD_FOR_S, after_s=back) or not alive(),
                60.0,
            ), logs()
            # Zero rates until the camera is back, but for the answers to frames back: the
            # controller can get a frame and answer it before the probe (loaded) gets the
            # same frame (once in a fresh-clone CI run). Every state stamped in the outage is
            # a FAULT with zero rates.
            answers_back = {
                tuple(m.rates_hz) for _, m in recorder.states if _stamp(m) >= first_back
            }
            assert during and all(d == (0.0, 0.0, 0.0) or d in answers_back for d in during)
            inside = [m for _, m in recorder.states if _stamp(fault) <= _stamp(m) < first_back]
            assert inside and all(
                m.stage == FAULT and list(m.rates_hz) == [0.0, 0.0, 0.0] for m in inside
            )
            after = [m for _, m in recorder.states if _stamp(m) >= first_back]
            recovered = next(_stamp(m) for m in after if m.stage == HOLD)
            path = [m.stage_name for m in after if _stamp(m) <= recovered]
            path = [name for i, name in enumerate(path) if i == 0 or name != path[i - 1]]
            position_error_m, approach_error_rad = _true_errors(recorder.truth[-1][1])
            report.append(
                f"recovery: first frame back stamped {first_back:.3f} s, "
                f"{' -> '.join(path)} in {recovered - first_back:.2f} s; "
                f"true errors position "
                f"{position_error_m * 1e6:.2f} um, approach "
                f"{math.degrees(approach_error_rad):.3f} deg"
            )
            assert position_error_m < POSITION_TOLERANCE_M, report
            assert approach_error_rad < APPROACH_TOLERANCE_RAD, report
    finally:
        if goal_child is not None:
            goal_child.stop()
        executor.shutdown()
        node.destroy_node()
        with capsys.disabled():
            for line in report:
                print(f"\n[localizer] {line}", end="")
