"""The native ROS 2 tools against the built workspace: pkg, interface, topic pub/echo, launch.

These need the ``ros2`` command (ros2cli), which a native ROS 2 Jazzy install and the Docker
image have and the PyPI route does not; without it they are skipped, with the reason in the
``-ra`` summary. Each test runs real commands in the test's own DDS domain (``ros_env``),
stops every process it started and the ``ros2`` daemon of that domain.

The command lines here are the ones the README shows.
"""

from __future__ import annotations

import shutil
import subprocess

import pytest
import yaml

from support.processes import Child, executable, running
from support.waiting import wait_until

pytestmark = [
    pytest.mark.native,
    pytest.mark.skipif(
        shutil.which("ros2") is None,
        reason="the ros2 command is not on PATH (PyPI route has no ros2cli); "
        "these run on a native ROS 2 Jazzy install or in the Docker image",
    ),
]

GOAL_YAML = (
    "{header: {frame_id: world}, position: {x: -0.010, y: -0.015, z: 0.020}, "
    "approach: {x: 0.444, y: 0.778, z: -0.444}}"
)
COMMAND_TIMEOUT_S = 60.0


def ros2(*args: str, env: dict, timeout_s: float = COMMAND_TIMEOUT_S):
    """Run ``ros2 ARGS``; return the completed process (output as text)."""
    return subprocess.run(
        ["ros2", *args], env=env, capture_output=True, text=True, timeout=timeout_s
    )


@pytest.fixture
def native_env(ros_env):
    """``ros_env``, and the ros2 daemon of its domain stopped afterwards."""
    yield ros_env
    subprocess.run(["ros2", "daemon", "stop"], env=ros_env, capture_output=True, timeout=30)


def _logs(children) -> str:
    return "\n".join(f"--- {child.command[0]}\n{child.output()[-2000:]}" for child in children)


@pytest.mark.parametrize(
    "package, expected",
    [
        ("helix_sim", {"simulator", "camera_standin", "open_loop"}),
        ("helix_experiments", {"experiment", "paper_figures"}),
        ("helix_rerun", {"rerun_bridge"}),
        ("helix_control", {"controller", "goal"}),
    ],
)
def test_pkg_executables_lists_the_nodes_and_commands(native_env, package, expected):
    result = ros2("pkg", "executables", package, env=native_env)
    assert result.returncode == 0, result.stderr
    pairs = {tuple(line.split()) for line in result.stdout.splitlines() if line.strip()}
    assert {(package, name) for name in expected} <= pairs, result.stdout


def test_ros2_run_finds_the_goal_command(native_env):
    result = ros2("run", "helix_control", "goal", "--help", env=native_env)
    assert result.returncode == 0, result.stderr
    assert "--position" in result.stdout and "--approach" in result.stdout


def test_interface_show_goal_lists_its_fields(native_env):
    result = ros2("interface", "show", "helix_msgs/msg/Goal", env=native_env)
    assert result.returncode == 0, result.stderr
    top_level = {
        line.split("#")[0].strip()
        for line in result.stdout.splitlines()
        if line and not line[0].isspace() and not line.startswith("#")
    }
    assert {
        "std_msgs/Header header",
        "geometry_msgs/Point position",
        "geometry_msgs/Vector3 approach",
        "float64 position_tolerance_m",
        "float64 angle_tolerance_rad",
    } <= top_level, result.stdout


def _echo_rates(env):
    """One flagella_rates message as a list of floats, or None."""
    result = ros2("topic", "echo", "--once", "/helix/flagella_rates", env=env, timeout_s=20.0)
    if result.returncode != 0:
        return None
    documents = [d for d in yaml.safe_load_all(result.stdout) if d]
    return [float(v) for v in documents[0]["data"]] if documents else None


def test_goal_by_topic_pub_then_rates_by_topic_echo(native_env):
    simulator = [executable("helix_sim", "simulator"), "--ros-args", "-r", "__ns:=/helix"]
    controller = [
        executable("helix_control", "controller"),
        "--ros-args",
        "-r",
        "__ns:=/helix",
        "-p",
        "use_sim_time:=true",
    ]
    with running(simulator, controller, env=native_env) as children:
        # The goal subscription is latched (transient local): the publisher must offer it.
        pub = ros2(
            "topic",
            "pub",
            "--once",
            "--qos-durability",
            "transient_local",
            "--qos-reliability",
            "reliable",
            "/helix/goal",
            "helix_msgs/msg/Goal",
            GOAL_YAML,
            env=native_env,
        )
        assert pub.returncode == 0, pub.stdout + pub.stderr + _logs(children)
        # The first rates after a goal are zero (the next pose starts the mission); the
        # mission then turns and swims for about 11 s of sim time.
        samples = []

        def moving():
            rates = _echo_rates(native_env)
            samples.append(rates)
            return rates if rates and len(rates) == 3 and all(v != 0.0 for v in rates) else None

        rates = wait_until(moving, 40.0, step_s=0.5)
        assert rates, f"no non-zero rates; echoed {samples}\n{_logs(children)}"
        assert all(child.poll() is None for child in children), _logs(children)


