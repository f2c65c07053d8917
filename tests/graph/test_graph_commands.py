"""The installed commands as a user runs them: `goal` exit codes, `helix run` with remaps and
parameter files, the tools on PATH, `helix graph` start, its bridge's recording, and its stop
on once-or-repeated SIGINT/SIGTERM (10 trials of each pattern, the signal also to the whole
process group as `timeout -s INT` sends it)."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.graph]

rclpy = pytest.importorskip("rclpy")
from bridge.rrd_contents import read_recording  # noqa: E402
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from helix_bringup.graph import GraphOptions, graph_nodes  # noqa: E402
from helix_bringup.monitor import missing_connections  # noqa: E402
from helix_control.mission import Stage  # noqa: E402
from helix_msgs.msg import ControllerState  # noqa: E402
from helix_rerun.rerun_bridge_node import STATUS_QOS, recorder_qos  # noqa: E402
from helix_ros.messages import stamp_to_s  # noqa: E402
from helix_ros.qos import POSE_QOS, STATE_QOS  # noqa: E402
from support.nodes_doc import SIM_YAML  # noqa: E402
from support.probe import Probe, spinning  # noqa: E402
from support.processes import ROOT, Child, executable, running  # noqa: E402
from support.ros import spin_until  # noqa: E402
from support.signals import SIGNAL_PATTERNS, TRIALS, gone, run_trials, send  # noqa: E402
from support.waiting import wait_until  # noqa: E402

HELIX = str(ROOT / "bin" / "helix")
GOAL = executable("helix_control", "goal")
FIG6 = ["--position", "-0.010", "-0.015", "0.020", "--approach", "4", "7", "-4"]


@pytest.mark.parametrize(
    "args, message",
    [
        ([], "required"),
        (["--position", "0", "0", "--approach", "1", "0", "0"], "expected 3 arguments"),
        (["--position", "nan", "0", "0", "--approach", "1", "0", "0"], "not a finite number"),
        (["--position", "x", "0", "0", "--approach", "1", "0", "0"], "invalid number value"),
        (["--position", "0", "0", "0", "--approach", "0", "0", "0"], "approach must be non-zero"),
        (FIG6 + ["--timeout", "-1"], "--timeout must be > 0"),
        (FIG6 + ["--position-tolerance", "-1"], "position_tolerance_m"),
        (FIG6 + ["--bogus"], "unrecognized arguments"),
    ],
    ids=["nothing", "short", "nan", "text", "zero-approach", "timeout", "tolerance", "unknown"],
)
def test_goal_bad_arguments_exit_2_with_one_line(ros_env, args, message):
    result = subprocess.run([GOAL, *args], env=ros_env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert "Traceback" not in result.stderr


def test_goal_without_a_controller_times_out_with_3(ros_env):
    result = subprocess.run(
        [GOAL, *FIG6, "--wait", "--timeout", "1.5"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 3
    assert "no action server /helix/reach_pose within 1.5 s" in result.stderr


def _run_against_controller(ros_context, ros_env, args, **overrides):
    from helix_control.controller_node import ControllerNode

    controller = ControllerNode(
        context=ros_context,
        parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()],
    )
    with spinning(ros_context, controller) as executor:
        child = Child([GOAL, *args], env=ros_env)
        try:
            assert spin_until(executor, lambda: child.poll() is not None, 60.0), child.output()
        finally:
            child.stop()
        return child, controller.mission.goal


def test_goal_outside_the_workspace_exits_1_with_the_reason(ros_context, ros_env):
    child, goal = _run_against_controller(
        ros_context,
        ros_env,
        ["--position", "0.5", "0", "0", "--approach", "1", "0", "0", "--wait", "--timeout", "30"],
    )
    assert child.process.returncode == 1, child.output()
    assert "FAULT: goal rejected" in child.output() and "outside the workspace" in child.output()
    assert goal is None


def test_goal_without_wait_is_delivered_and_returns_0(ros_context, ros_env):
    child, goal = _run_against_controller(ros_context, ros_env, FIG6 + ["--timeout", "30"])
    assert child.process.returncode == 0, child.output()
    assert "sent to /helix/reach_pose, accepted as" in child.output()
    np.testing.assert_allclose(goal.position_m, (-0.010, -0.015, 0.020))
    np.testing.assert_allclose(goal.approach, np.array((4, 7, -4)) / 9.0)


def test_helix_executables_and_unknown_executable(ros_env):
    listing = subprocess.run(
        [HELIX, "executables"], env=ros_env, capture_output=True, text=True, timeout=30
    )
    assert listing.returncode == 0
    for line in ("helix_sim simulator", "helix_control controller", "helix_control goal"):
        assert line in listing.stdout
    missing = subprocess.run(
        [HELIX, "run", "helix_sim", "simulatr"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert missing.returncode == 1
    assert "no executable 'simulatr'" in missing.stderr and "helix_sim simulator" in missing.stderr


def test_helix_run_with_namespace_remap_and_parameter_file(ros_context, ros_env):
    probe = Probe(ros_context, namespace="robot2")
    poses = probe.listen(PoseStamped, "pose", recorder_qos(POSE_QOS))  # a late probe loses none
    command = [
        HELIX,
        "run",
        "helix_sim",
        "simulator",
        "--ros-args",
        "-r",
        "__ns:=/robot2",
        "--params-file",
        str(SIM_YAML),
        "-p",
        "pose_rate_hz:=50.0",
        "-p",
        "world_frame:=lab",
        "-p",
        "real_time_factor:=4.0",
    ]
    with running(command, env=ros_env) as [child], spinning(ros_context, probe) as executor:
        assert spin_until(executor, lambda: len(poses) >= 10, 30.0), child.output()
    assert poses[-1].header.frame_id == "lab"
    steps = np.diff([stamp_to_s(p.header.stamp) for p in poses])
    np.testing.assert_allclose(steps, 0.02, atol=1e-6)


def _graph_pids(output: str) -> list[int]:
    return [int(p) for p in re.search(r"pids ([\d ]+)\)", output).group(1).split()]


def test_helix_graph_bad_options_exit_2_then_it_runs_the_loop_and_stops(ros_context, ros_env):
    for bad, message in (
        (["--real-time-factor", "0"], "real_time_factor must be in"),
        (["--sink", "screen"], "sink must be one of"),
        (["--bridges"], "unrecognized arguments"),
    ):
        result = subprocess.run(
            [HELIX, "graph", *bad], env=ros_env, capture_output=True, text=True, timeout=60
        )
        assert result.returncode == 2 and message in result.stderr, result.stderr
        assert "Traceback" not in result.stderr and "pids" not in result.stderr
    probe = Probe(ros_context)
    states = probe.listen(ControllerState, "controller_state", STATE_QOS)
    graph = Child([HELIX, "graph", "--real-time-factor", "4"], env=ros_env)
    try:
        with spinning(ros_context, probe) as executor:
            assert spin_until(executor, lambda: any(s.stage == Stage.IDLE for s in states), 30.0), (
                graph.output()
            )
        pids = _graph_pids(graph.output())
        assert len(pids) == 2
        graph.process.send_signal(signal.SIGTERM)
        assert graph.wait(15.0) == 0, graph.output()
    finally:
        graph.stop()
    assert all(gone(pid) for pid in pids)


def _start_graph_with_bridge(context, env, recording: Path, states_wanted: int = 1):
    """`helix graph --bridge` in its own session (like a terminal job); waits until the ROS
    graph is connected and every node spins: the bridge's status is out (it comes from its
    spin), the simulator publishes poses and the controller has answered ``states_wanted`` of
    them (seen from ``context``, by one probe node: a second one made later in the same
    context once received no state in 60 s of a CI run while the controller published
    them)."""
    specs = graph_nodes(GraphOptions(bridge=True))
    graph = subprocess.Popen(
        [
            HELIX,
            "graph",
            "--bridge",
            "--sink",
            "save",
            "--recording-path",
            str(recording),
            "--log-dir",
            str(recording.parent / "logs"),
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    probe = Probe(context)
    status = probe.listen(DiagnosticStatus, "rerun_bridge/status", STATUS_QOS)
    states = probe.listen(ControllerState, "controller_state", STATE_QOS)
    with spinning(context, probe) as executor:
        up = spin_until(
            executor,
            lambda: (
                graph.poll() is not None
                or (
                    status
                    and len(states) >= states_wanted
                    and not missing_connections(probe, specs)
                )
            ),
            90.0,
        )
    return graph, up, status


def _stop(graph: subprocess.Popen) -> None:
    """Stop a `helix graph` still running: SIGINT to its group first (its supervisor stops the
    nodes, which run in sessions of their own), SIGKILL only if that does not end it."""
    if graph.poll() is not None:
        return
    os.killpg(graph.pid, signal.SIGINT)
    try:
        graph.wait(30.0)
    except subprocess.TimeoutExpired:
        os.killpg(graph.pid, signal.SIGKILL)
        graph.wait()


def _logs(folder: Path) -> str:
    return "\n".join(f"--- {p.name}\n{p.read_text()}" for p in sorted(folder.glob("*.log")))


def test_helix_graph_bridge_records_the_scene_in_the_namespace(ros_context, ros_env, tmp_path):
    recording = tmp_path / "graph.rrd"
    # Up once the loop has run 50 poses: the scene fills.
    graph, up, status = _start_graph_with_bridge(ros_context, ros_env, recording, 50)
    try:
        assert up and graph.poll() is None, _logs(tmp_path / "logs")
        assert status[-1].name == "/helix/rerun_bridge"
        os.killpg(graph.pid, signal.SIGINT)
        output, _ = graph.communicate(timeout=60)
    finally:
        _stop(graph)
    assert graph.returncode == 0, output + _logs(tmp_path / "logs")
    assert f"recording {recording}" in output
    rec = read_recording(recording)
    assert rec.has_footer
    _, translations = rec.series("world/robot", "Transform3D:translation")
    _, rates = rec.series("plots/rates", "Scalars:scalars")
    assert len(translations) >= 50 and len(rates) >= 50  # not the empty scene of before


def test_helix_graph_nodes_stop_when_its_supervisor_is_killed(ros_context, ros_env, tmp_path):
    """SIGKILL runs no stop: each node sees its lifeline to the supervisor close
    (helix_ros.lifeline), stops as on SIGINT, and the bridge still closes its recording."""
    recording = tmp_path / "graph.rrd"
    graph, up, _ = _start_graph_with_bridge(ros_context, ros_env, recording)
    pids: list[int] = []
    try:
        assert up and graph.poll() is None, _logs(tmp_path / "logs")
        graph.kill()  # the supervisor alone: its nodes run in sessions of their own
        output, _ = graph.communicate(timeout=60)
        pids = _graph_pids(output)
        assert len(pids) == 3
        assert wait_until(lambda: all(gone(pid) for pid in pids), 30.0, 0.05), output + _logs(
            tmp_path / "logs"
        )
    finally:
        _stop(graph)
        for pid in pids:  # what the lifeline did not stop, so no later test meets it
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGKILL)
    logs = _logs(tmp_path / "logs")
    assert logs.count("the supervisor is gone") == 3, logs
    assert "Traceback" not in logs, logs
    assert read_recording(recording).has_footer


def graph_trial(domain_id: int, folder: Path, target: str, signals) -> str:
    """One `helix graph --bridge` start, signals once up, stop; '' or what went wrong."""
    from rclpy.context import Context

    folder.mkdir(parents=True)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    recording = folder / "graph.rrd"
    try:
        graph, up, _ = _start_graph_with_bridge(context, env, recording)
        try:
            if up and graph.poll() is None:
                send(graph, target, signals)
            output, _ = graph.communicate(timeout=60)
        finally:
            _stop(graph)
    finally:
        rclpy.try_shutdown(context=context)
    logs = _logs(folder / "logs")
    problems = [
        text
        for text, bad in (
            ("not up", not up),
            (f"exit {graph.returncode}", graph.returncode != 0),
            ("not every node exited 0", "every node exited 0" not in output),
            ("a traceback", "Traceback" in output + logs),
            ("a process left", not all(gone(pid) for pid in _graph_pids(output or "pids 0)"))),
            ("no footer", not (recording.is_file() and read_recording(recording).has_footer)),
        )
        if bad
    ]
    return f"{', '.join(problems)}:\n{output}{logs}" if problems else ""


def test_helix_graph_stops_cleanly_on_once_or_repeated_signals(ros_context, tmp_path):
    """10 trials of each pattern: exit 0, no traceback, no process left, recording closed."""
    failures = run_trials(graph_trial, SIGNAL_PATTERNS, TRIALS, tmp_path)
    assert not failures, "\n\n".join(f"{k}: {v}" for k, v in failures.items())
