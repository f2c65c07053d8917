"""A child's lifeline to its supervisor: the child stops when the supervisor is gone, however
the supervisor ended (SIGKILL, an out-of-memory kill, a crash). Standard library only.

Why: each child of :mod:`helix_bringup.supervisor` runs in a session of its own, so that a
terminal's Ctrl-C reaches the supervisor only (which then sends each child exactly one
SIGINT). A supervisor that could not run its stop therefore left its nodes running on their
DDS domain, where the next run met their poses and rates.

How: the supervisor makes a pipe (:class:`Lifeline`) and keeps its write end; each child
inherits the read end, whose number is in :data:`ENVIRONMENT_VARIABLE`. Nothing is ever
written: a read returns (end of file) once no process holds the write end, i.e. once the
supervisor process has exited. :func:`watch` waits for that on a daemon thread and then
interrupts its own process as a Ctrl-C would (SIGINT), so the stop is the tested one. A
process the supervisor forked without ``exec`` (``multiprocessing`` with ``fork``) would
hold the write end too, and the lifeline would end with the last of them.
"""

from __future__ import annotations

import os
import signal
import stat
import threading
from collections.abc import Callable

#: Names the inherited read end of the supervisor's pipe (a file descriptor number).
ENVIRONMENT_VARIABLE = "HELIX_LIFELINE_FD"


class Lifeline:
    """The supervisor's end: a pipe whose read end its children inherit (both ends are
    close-on-exec in this process; ``subprocess`` passes the read end on through
    :attr:`pass_fds`)."""

    def __init__(self) -> None:
        self._read_fd, self._write_fd = os.pipe()

    @property
    def pass_fds(self) -> tuple[int]:
        """For ``subprocess.Popen(pass_fds=...)``."""
        return (self._read_fd,)

    @property
    def environment(self) -> dict[str, str]:
        """The variable to add to a child's environment."""
        return {ENVIRONMENT_VARIABLE: str(self._read_fd)}

    def close(self) -> None:
        """Close both ends: the children still holding the read end see it end."""
        for fd in (self._read_fd, self._write_fd):
            try:
                os.close(fd)
            except OSError:
                pass  # closed already


def watch(log: Callable[[str], None]) -> None:
    """If this process was given a lifeline, send this process SIGINT once the supervisor is
    gone, after ``log``-ging why; nothing without one. A variable that names no inherited
    pipe (set by hand, or inherited without the descriptor) is ``log``-ged and ignored.

    The variable is taken out of the environment, so that this process's own children do not
    look for a descriptor they did not inherit.
    """
    value = os.environ.pop(ENVIRONMENT_VARIABLE, None)
    if value is None:
        return
    try:
        fd = int(value)
        is_pipe = stat.S_ISFIFO(os.fstat(fd).st_mode)
    except (ValueError, OSError):
        is_pipe = False
    if not is_pipe:
        log(f"{ENVIRONMENT_VARIABLE}={value!r} names no inherited pipe: no lifeline to watch")
        return
    os.set_inheritable(fd, False)

    def wait_for_end_of_file() -> None:
        try:
            while os.read(fd, 1):
                pass  # nothing is written; end of file is the news
        except OSError:
            pass
        log("the supervisor is gone (its lifeline closed): stopping as on SIGINT")
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=wait_for_end_of_file, name="helix-lifeline", daemon=True).start()
