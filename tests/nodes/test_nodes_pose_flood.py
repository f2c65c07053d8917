"""A flood of good poses (paced at 10 kHz from a process of its own, ``pose_flooder.py``)
never gives the controller a false 'stale pose' FAULT nor a bad-pose one; when the flood
stops, the watchdog still faults. The controller is the installed executable with the
shipped parameters (wall clock)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.graph]

rclpy = pytest.importorskip("rclpy")
from rclpy.qos import QoSProfile  # noqa: E402

from helix_control.mission import Stage  # noqa: E402
from helix_msgs.msg import ControllerState  # noqa: E402
from helix_ros.qos import STATE_QOS  # noqa: E402
from support.node_commands import node_command, wait_for_output  # noqa: E402
from support.probe import Probe, spinning  # noqa: E402
from support.processes import running  # noqa: E402
from support.ros import spin_until  # noqa: E402

FLOOD_RATE_HZ = 10_000.0
FLOOD_S = 3.0
FLOODER = [sys.executable, str(Path(__file__).with_name("pose_flooder.py"))]


def test_pose_flood_gives_no_false_stale_fault(ros_context, ros_env):
    controller = node_command("helix_control", "controller")
    probe = Probe(ros_context)
    deep = QoSProfile(
        history=STATE_QOS.history,
        depth=100_000,
        reliability=STATE_QOS.reliability,
        durability=STATE_QOS.durability,
    )
    states = probe.listen(ControllerState, "controller_state", deep)
    flooder_command = [*FLOODER, "--rate-hz", f"{FLOOD_RATE_HZ:g}"]
    with (
        running(controller, flooder_command, env=ros_env) as (child, flooder),
        spinning(ros_context, probe) as executor,
    ):
        assert wait_for_output(flooder, "flooding", 30.0), flooder.output()
        # the controller answers the flood: IDLE states stamped by the flooder's poses
        assert spin_until(executor, lambda: any(s.stage == Stage.IDLE for s in states), 30.0)
        start = len(states)
        spin_until(executor, lambda: False, FLOOD_S)
        during = states[start:]
        assert flooder.stop() == 0, flooder.output()
        flood = json.loads(flooder.output().strip().splitlines()[-1])
        faults = [s.fault_reason for s in during if s.stage == Stage.FAULT]
        answered = sum(1 for s in during if s.stage == Stage.IDLE)
        print(
            f"flood {flood['sent'] / flood['seconds']:.0f} poses/s sent (longest gap "
            f"{flood['max_gap_s'] * 1e3:.1f} ms), {answered} answered in {FLOOD_S:g} s"
        )
        assert faults == [], (faults[:5], flood)
        assert answered > 100
        # the flood stops: now the stale-pose FAULT is real and comes within the timeout
        assert spin_until(
            executor,
            lambda: any(s.fault_reason.startswith("stale pose") for s in states[start:]),
            10.0,
        ), child.output()
