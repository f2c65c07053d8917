"""Closed loop over DDS: the graph of helix_bringup.graph (simulator and controller as OS
processes, the installed executables with the shipped parameter files, lockstep, sim time,
faster than real time) and the goal sent by the `goal` command. The Fig. 6 mission must reach
HOLD within the tolerances, on a quiet machine and beside two CPU hogs (marker ``load``).

Made to hold on a loaded machine by design, not by luck:

- lockstep: the simulator holds sim time until the controller answers each pose, with the
  graph's wall timeout (``LOCKSTEP_TIMEOUT_S``; the simulator's own default of 0.1 s was
  exceeded under load, and each late answer puts the loop one pose period further behind);
- every deadline is a bound for a condition, never a measurement;
- a DDS domain reserved across the machine (``support.domains``): another test run's
  simulator in the same domain once fed this controller a pose stamped 0 s;
- the probe records through deep reader queues (``recorder_qos``): a loaded test process is
  late, it does not lose states (a depth-10 queue once lost every ALIGN state).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time

import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.graph]

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import PoseStamped  # noqa: E402

from helix_bringup.graph import GraphOptions, executable_path, graph_nodes, node_command  # noqa: E402
from helix_bringup.monitor import missing_connections  # noqa: E402
from helix_bringup.supervisor import Supervisor  # noqa: E402
from helix_control.geometry import heading_error_rad  # noqa: E402
from helix_control.mission import MissionParams, Stage  # noqa: E402
from helix_core.rotations import quat_to_matrix  # noqa: E402
from helix_msgs.msg import ControllerState  # noqa: E402
from helix_rerun.rerun_bridge_node import recorder_qos  # noqa: E402
from helix_ros.messages import pose_from_msg, stamp_to_s  # noqa: E402
from helix_ros.qos import POSE_QOS, STATE_QOS  # noqa: E402
from support.domains import private_ros  # noqa: E402
from support.probe import Probe, spinning  # noqa: E402
from support.ros import spin_until  # noqa: E402

REAL_TIME_FACTOR = float(os.environ.get("HELIX_TEST_RTF", "8"))
GOAL_POSITION = (-0.010, -0.015, 0.020)
APPROACH = np.array((4.0, 7.0, -4.0)) / 9.0
LOAD_RUNS = 5
HOGS = 2


def fly_fig6(ros_context, ros_env, log_dir):
    """Start the graph, send Fig. 6 with `goal --wait`, stop; what the probe saw and the logs."""
    specs = graph_nodes(GraphOptions(real_time_factor=REAL_TIME_FACTOR, lockstep=True))
    probe = Probe(ros_context)
    poses = probe.listen(PoseStamped, "pose", recorder_qos(POSE_QOS))
    states = probe.listen(ControllerState, "controller_state", recorder_qos(STATE_QOS))
    goal_command = [
        str(executable_path("helix_control", "goal")),
        *("--position", *map(str, GOAL_POSITION), "--approach", "4", "7", "-4"),
        *("--wait", "--timeout", "90", "--use-sim-time"),
    ]
    with Supervisor(ros_env, log_dir) as supervisor, spinning(ros_context, probe) as executor:
        for spec in specs:
            supervisor.start(spec.name, node_command(spec))

        def logs() -> str:
            return "\n".join(f"--- {c.name}\n{c.output()[-3000:]}" for c in supervisor.children)

        # Up when the ROS graph has every endpoint and the controller answers poses.
        assert spin_until(
            executor,
            lambda: (
                not missing_connections(probe, specs) and any(s.stage == Stage.IDLE for s in states)
            ),
            60.0,
        ), f"{missing_connections(probe, specs)}\n{logs()}"
        started = time.monotonic()
        goal = supervisor.start("goal", goal_command)
        done = spin_until(executor, lambda: not goal.alive(), 150.0)
        wall_s = time.monotonic() - started
        assert done, f"goal command still running:\n{logs()}"

        # The command saw HOLD; a loaded probe may not have read that state yet, nor the pose
        # stamped with it (another topic, read in its own order): wait for both (a bound;
        # check_fig6 fails if they never come).
        def hold_and_its_pose_read() -> bool:
            hold = next((s for s in states if s.stage == Stage.HOLD), None)
            return (
                hold is not None
                and bool(poses)
                and stamp_to_s(poses[-1].header.stamp) >= stamp_to_s(hold.header.stamp)
            )

        spin_until(executor, hold_and_its_pose_read, 30.0)
        output, text = goal.output(), logs()
    return goal.returncode, output, text, list(poses), list(states), wall_s


def check_fig6(returncode, output, logs, poses, states, wall_s) -> str:
    """The Fig. 6 assertions; returns the one-line result."""
    assert returncode == 0, f"{output}\n{logs}"
    assert "HOLD" in output and "SWIM" in output  # progress was shown
    assert states[-1].stage == Stage.HOLD, [s.stage_name for s in states[-20:]]
    start = next(s for s in states if s.stage == Stage.ALIGN)
    hold = next(s for s in states if s.stage == Stage.HOLD)
    mission_s = stamp_to_s(hold.header.stamp) - stamp_to_s(start.header.stamp)
    # Independent check from the last pose the simulator published.
    position, orientation = pose_from_msg(poses[-1].pose)
    distance_m = math.dist(position, GOAL_POSITION)
    approach_error_rad = heading_error_rad(quat_to_matrix(orientation), APPROACH)
    params = MissionParams()
    tolerance_m = params.reacquire_factor * params.position_tolerance_m  # HOLD's hysteresis
    assert distance_m <= tolerance_m, logs
    assert approach_error_rad <= params.reacquire_factor * params.angle_tolerance_rad, logs
    assert hold.distance_m <= tolerance_m
    assert hold.heading_error_rad <= params.angle_tolerance_rad
    return (
        f"Fig. 6 over DDS, lockstep, real_time_factor {REAL_TIME_FACTOR:g}: HOLD after "
        f"{mission_s:.2f} s of sim time in {wall_s:.2f} s of wall time (goal command "
        f"included); final distance {distance_m * 1e6:.3f} um, approach "
        f"error {math.degrees(approach_error_rad):.4f} deg"
    )


@pytest.fixture
def private(ros_context):
    """A context and environment on a reserved domain (``support.domains``); ``ros_context``
    only for its skip-or-fail when the build is missing."""
    with private_ros() as (context, env):
        yield context, env


def test_fig6_mission_reaches_hold_over_dds(private, tmp_path):
    print("\n" + check_fig6(*fly_fig6(*private, tmp_path)))


@pytest.mark.load
def test_fig6_mission_reaches_hold_beside_two_cpu_hogs(private, tmp_path):
    hogs = [
        subprocess.Popen([sys.executable, "-c", "while True: pass"], start_new_session=True)
        for _ in range(HOGS)
    ]
    try:
        for run in range(LOAD_RUNS):
            result = fly_fig6(*private, tmp_path / f"run{run}")
            print(f"\nrun {run + 1}/{LOAD_RUNS} beside {HOGS} CPU hogs: {check_fig6(*result)}")
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
