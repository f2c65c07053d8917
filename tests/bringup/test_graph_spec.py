"""The graph defined once (helix_bringup.graph): arguments checked, every node in the
namespace (the bridge too), parameter files and arguments in a fixed precedence, the default
recording under the ROS log folder, and `helix graph` offering every launch argument."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from helix_bringup.graph import (
    GRAPH_ARGUMENTS,
    LOCKSTEP_TIMEOUT_S,
    GraphOptions,
    default_recording_path,
    graph_nodes,
    node_command,
    options_from_arguments,
    ros_literal,
)
from helix_bringup.helix_command import parse_graph_args
from helix_core.cli import UsageError

pytestmark = pytest.mark.ros  # the share files and executables come from the built workspace


@pytest.fixture(autouse=True)
def _needs_the_workspace(ros_context):
    """Skips (or fails under make test) like every ROS test when the build is missing."""


@pytest.mark.parametrize(
    "values, message",
    [
        ({"real_time_factor": "fast"}, "real_time_factor must be a number"),
        ({"real_time_factor": "0"}, "real_time_factor must be in"),
        ({"real_time_factor": "inf"}, "real_time_factor must be in"),
        ({"lockstep": "yes"}, "lockstep must be true or false"),
        ({"namespace": "1robot"}, "namespace must be a ROS name"),
        ({"namespace": ""}, "namespace must be a ROS name"),
        ({"sink": "screen"}, "sink must be one of"),
        ({"params_file": "/no/such.yaml"}, "is not a file"),
        ({"bridges": "true"}, "unknown graph argument"),
    ],
)
def test_bad_arguments_are_refused_with_the_reason_then_good_ones_work(values, message):
    with pytest.raises(ValueError, match=message):
        options_from_arguments(values)
    good = options_from_arguments({"real_time_factor": "2.5", "lockstep": "True"})
    assert good == GraphOptions(real_time_factor=2.5, lockstep=True)


def test_every_node_runs_in_the_namespace_the_bridge_too():
    specs = graph_nodes(options_from_arguments({"bridge": "true", "namespace": "/robot2"}))
    assert [s.name for s in specs] == ["simulator", "controller", "rerun_bridge"]
    for spec in specs:
        command = node_command(spec)
        assert Path(command[0]).name == spec.executable and Path(command[0]).is_file()
        assert command[1:6] == ["--ros-args", "-r", f"__node:={spec.name}", "-r", "__ns:=/robot2"]
    assert [s.name for s in graph_nodes(GraphOptions())] == ["simulator", "controller"]


def test_parameters_files_then_arguments_then_extra(tmp_path):
    mine = tmp_path / "mine.yaml"
    mine.write_text("/**:\n  ros__parameters:\n    seed: 3\n")
    options = GraphOptions(
        lockstep=True,
        bridge=True,
        params_file=str(mine),
        use_sim_time=False,
        extra={"controller": {"law": "p"}},
    )
    simulator, controller, bridge = graph_nodes(options)
    assert Path(simulator.params_files[0]).name == "simulator.yaml"
    assert simulator.params_files[1:] == (str(mine),)
    assert Path(controller.params_files[0]).name == "controller.yaml"
    assert bridge.params_files == (str(mine),)
    assert simulator.parameters == {
        "real_time_factor": 1.0,
        "lockstep": True,
        "lockstep_timeout_s": LOCKSTEP_TIMEOUT_S,
    }
    assert controller.parameters == {"use_sim_time": False, "law": "p"}
    command = node_command(controller, ("-p", "law:=pi"))
    files = [command[i + 1] for i, a in enumerate(command) if a == "--params-file"]
    assert files == list(controller.params_files)
    assert command[-4:] == ["-p", 'law:="p"', "-p", "law:=pi"]  # the user's ROS args last
    with pytest.raises(ValueError, match="unknown node"):
        GraphOptions(extra={"camera": {}})


def test_ros_literals_keep_their_type():
    for value in (True, 2, 2.0, "1", "", "/a b/c.rrd", (0.0, 0.05, 0.0)):
        parsed = yaml.safe_load(ros_literal(value))
        assert parsed == (list(value) if isinstance(value, tuple) else value)
        assert type(parsed) is (list if isinstance(value, tuple) else type(value))


def test_the_default_recording_goes_under_the_ros_log_folder(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("ROS_LOG_DIR", raising=False)
    monkeypatch.setenv("ROS_HOME", str(tmp_path / "home"))
    assert Path(default_recording_path()).parent == tmp_path / "home" / "log" / "helix"
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "logs"))
    bridge = graph_nodes(GraphOptions(bridge=True))[-1]
    path = Path(bridge.parameters["recording_path"])
    assert path.parent == tmp_path / "logs" / "helix" and path.suffix == ".rrd"
    chosen = graph_nodes(GraphOptions(bridge=True, recording_path="out/x.rrd"))[-1]
    assert chosen.parameters["recording_path"] == "out/x.rrd"


def test_helix_graph_has_an_option_for_every_launch_argument(tmp_path):
    mine = tmp_path / "p.yaml"
    mine.write_text("{}\n")
    with pytest.raises(UsageError, match="unrecognized arguments"):
        parse_graph_args(["--bridges"])
    with pytest.raises(UsageError, match="sink must be one of"):
        parse_graph_args(["--sink", "screen"])
    flags = {a.flag for a in GRAPH_ARGUMENTS}
    assert len(flags) == len(GRAPH_ARGUMENTS)
    options, ros_args, log_dir = parse_graph_args(
        [
            "--namespace",
            "r2",
            "--no-sim-time",
            "--real-time-factor",
            "3",
            "--lockstep",
            "--bridge",
            "--sink",
            "save",
            "--recording-path",
            "a.rrd",
            "--params-file",
            str(mine),
            "--log-dir",
            str(tmp_path),
            "--",
            "-p",
            "seed:=2",
        ]
    )
    assert options == GraphOptions(
        namespace="r2",
        use_sim_time=False,
        real_time_factor=3.0,
        lockstep=True,
        bridge=True,
        sink="save",
        recording_path="a.rrd",
        params_file=str(mine),
    )
    assert ros_args == ["--ros-args", "-p", "seed:=2"] and log_dir == tmp_path
    assert parse_graph_args([]) == (GraphOptions(), [], None)
