"""Child processes for graph tests, through the project's one supervisor
(:mod:`helix_bringup.supervisor`): own process group, output in a log file that ``output()``
reads (a full pipe can never block a child), stopped with SIGINT, then SIGTERM, then SIGKILL.

``running(...)`` is a context manager that starts each command and always stops them all;
``Child(...)`` is one command on its own (e.g. the ``goal`` command beside a graph).
"""

from __future__ import annotations

import contextlib
import tempfile
from pathlib import Path

from helix_bringup.supervisor import Supervisor
from support.waiting import wait_until

ROOT = Path(__file__).resolve().parents[2]


def executable(package: str, name: str) -> str:
    """Path of an installed executable (what `ros2 run PKG NAME` runs)."""
    from helix_bringup.graph import executable_path

    return str(executable_path(package, name))


class Child:
    """One command under a supervisor of its own."""

    def __init__(self, command, env, cwd=None):
        self._folder = tempfile.TemporaryDirectory(prefix="helix-child-")
        self._supervisor = Supervisor(env, Path(self._folder.name))
        self._child = self._supervisor.start("child", [str(c) for c in command], cwd)
        self.command = self._child.argv
        self.process = self._child.process

    def output(self) -> str:
        return self._child.output()

    def poll(self):
        return self.process.poll()

    def wait(self, timeout_s: float) -> int | None:
        wait_until(lambda: self.process.poll() is not None, timeout_s)
        return self.process.poll()

    def stop(self) -> int:
        """Stop it (SIGINT, SIGTERM, SIGKILL after the supervisor's timeouts); its exit code."""
        return self._supervisor.stop()["child"]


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
