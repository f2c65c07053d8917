"""The one process supervisor of helix: start node processes, watch them, stop them all.

Used by ``helix graph``, the main job and the graph tests. ROS-free (standard library, and
:mod:`helix_ros.lifeline`, which is standard library only).

- Each child starts in a session (and process group) of its own, so a Ctrl-C in the
  terminal, or ``timeout -s INT`` / ``kill`` on the supervisor's group, reaches the supervisor
  only; it then sends each child exactly one SIGINT (a second one during a node's shutdown is
  what made rclpy nodes die with a ``KeyboardInterrupt`` traceback).
- Stopping goes one child at a time, the last started first (nodes stopping together can
  hang in Fast DDS: docs/nodes.md), and escalates per child group: SIGINT, then SIGTERM,
  then SIGKILL, each after its timeout; anything a child left in its group is killed at the
  end.
- Each child holds a lifeline (:mod:`helix_ros.lifeline`): a helix node stops by itself once
  the supervisor is gone, even when the supervisor was killed and could not stop it.
- A child's stdout and stderr go to a log file (``log_dir/<name>.log``), or to the
  supervisor's own when ``log_dir`` is None (the terminal, like ``ros2 launch``'s screen).
- :class:`SignalLatch` turns SIGINT/SIGTERM into a flag the caller polls: the first signal
  asks for a stop, later ones are counted and ignored, so repeated signals never interrupt
  the stop itself.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from helix_ros.lifeline import Lifeline


@dataclass(frozen=True)
class StopTimeouts:
    """Wall seconds to wait after SIGINT and after SIGTERM before the next, harder signal."""

    sigint_s: float = 10.0
    sigterm_s: float = 5.0
    sigkill_s: float = 5.0


@contextlib.contextmanager
def _stop_signals_not_ignored():
    """SIGINT/SIGTERM at their defaults while a child is forked, if this process ignores them.

    An ignored signal stays ignored across ``exec``: a node started by a supervisor that was
    itself started in the background of a non-interactive shell would not stop on SIGINT.
    Only the main thread can change handlers; elsewhere this does nothing.
    """
    changed = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            if signal.getsignal(sig) == signal.SIG_IGN:
                with contextlib.suppress(ValueError):
                    signal.signal(sig, signal.SIG_DFL)
                    changed[sig] = signal.SIG_IGN
        yield
    finally:
        for sig, handler in changed.items():
            signal.signal(sig, handler)


class Child:
    """One supervised process (its own process group)."""

    def __init__(
        self,
        name: str,
        argv: Sequence[str],
        env: Mapping[str, str],
        log_path: Path | None,
        cwd: Path | None = None,
        pass_fds: tuple[int, ...] = (),
    ):
        self.name = name
        self.argv = [str(a) for a in argv]
        self.log_path = log_path
        self._log: IO[bytes] | None = open(log_path, "wb") if log_path is not None else None
        with _stop_signals_not_ignored():
            self.process = subprocess.Popen(
                self.argv,
                env=dict(env),
                cwd=cwd,
                stdin=subprocess.DEVNULL,
                stdout=self._log,
                stderr=subprocess.STDOUT if self._log is not None else None,
                start_new_session=True,
                pass_fds=pass_fds,
            )
        #: The signals the supervisor sent, in order (SIGINT, then maybe SIGTERM, SIGKILL).
        self.signals_sent: list[int] = []

    @property
    def pid(self) -> int:
        return self.process.pid

    @property
    def returncode(self) -> int | None:
        return self.process.poll()

    def alive(self) -> bool:
        return self.process.poll() is None

    def signal_group(self, sig: int) -> None:
        """Send ``sig`` to the child's process group (nothing if it is gone)."""
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(self.process.pid, sig)

    def output(self) -> str:
        """What the child wrote so far (its log file; empty without one)."""
        if self.log_path is None:
            return ""
        if self._log is not None:
            self._log.flush()
        try:
            return self.log_path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return ""

    def tail(self, lines: int = 15) -> str:
        """The last ``lines`` lines of :meth:`output`, indented for a report."""
        return "\n".join("    " + line for line in self.output().splitlines()[-lines:])

    def close_log(self) -> None:
        if self._log is not None:
            self._log.close()
            self._log = None


