"""The bridge's sinks: a child process stopped by SIGINT/SIGTERM leaves a complete .rrd; the
connect, serve and spawn sinks deliver the data to a receiver (``rerun --save``), read back.

Waiting is by condition: the child's "receiving pose" log line, publisher subscription
counts, the receiver's file holding the expected rows.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from rrd_contents import read_recording

from helix_rerun.web_viewer import listening_addresses, rerun_executable
from support.ros import spin_until
from support.waiting import wait_until

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
INSTALLED_BRIDGE = ROOT / "ros2_ws/install/helix_rerun/lib/helix_rerun/rerun_bridge"


RERUN_CLI = Path(rerun_executable())
POSES = 12


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Child:
    """A child process in its own process group, its merged output collected by a thread.

    ``stop`` signals the whole group: the venv's ``rerun`` is a Python shim that runs the
    real binary as its own child.
    """

    def __init__(self, argv, env=None):
        self.lines: list[str] = []
        self.process = subprocess.Popen(
            argv,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self):
        for line in self.process.stdout:
            self.lines.append(line.rstrip())

    def _signal_group(self, sig) -> None:
        try:
            os.killpg(self.process.pid, sig)
        except ProcessLookupError:
            pass

    def saw(self, text: str) -> bool:
        return any(text in line for line in self.lines)

    def stop(self, sig=signal.SIGTERM, timeout_s=15.0):
        if self.process.poll() is None:
            self._signal_group(sig)
            try:
                self.process.wait(timeout_s)
            except subprocess.TimeoutExpired:
                self._signal_group(signal.SIGKILL)
                self.process.wait(5)
        self._signal_group(signal.SIGKILL)  # anything the child left in its group
        self._thread.join(5)
        return self.process.returncode


def _pose(k):
    """Stamp [ns], position [m] and the PoseStamped of test pose ``k``."""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import PoseStamped

    stamp = 1_000_000_000 + 20_000_000 * k + 3
    position = np.array([1e-4 * k, -2e-4 * k, 5e-5])
    msg = PoseStamped()
    msg.header.frame_id = "world"
    msg.header.stamp = Time(sec=stamp // 10**9, nanosec=stamp % 10**9)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in position)
    msg.pose.orientation.w = 1.0
    return stamp, position, msg


def _goal_msg():
    from helix_msgs.msg import Goal

    goal = Goal()
    goal.header.frame_id = "world"
    goal.position.x, goal.approach.x = 0.01, 1.0
    return goal


def _publisher(ros_context):
    from geometry_msgs.msg import PoseStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from helix_msgs.msg import Goal
    from helix_ros.qos import GOAL_QOS, POSE_QOS

    node = Node("sink_test_publisher", context=ros_context, namespace="/helix")
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    pose_pub = node.create_publisher(PoseStamped, "pose", POSE_QOS)
    goal_pub = node.create_publisher(Goal, "goal", GOAL_QOS)
    return node, executor, pose_pub, goal_pub


@pytest.mark.graph
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_bridge_process_leaves_a_complete_recording_when_signalled(
    ros_context, ros_env, tmp_path, sig
):
    if not INSTALLED_BRIDGE.exists():
        pytest.fail(f"{INSTALLED_BRIDGE} is missing: build the workspace (make test does)")
    path = tmp_path / "signalled.rrd"
    node, executor, pose_pub, goal_pub = _publisher(ros_context)
    child = _Child(
        [
            str(INSTALLED_BRIDGE),
            "--ros-args",
            "-r",
            "__ns:=/helix",
            "-p",
            "sink:=save",
            "-p",
            f"recording_path:={path}",
            "-p",
            "time_kind:=duration",
        ],
        ros_env,
    )
    published = {}
    try:
        assert spin_until(
            executor,
            lambda: (
                pose_pub.get_subscription_count() >= 1 and goal_pub.get_subscription_count() >= 1
            ),
            30.0,
        ), child.lines
        goal_pub.publish(_goal_msg())
        deadline = time.monotonic() + 30.0
        k = 0
        # publish until the bridge reports it has logged a pose and the goal
        while not (child.saw("receiving pose") and child.saw("receiving goal")):
            assert time.monotonic() < deadline, child.lines
            stamp, position, msg = _pose(k)
            pose_pub.publish(msg)
            published[stamp] = position
            k += 1
            spin_until(executor, lambda: child.saw("receiving pose"), 0.1)
        returncode = child.stop(sig)
    finally:
        child.stop(signal.SIGKILL)
        executor.shutdown()
        node.destroy_node()
    assert returncode == 0, "\n".join(child.lines)
    rec = read_recording(path)
    assert rec.has_footer, "no footer: the recording was not closed on the signal"
    assert rec.blueprints >= 1
    assert "Ellipsoids3D:half_sizes" in rec.static["world/robot"]
    assert rec.rows["world/goal"], "the latched goal is in the recording"
    times, translations = rec.series("world/robot", "Transform3D:translation")
    assert times, "at least the pose the bridge reported is in the recording"
    for t, translation in zip(times, translations):
        assert t in published
        assert_allclose(translation[0], published[t], rtol=1e-6, atol=1e-9)


def _bridge_in_process(ros_context, parameters):
    from rclpy.parameter import Parameter

    from helix_rerun.rerun_bridge_node import RerunBridge

    return RerunBridge(
        context=ros_context,
        namespace="/helix",
        parameter_overrides=[Parameter(name, value=value) for name, value in parameters.items()],
    )


def _publish_poses(ros_context, bridge):
    """Publish POSES poses one at a time, each until the bridge has logged it; flush."""
    node, executor, pose_pub, _ = _publisher(ros_context)
    executor.add_node(bridge)
    stamps, positions = [], []
    try:
        assert spin_until(executor, lambda: pose_pub.get_subscription_count() >= 1, 20.0)
        for k in range(POSES):
            stamp, position, msg = _pose(k)
            pose_pub.publish(msg)
            assert spin_until(executor, lambda k=k: bridge.logged["pose"] == k + 1, 10.0)
            stamps.append(stamp)
            positions.append(position)
        bridge.flush()
    finally:
        executor.shutdown()
        node.destroy_node()
    return stamps, positions


def _wait_for_rows(path, entity, count, receiver=None, timeout_s=30.0):
    """Read ``path`` until ``entity`` has ``count`` rows (the receiver writes as it goes;
    polled every 0.2 s, a file another process writes)."""
    lines = receiver.lines if receiver is not None else []

    def recording():
        if receiver is not None:
            assert receiver.process.poll() is None, lines
        if not path.exists():
            return None
        try:
            rec = read_recording(path)
        except Exception:  # caught mid-write
            return None
        return rec if len(rec.rows[entity]) >= count else None

    rec = wait_until(recording, timeout_s, 0.2)
    assert rec is not None, f"{path} never held {count} rows of {entity}: {lines[-5:]}"
    return rec


def _check_poses(rec, stamps, positions):
    times, translations = rec.series("world/robot", "Transform3D:translation")
    assert times == stamps
    assert_allclose(np.array(translations).reshape(-1, 3), positions, rtol=1e-6, atol=1e-9)
    assert rec.blueprints >= 1
    assert rec.static["plots/rates"]["SeriesLines:names"] == [
        "helix 1 [Hz]",
        "helix 2 [Hz]",
        "helix 3 [Hz]",
    ]


def test_connect_sink_streams_to_a_running_viewer(ros_context, tmp_path):
    port = _free_port()
    received = tmp_path / "received.rrd"
    receiver = _Child(
        [str(RERUN_CLI), "--bind", "127.0.0.1", "--port", str(port), "--save", str(received)]
    )
    try:
        wait_until(
            lambda: receiver.saw("Listening for gRPC") or receiver.process.poll() is not None,
            30.0,
            0.05,
        )
        assert receiver.saw("Listening for gRPC"), receiver.lines
        bridge = _bridge_in_process(
            ros_context,
            {
                "sink": "connect",
                "connect_url": f"rerun+http://127.0.0.1:{port}/proxy",
                "time_kind": "duration",
            },
        )
        try:
            assert bridge.sink_info == {"grpc": f"rerun+http://127.0.0.1:{port}/proxy"}
            stamps, positions = _publish_poses(ros_context, bridge)
        finally:
            bridge.destroy_node()
        _check_poses(_wait_for_rows(received, "world/robot", POSES, receiver), stamps, positions)
    finally:
        receiver.stop(signal.SIGTERM)


def test_serve_sink_hosts_the_web_viewer_and_the_data(ros_context, tmp_path):
    web_port, grpc_port, client_port = _free_port(), _free_port(), _free_port()
    copy = tmp_path / "copy.rrd"
    pulled = tmp_path / "pulled.rrd"
    url = f"rerun+http://127.0.0.1:{grpc_port}/proxy"
    bridge = _bridge_in_process(
        ros_context,
        {
            "sink": "serve",
            "web_port": web_port,
            "grpc_port": grpc_port,
            "recording_path": str(copy),
            "time_kind": "duration",
        },
    )
    puller = None
    try:
        assert bridge.sink_info["grpc"] == url and bridge.sink_info["file"] == str(copy)
        assert bridge.sink_info["web"].startswith(f"http://127.0.0.1:{web_port}/?url=")
        # localhost only by default: both servers, read from the kernel's socket table
        assert listening_addresses(web_port) == ["127.0.0.1"]
        assert listening_addresses(grpc_port) == ["127.0.0.1"]
        with urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=10) as page:
            assert b"web viewer" in page.read().lower()
        stamps, positions = _publish_poses(ros_context, bridge)
        # the server buffers everything for late viewers: a late client gets it all
        puller = _Child(
            [
                str(RERUN_CLI),
                "--bind",
                "127.0.0.1",
                "--port",
                str(client_port),
                "--save",
                str(pulled),
                url,
            ]
        )
        _check_poses(_wait_for_rows(pulled, "world/robot", POSES, puller), stamps, positions)
        bridge.close()
        rec = read_recording(copy)
        assert rec.has_footer
        _check_poses(rec, stamps, positions)
    finally:
        if puller is not None:
            puller.stop()
        bridge.close()
        bridge.destroy_node()


def test_spawn_sink_starts_a_viewer_and_streams_to_it(ros_context, tmp_path, monkeypatch):
    # No screen here: a stand-in `rerun` first on PATH runs the real one as a saving
    # receiver (``--save``) with the arguments spawn() passes, and records its pid.
    received, pid_file = tmp_path / "spawned.rrd", tmp_path / "viewer.pid"
    args_file = tmp_path / "viewer.args"
    fake = tmp_path / "bin" / "rerun"
    fake.parent.mkdir()
    fake.write_text(
        f"#!/bin/sh\necho $$ > '{pid_file}'\necho \"$@\" > '{args_file}'\n"
        f"exec '{RERUN_CLI}' --save '{received}' \"$@\"\n"
    )
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake.parent}{os.pathsep}{os.environ['PATH']}")
    port = _free_port()
    bridge = None
    try:
        bridge = _bridge_in_process(
            ros_context, {"sink": "spawn", "grpc_port": port, "time_kind": "duration"}
        )
        assert pid_file.exists(), "spawn() did not start the viewer"
        assert bridge.sink_info == {"grpc": f"rerun+http://127.0.0.1:{port}/proxy"}
        assert "--bind 127.0.0.1" in args_file.read_text()  # localhost only by default
        assert listening_addresses(port) == ["127.0.0.1"]
        stamps, positions = _publish_poses(ros_context, bridge)
        bridge.close()
        # the viewer is detached (spawn's default): not our child, found by its pid file
        _check_poses(_wait_for_rows(received, "world/robot", POSES), stamps, positions)
    finally:
        if bridge is not None:
            bridge.close()
            bridge.destroy_node()
        if pid_file.exists():
            try:  # spawn() detaches the viewer into its own session: stop that group
                os.killpg(int(pid_file.read_text()), signal.SIGTERM)
            except ProcessLookupError:
                pass
