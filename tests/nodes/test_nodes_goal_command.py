"""The `goal` command against the real node processes: a controller restarted while the
command waits gets the goal again (the command re-sends it) and the mission reaches HOLD;
a bad goal is rejected with the reason, then a good one is accepted."""

from __future__ import annotations

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.graph]

rclpy = pytest.importorskip("rclpy")

from support.node_commands import node_command, wait_for_output  # noqa: E402
from support.processes import Child, executable, running  # noqa: E402

FIG6 = ["--position", "-0.010", "-0.015", "0.020", "--approach", "4", "7", "-4"]
SIMULATOR = node_command("helix_sim", "simulator", "real_time_factor:=4.0", "lockstep:=true")
CONTROLLER = node_command("helix_control", "controller", "use_sim_time:=true")


def _goal(*args) -> list[str]:
    return [executable("helix_control", "goal"), *args, "--use-sim-time"]


def test_a_restarted_controller_gets_the_goal_again_and_reaches_hold(ros_env):
    with running(SIMULATOR, CONTROLLER, env=ros_env) as (simulator, controller):
        command = Child(_goal(*FIG6, "--wait", "--timeout", "120"), env=ros_env)
        try:
            assert wait_for_output(command, "SWIM", 60.0), command.output()
            first = command.output()
            assert "accepted as" in first
            assert controller.stop() == 0, controller.output()  # SIGTERM mid-mission
            with running(CONTROLLER, env=ros_env) as (restarted,):
                assert command.wait(120.0) == 0, command.output() + restarted.output()
            output = command.output()
        finally:
            command.stop()
    assert "sending the goal again" in output, output
    accepted = [line for line in output.splitlines() if "accepted as" in line]
    assert len(accepted) == 2 and accepted[0] != accepted[1], output  # a new goal id
    assert "goal: HOLD: distance" in output


def test_rejected_goal_prints_the_reason_then_a_good_goal_is_accepted(ros_env):
    with running(CONTROLLER, env=ros_env):
        bad = Child(_goal("--position", "0.5", "0", "0", "--approach", "1", "0", "0"), env=ros_env)
        assert bad.wait(60.0) == 1, bad.output()
        assert "FAULT: goal rejected: position [0.5, 0.0, 0.0] m is outside the workspace" in (
            bad.output()
        )
        good = Child(_goal(*FIG6), env=ros_env)
        assert good.wait(60.0) == 0, good.output()
        assert "accepted as" in good.output()
