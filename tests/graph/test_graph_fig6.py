"""Closed loop over DDS: simulator and controller as separate OS processes (the installed
executables, with the shipped parameter files), the goal sent by the `goal` command, faster
than real time under sim time. The Fig. 6 mission must reach HOLD within the tolerances."""

from __future__ import annotations

import math
import os
import time

import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.graph]

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import PoseStamped  # noqa: E402

from helix_control.geometry import heading_error_rad  # noqa: E402
from helix_control.mission import MissionParams, Stage  # noqa: E402
from helix_core.rotations import quat_to_matrix  # noqa: E402
from helix_msgs.msg import ControllerState  # noqa: E402
from helix_ros.messages import pose_from_msg, stamp_to_s  # noqa: E402
from helix_ros.qos import POSE_QOS, STATE_QOS  # noqa: E402
from support.nodes_doc import CONTROLLER_YAML, SIM_YAML  # noqa: E402
from support.probe import Probe, spinning  # noqa: E402
from support.processes import Child, executable, running  # noqa: E402
from support.ros import spin_until  # noqa: E402

REAL_TIME_FACTOR = float(os.environ.get("HELIX_TEST_RTF", "8"))
GOAL_POSITION = (-0.010, -0.015, 0.020)
APPROACH = np.array((4.0, 7.0, -4.0)) / 9.0


def test_fig6_mission_reaches_hold_over_dds(ros_context, ros_env):
    simulator = [
        executable("helix_sim", "simulator"),
        "--ros-args",
        "--params-file",
        SIM_YAML,
        "-p",
        f"real_time_factor:={REAL_TIME_FACTOR}",
        "-p",
        "lockstep:=true",
    ]
    controller = [
        executable("helix_control", "controller"),
        "--ros-args",
        "--params-file",
        CONTROLLER_YAML,
        "-p",
        "use_sim_time:=true",
    ]
    probe = Probe(ros_context)
    poses = probe.listen(PoseStamped, "pose", POSE_QOS)
    states = probe.listen(ControllerState, "controller_state", STATE_QOS)
    with (
        running(simulator, controller, env=ros_env) as children,
        spinning(ros_context, probe) as executor,
    ):
        # The graph is up when the controller answers the simulator's poses.
        assert spin_until(executor, lambda: any(s.stage == Stage.IDLE for s in states), 30.0), (
            "\n".join(c.output() for c in children)
        )
        started = time.monotonic()
        goal = Child(
            [
                executable("helix_control", "goal"),
                "--position",
                *map(str, GOAL_POSITION),
                "--approach",
                "4",
                "7",
                "-4",
                "--wait",
                "--timeout",
                "90",
                "--use-sim-time",
            ],
            env=ros_env,
        )
        try:
            done = spin_until(executor, lambda: goal.poll() is not None, 120.0)
            wall_s = time.monotonic() - started
            output = goal.output()
            assert done, f"goal command still running:\n{output}"
        finally:
            goal.stop()
        logs = "\n".join(c.output() for c in children)
    assert goal.process.returncode == 0, f"{output}\n{logs}"
    assert "HOLD" in output and "SWIM" in output  # progress was shown
    assert states[-1].stage == Stage.HOLD
    start = next(s for s in states if s.stage == Stage.ALIGN)
    hold = next(s for s in states if s.stage == Stage.HOLD)
    mission_s = stamp_to_s(hold.header.stamp) - stamp_to_s(start.header.stamp)
    # Independent check from the last pose the simulator published.
    position, orientation = pose_from_msg(poses[-1].pose)
    distance_m = math.dist(position, GOAL_POSITION)
    approach_error_rad = heading_error_rad(quat_to_matrix(orientation), APPROACH)
    params = MissionParams()
    tolerance_m = params.reacquire_factor * params.position_tolerance_m  # HOLD's hysteresis
    print(
        f"\nFig. 6 over DDS, lockstep, real_time_factor {REAL_TIME_FACTOR:g}: HOLD after "
        f"{mission_s:.2f} s of sim time in {wall_s:.2f} s of wall time (goal command "
        f"included); final distance {distance_m * 1e6:.3f} um, approach "
        f"error {math.degrees(approach_error_rad):.4f} deg"
    )
    assert distance_m <= tolerance_m
    assert approach_error_rad <= params.reacquire_factor * params.angle_tolerance_rad
    assert hold.distance_m <= tolerance_m
    assert hold.heading_error_rad <= params.angle_tolerance_rad
