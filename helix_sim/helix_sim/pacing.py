"""How the simulator paces sim time against wall time (ROS-free): the real-time factor with a
bounded backlog, and lockstep.

- :class:`Pacing`: at a tick, sim time may run up to ``real_time_factor`` x the wall time
  since an anchor. A tick more than ``max_backlog_wall_s`` late (a loaded machine) drops the
  backlog instead of racing to catch up, so the factor is an upper bound.
- :class:`Lockstep`: after a pose, sim time holds until the rates answer it or
  ``timeout_s`` of wall time passes. Rates that name the pose they answer (its stamp) release
  only that pose's hold, so a late answer to an older pose is not taken for the new one's.

Times in seconds: ``wall_s`` a steady (monotonic) clock, ``sim_s`` sim time.
"""

from __future__ import annotations

import math

#: Two sim times closer than this are the same instant (float sums of steps).
TIME_EPS_S = 1e-9


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return value


class Pacing:
    """Sim time allowed at a tick: ``real_time_factor`` x wall time since the anchor."""

    def __init__(self, real_time_factor: float, max_backlog_wall_s: float = 0.1):
        self.real_time_factor = _positive("real_time_factor", real_time_factor)
        self.max_backlog_wall_s = _positive("max_backlog_wall_s", max_backlog_wall_s)
        self._anchor: tuple[float, float] | None = None  # (wall_s, sim_s)

    def anchor(self) -> None:
        """Tie sim time to wall time afresh at the next :meth:`target_s`."""
        self._anchor = None

    def target_s(self, wall_s: float, sim_s: float) -> tuple[float, float]:
        """``(target_sim_s, dropped_wall_s)``: how far sim time may run now, and the backlog
        [wall s] dropped at this tick (0 when sim time was not too far behind)."""
        if self._anchor is None:
            self._anchor = (wall_s, sim_s)
        anchor_wall_s, anchor_sim_s = self._anchor
        rtf = self.real_time_factor
        behind_wall_s = wall_s - anchor_wall_s - (sim_s - anchor_sim_s) / rtf
        dropped_wall_s = 0.0
        if behind_wall_s > self.max_backlog_wall_s:
            dropped_wall_s = behind_wall_s
            anchor_wall_s, anchor_sim_s = wall_s - self.max_backlog_wall_s, sim_s
            self._anchor = (anchor_wall_s, anchor_sim_s)
        return anchor_sim_s + (wall_s - anchor_wall_s) * rtf, dropped_wall_s


class Lockstep:
    """Holds sim time after a pose until the answer comes or ``timeout_s`` of wall time."""

    def __init__(self, timeout_s: float):
        self.timeout_s = _positive("lockstep_timeout_s", timeout_s)
        self._since_wall_s: float | None = None
        self._pose_stamp: object = None

    @property
    def awaiting(self) -> bool:
        return self._since_wall_s is not None

    def wait(self, wall_s: float, pose_stamp: object = None) -> None:
        """The pose stamped ``pose_stamp`` (any comparable value, e.g. ``(sec, nanosec)``)
        left at ``wall_s``: hold sim time until :meth:`answer`."""
        self._since_wall_s = wall_s
        self._pose_stamp = pose_stamp

    def answer(self, answered_stamp: object = None) -> bool:
        """Rates came; True if they released the hold (step on at once). Rates that say which
        pose they answer (``answered_stamp``) release only the hold of that pose; rates that
        do not (None) release any."""
        if self._since_wall_s is None:
            return False
        if answered_stamp is not None and answered_stamp != self._pose_stamp:
            return False
        self._since_wall_s = None
        return True

    def blocked(self, wall_s: float) -> tuple[bool, float | None]:
        """``(holding, timed_out_after_s)``: whether sim time must still hold at ``wall_s``;
        when a hold just timed out, how long it waited [wall s] (it is released then)."""
        if self._since_wall_s is None:
            return False, None
        waited_s = wall_s - self._since_wall_s
        if waited_s < self.timeout_s:
            return True, None
        self._since_wall_s = None
        return False, waited_s
