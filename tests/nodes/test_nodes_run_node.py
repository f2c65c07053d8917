"""``run_node``: a ``RuntimeError`` out of ``spin`` is a normal stop only when the context
is shut down (what a Ctrl-C inside rclpy's message conversion looks like), else it escapes;
a teardown that hangs is a stack dump and exit 1. Each case runs in a child process:
``run_node`` owns rclpy's default context."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time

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


_HANGING_TEARDOWN = textwrap.dedent("""
    import sys
    import time
    from rclpy.node import Node
    from helix_ros.node_main import run_node

    class HangsOnDestroy(Node):
        def __init__(self):
            super().__init__("hangs_on_destroy")
            self.spinning = self.create_timer(0.05, self._say_spinning)

        def _say_spinning(self):
            print("spinning", flush=True)
            self.spinning.cancel()

        def destroy_node(self):
            time.sleep(120)  # a middleware destruction that never returns

    sys.exit(run_node(HangsOnDestroy, "hangs_on_destroy"))
""")


def test_a_hanging_teardown_dumps_the_stacks_and_exits_1(ros_env):
    from helix_ros.node_main import SHUTDOWN_HANG_S

    child = subprocess.Popen(
        [sys.executable, "-c", _HANGING_TEARDOWN],
        env=ros_env,
        text=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        assert child.stdout is not None
        assert child.stdout.readline() == "spinning\n"
        child.send_signal(signal.SIGINT)
        signalled = time.monotonic()
        _, stderr = child.communicate(timeout=60)
        took_s = time.monotonic() - signalled
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == 1, stderr
    assert "in destroy_node" in stderr, stderr
    assert took_s >= SHUTDOWN_HANG_S  # the dump waits the whole allowance, then ends it


_SIGNAL_AS_BUILT = textwrap.dedent("""
    import os
    import signal
    import sys
    import time
    from rclpy.node import Node
    from helix_ros.node_main import run_node

    def make_node():
        node = Node("signalled_as_built")
        # The stop signal right after the node says it is up (a test's or a user's Ctrl-C
        # on its ready line), and time for rclpy's signal thread to shut the context down
        # before the spin begins.
        os.kill(os.getpid(), signal.SIG{name})
        time.sleep(0.3)
        return node

    sys.exit(run_node(make_node, "signalled_as_built"))
""")


@pytest.mark.parametrize("name", ["INT", "TERM"])
def test_a_signal_as_the_node_is_built_is_a_clean_stop(ros_env, name):
    # The spin's executor was made after the node, on the then shut-down context: its
    # constructor raised and its __del__ printed an AttributeError traceback (exit 0).
    result = subprocess.run(
        [sys.executable, "-c", _SIGNAL_AS_BUILT.replace("{name}", name)],
        env=ros_env,
        text=True,
        capture_output=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr and "Exception ignored" not in result.stderr, (
        result.stderr
    )
