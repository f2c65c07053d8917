"""Every node process stops cleanly on SIGINT or SIGTERM, sent once or twice 50 ms apart (as
``ros2 launch`` and process-group signals do): exit status 0, no traceback, and the bridge's
recording complete (footer written). Ten trials of each of the four signal patterns, spread
over the four nodes (each round gives every node another pattern)."""

from __future__ import annotations

import signal
import time

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.graph]

rclpy = pytest.importorskip("rclpy")

from bridge.rrd_contents import read_recording  # noqa: E402

from support.node_commands import wait_for_output  # noqa: E402
from support.processes import Child, executable  # noqa: E402

PATTERNS = [
    (signal.SIGINT, 1),
    (signal.SIGINT, 2),
    (signal.SIGTERM, 1),
    (signal.SIGTERM, 2),
]
TRIALS = 10
#: node -> (command without the bridge's path, the log line that says it is up)
NODES = {
    "simulator": ([executable("helix_sim", "simulator")], "simulating at"),
    "controller": ([executable("helix_control", "controller")], "waiting for pose and goal"),
    "camera_standin": ([executable("helix_sim", "camera_standin")], "camera at"),
    "rerun_bridge": (
        [executable("helix_rerun", "rerun_bridge"), "--ros-args", "-p", "sink:=save"],
        "rerun bridge: sink",
    ),
}


def test_nodes_exit_0_on_one_or_two_signals(ros_env, tmp_path):
    failures = []
    for trial in range(TRIALS):
        children = {}
        recording = tmp_path / f"trial_{trial}.rrd"
        for name, (command, _) in NODES.items():
            if name == "rerun_bridge":
                command = command + ["-p", f"recording_path:={recording}"]
            children[name] = Child(command, env=ros_env)
        try:
            for name, (_, ready) in NODES.items():
                assert wait_for_output(children[name], ready, 60.0), children[name].output()
            plan = {
                name: PATTERNS[(trial + index) % len(PATTERNS)] for index, name in enumerate(NODES)
            }
            for name, (signum, _) in plan.items():
                children[name].process.send_signal(signum)
            time.sleep(0.05)  # the second signal 50 ms after the first
            for name, (signum, count) in plan.items():
                if count == 2 and children[name].poll() is None:
                    children[name].process.send_signal(signum)
            for name, (signum, count) in plan.items():
                code = children[name].wait(30.0)
                output = children[name].output()
                if code != 0 or "Traceback" in output:
                    failures.append(f"{name} {signum.name} x{count}: exit {code}\n{output}")
            if not read_recording(recording).has_footer:
                failures.append(f"trial {trial}: {recording} has no footer")
        finally:
            for child in children.values():
                child.stop()
    assert failures == []
