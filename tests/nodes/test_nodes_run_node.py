"""``run_node``: a ``RuntimeError`` out of ``spin`` is a normal stop only when the context
is shut down (what a Ctrl-C inside rclpy's message conversion looks like), else it escapes.
Each case runs in a child process: ``run_node`` owns rclpy's default context."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.ros

pytest.importorskip("rclpy")

_CHILD = textwrap.dedent("""
    import sys
    from rclpy.node import Node
    from helix_ros.node_main import run_node

    SHUT_DOWN_FIRST = sys.argv[1] == "shutdown"

    def make_node():
        node = Node("raiser")

        def tick():
            if SHUT_DOWN_FIRST:
                node.context.try_shutdown()  # as rclpy's SIGINT handling does
            raise RuntimeError("Unable to convert call argument '0' to Python object")

        node.create_timer(0.05, tick)
        return node

    sys.exit(run_node(make_node, "raiser"))
""")


def _run(case: str, env) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", _CHILD, case], env=env, text=True, capture_output=True, timeout=60
    )


def test_runtime_error_after_shutdown_is_a_normal_stop(ros_env):
    result = _run("shutdown", ros_env)
    assert result.returncode == 0, result.stderr


def test_runtime_error_with_the_context_up_escapes(ros_env):
    result = _run("no-shutdown", ros_env)
    assert result.returncode == 1, result.stderr
    assert "RuntimeError: Unable to convert call argument" in result.stderr
