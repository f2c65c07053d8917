"""Stale-pose watchdog (ROS-free): FAULT when no good pose has come for a while.

The controller runs one on the node clock (sim time under ``use_sim_time``) and one on the
steady wall clock (for when ``/clock`` stops and the node clock with it). Each is fed on every
good pose and ticked by a timer. Silence is counted from the first tick that finds no new
pose, not from the pose's own time: so a clock that jumps forward between a pose and the next
tick (a ``/clock`` backlog handled after a flood of poses), or a tick that runs late because the
executor was busy with poses, cannot fault a stream of good poses. A real stop is reported
after ``timeout_s`` plus at most one tick period.
"""

from __future__ import annotations

import math


class PoseWatchdog:
    """``feed()`` on every good pose, ``tick(now_s)`` from a timer on one clock.

    Parameters
    ----------
    timeout_s : float
        Silence [s] on this clock after which :meth:`tick` reports the pose stale; 0 = off.
    """

    def __init__(self, timeout_s: float):
        self.timeout_s = timeout_s
        self._fed = False
        self._quiet_since_s: float | None = None
        self._last_tick_s = -math.inf

    @property
    def timeout_s(self) -> float:
        return self._timeout_s

    @timeout_s.setter
    def timeout_s(self, value: float) -> None:
        if not math.isfinite(value) or value < 0.0:
            raise ValueError(f"watchdog timeout must be finite and >= 0, got {value!r}")
        self._timeout_s = float(value)

    def feed(self) -> None:
        """A good pose has come."""
        self._fed = True

    def tick(self, now_s: float) -> float | None:
        """The silence [s] when it exceeds the timeout (stale), else ``None``.

        The first tick, a tick after a feed, and a tick whose clock went back (a restarted
        simulator's sim time) start the count again from ``now_s``.
        """
        fed, self._fed = self._fed, False
        went_back = now_s < self._last_tick_s
        self._last_tick_s = now_s
        if fed or went_back or self._quiet_since_s is None:
            self._quiet_since_s = now_s
            return None
        silent_s = now_s - self._quiet_since_s
        if self._timeout_s > 0.0 and silent_s > self._timeout_s:
            return silent_s
        return None