def test_launch_file_starts_the_graph(native_env):
    launch = Child(["ros2", "launch", "helix_bringup", "helix_graph.launch.py"], native_env)
    try:

        def listed():
            result = ros2("node", "list", env=native_env, timeout_s=30.0)
            names = set(result.stdout.split())
            return names if {"/helix/simulator", "/helix/controller"} <= names else None

        names = wait_until(lambda: launch.poll() is not None or listed(), 60.0, step_s=0.5)
        assert launch.poll() is None, launch.output()
        assert isinstance(names, set), launch.output()
        assert "/helix/rerun_bridge" not in names  # bridge:=false is the default
    finally:
        assert launch.stop() == 0, launch.output()
    assert "Traceback" not in launch.output() and "process has died" not in launch.output()


def test_launch_file_arguments_come_from_the_graph_spec(native_env, tmp_path):
    from helix_bringup.graph import GRAPH_ARGUMENTS

    shown = ros2("launch", "helix_bringup", "helix_graph.launch.py", "--show-args", env=native_env)
    assert shown.returncode == 0, shown.stderr
    for argument in GRAPH_ARGUMENTS:
        assert f"'{argument.name}'" in shown.stdout, argument.name
    bad = ros2(
        "launch",
        "helix_bringup",
        "helix_graph.launch.py",
        "real_time_factor:=fast",
        env=native_env,
    )
    assert bad.returncode != 0 and "real_time_factor must be a number" in bad.stderr + bad.stdout
    recording = tmp_path / "run.rrd"
    launch = Child(
        [
            "ros2",
            "launch",
            "helix_bringup",
            "helix_graph.launch.py",
            "bridge:=true",
            "sink:=save",
            f"recording_path:={recording}",
        ],
        native_env,
        cwd=tmp_path,
    )
    try:
        names = wait_until(
            lambda: (
                launch.poll() is not None
                or "/helix/rerun_bridge" in ros2("node", "list", env=native_env).stdout
            ),
            60.0,
            step_s=0.5,
        )
        assert names is True and launch.poll() is None, launch.output()
    finally:
        assert launch.stop() == 0, launch.output()
    assert recording.is_file() and not (tmp_path / "helix.rrd").exists()


#: The README's `ros2 action send_goal` goal (docs/nodes.md shows the same line).
ACTION_GOAL_YAML = (
    "{header: {frame_id: world}, position: {x: -0.010, y: -0.015, z: 0.020}, "
    "approach: {x: 4.0, y: 7.0, z: -4.0}}"
)


def test_action_send_goal_with_feedback_reaches_hold_after_a_rejected_goal(native_env):
    simulator = [
        executable("helix_sim", "simulator"),
        "--ros-args",
        "-p",
        "real_time_factor:=4.0",
        "-p",
        "lockstep:=true",
    ]
    controller = [
        executable("helix_control", "controller"),
        "--ros-args",
        "-p",
        "use_sim_time:=true",
    ]
    with running(simulator, controller, env=native_env) as children:
        send = ["action", "send_goal", "/helix/reach_pose", "helix_msgs/action/ReachPose"]
        rejected = ros2(
            *send,
            "{header: {frame_id: world}, position: {x: 0.5}, approach: {x: 1.0}}",
            env=native_env,
            timeout_s=120.0,
        )
        assert "Goal was rejected" in rejected.stdout, rejected.stdout + _logs(children)
        result = ros2(*send, ACTION_GOAL_YAML, "--feedback", env=native_env, timeout_s=180.0)
    assert "Goal accepted with ID" in result.stdout, result.stdout + result.stderr
    assert "stage_name: SWIM" in result.stdout  # feedback
    assert "Goal finished with status: SUCCEEDED" in result.stdout, result.stdout
    assert "reason: 'HOLD:" in result.stdout or "reason: HOLD:" in result.stdout