class Supervisor:
    """Starts children and stops them all (also as a context manager: stop on exit)."""

    def __init__(
        self,
        env: Mapping[str, str],
        log_dir: Path | None = None,
        timeouts: StopTimeouts = StopTimeouts(),
    ):
        self.env = dict(env)
        self.log_dir = log_dir
        self.timeouts = timeouts
        self.children: list[Child] = []
        self._lifeline: Lifeline | None = None  # made with the first child, closed by stop()
        if log_dir is not None:
            log_dir.mkdir(parents=True, exist_ok=True)

    def start(self, name: str, argv: Sequence[str], cwd: Path | None = None) -> Child:
        """Start ``argv`` as the child ``name`` (unique among this supervisor's children)."""
        if any(child.name == name for child in self.children):
            raise ValueError(f"a child named {name!r} exists already")
        log_path = None if self.log_dir is None else self.log_dir / f"{name}.log"
        if self._lifeline is None:
            self._lifeline = Lifeline()
        env = {**self.env, **self._lifeline.environment}
        child = Child(name, argv, env, log_path, cwd, self._lifeline.pass_fds)
        self.children.append(child)
        return child

    def child(self, name: str) -> Child:
        return next(child for child in self.children if child.name == name)

    def first_exited(self) -> Child | None:
        """The first child (in start order) that is no longer running, if any."""
        return next((child for child in self.children if not child.alive()), None)

    def stop(self) -> dict[str, int]:
        """Stop every child (SIGINT, SIGTERM, SIGKILL after the timeouts); their exit codes.

        One child at a time, the last started first, each until it has exited: Fast DDS can
        hang a process's exit for good when another process removes endpoints while it
        destroys its participant, which is what nodes stopping together do (docs/nodes.md,
        "Stopping"). A negative code is the signal that ended the child. Safe to call again.
        """
        for child in reversed(self.children):
            self._stop_child(child)
        for child in self.children:
            child.signal_group(signal.SIGKILL)  # anything the child left in its group
            child.close_log()
        if self._lifeline is not None:
            self._lifeline.close()
            self._lifeline = None
        return {child.name: child.process.wait() for child in self.children}

    def _stop_child(self, child: Child) -> None:
        """SIGINT, then SIGTERM, then SIGKILL to ``child``'s group, each after its timeout,
        until it has exited."""
        steps = (
            (signal.SIGINT, self.timeouts.sigint_s),
            (signal.SIGTERM, self.timeouts.sigterm_s),
            (signal.SIGKILL, self.timeouts.sigkill_s),
        )
        for sig, wait_s in steps:
            if not child.alive():
                return
            child.signals_sent.append(sig)
            child.signal_group(sig)
            with contextlib.suppress(subprocess.TimeoutExpired):
                child.process.wait(wait_s)

    def __enter__(self) -> Supervisor:
        return self

    def __exit__(self, *exc_info) -> None:
        self.stop()


class SignalLatch:
    """SIGINT and SIGTERM as a flag: the first one is kept, later ones counted and ignored.

    :meth:`install` it once for the life of the process (it is not undone: a signal that came
    after a restored default handler would end the process with a traceback). Polling code
    checks :attr:`signum`; ``time.sleep`` and rclpy's waits resume after the handler ran, so
    a short poll period bounds the reaction time.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signum: int | None = None
        self.count = 0

    def _handler(self, signum, _frame) -> None:
        self.count += 1
        if self.signum is None:
            self.signum = signum

    @property
    def name(self) -> str:
        """The first signal's name (``SIGINT``), or '' before any."""
        return signal.Signals(self.signum).name if self.signum is not None else ""

    def install(self) -> SignalLatch:
        for sig in self.SIGNALS:
            signal.signal(sig, self._handler)
        return self
