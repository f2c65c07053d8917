"""Child processes for graph tests: started with the test's ROS environment, always stopped.

``running(...)`` is a context manager: on exit each child gets SIGTERM (rclpy handles it like
Ctrl-C and shuts down cleanly; SIGINT may be ignored by background children), then SIGKILL
after a timeout; output goes to a temporary file that
``output()`` reads, so a full pipe can never block a child.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
INSTALL = ROOT / "ros2_ws" / "install"


def executable(package: str, name: str) -> str:
    """Path of an installed workspace executable (what `ros2 run PKG NAME` runs)."""
    return str(INSTALL / package / "lib" / package / name)


class Child:
    def __init__(self, command, env, cwd=None):
        self.command = [str(c) for c in command]
        self._log = tempfile.TemporaryFile()
        self.process = subprocess.Popen(
            self.command,
            env=env,
            cwd=cwd,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )

    def output(self) -> str:
        self._log.flush()
        self._log.seek(0)
        return self._log.read().decode(errors="replace")

    def poll(self):
        return self.process.poll()

    def wait(self, timeout_s: float) -> int | None:
        try:
            return self.process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, timeout_s: float = 5.0) -> int:
        if self.process.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                self.process.send_signal(signal.SIGTERM)
            if self.wait(timeout_s) is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
        return self.process.returncode

    def close(self):
        self.stop()
        self._log.close()


@contextlib.contextmanager
def running(*commands, env, cwd=None):
    """Start each command (a list) as a child; yield the ``Child`` objects; stop them all."""
    children = []
    try:
        for command in commands:
            children.append(Child(command, env, cwd))
        yield children
    finally:
        for child in reversed(children):
            child.stop()


def wait_for_output(child: Child, text: str, timeout_s: float) -> bool:
    """Poll the child's output until ``text`` appears, it exits, or the deadline passes."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if text in child.output():
            return True
        if child.poll() is not None:
            return text in child.output()
        time.sleep(0.05)
    return False
