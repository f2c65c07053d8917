"""The controller's pose gate (ROS-free): which poses may reach the mission.

A pose passes when its frame is the world frame, its stamp is newer than the last pose that
passed and not more than ``max_future_s`` ahead of the node clock, and its position lies in
the workspace box grown by ``workspace_margin_m`` on every side (the robot may overshoot the
box a little; a pose far outside it is a broken localizer, not a place to fly from). The
finiteness and quaternion checks come before, in :func:`helix_ros.messages.checked_pose`.

:meth:`PoseGate.act_time_s` says until when the estimator may predict a pose that passed: the
node clock's now, unless the stamp is more than ``max_latency_s`` behind it (or ahead of it),
which is a localizer clock not synchronised with the node's, not a latency; then the stamp
itself (no latency compensation).

Frames and units: positions in metres, world frame; times in seconds of the node clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class GateLimits:
    """What a pose must satisfy (the controller's parameters of the same names)."""

    world_frame: str = "world"
    max_future_s: float = 0.5
    max_latency_s: float = 1.0
    workspace_min_m: tuple[float, float, float] = (-0.05, -0.05, -0.05)
    workspace_max_m: tuple[float, float, float] = (0.05, 0.05, 0.05)
    workspace_margin_m: float = 0.01

    def in_workspace(self, position_m, margin_m: float = 0.0) -> bool:
        """True when every coordinate lies within the box grown by ``margin_m``."""
        return all(
            low - margin_m <= p <= high + margin_m
            for low, p, high in zip(self.workspace_min_m, position_m, self.workspace_max_m)
        )

    def workspace_text(self, margin_m: float = 0.0) -> str:
        low = [round(v - margin_m, 9) for v in self.workspace_min_m]
        high = [round(v + margin_m, 9) for v in self.workspace_max_m]
        return f"{low} .. {high} m"


class PoseGate:
    """Checks each pose against :class:`GateLimits` and the last pose that passed.

    ``admit`` raises ``ValueError`` with a one-line reason (no prefix: the node adds
    ``bad pose:``) and changes nothing then; on success it remembers the stamp.
    """

    def __init__(self, limits: GateLimits):
        self.limits = limits
        self._last_stamp_s: float | None = None

    @property
    def last_stamp_s(self) -> float | None:
        """Stamp of the last pose that passed [s]; ``None`` after :meth:`restart`."""
        return self._last_stamp_s

    def restart(self) -> None:
        """Take the next pose whatever its stamp (a restarted source starts its clock again)."""
        self._last_stamp_s = None

    def admit(self, frame_id: str, stamp_s: float, position_m, now_s: float) -> None:
        """Pass or refuse one pose measured at ``stamp_s`` when the node clock says ``now_s``.

        ``now_s <= 0`` (sim time not started) skips the future check.
        """
        limits = self.limits
        if frame_id != limits.world_frame:
            raise ValueError(
                f"pose frame '{frame_id}' is not the world frame '{limits.world_frame}'"
            )
        if not math.isfinite(stamp_s):
            raise ValueError(f"pose stamp is not finite: {stamp_s!r}")
        last = self._last_stamp_s
        if last is not None and stamp_s <= last:
            raise ValueError(
                f"pose stamp out of order: {stamp_s:.9f} s is not after the "
                f"last good pose's {last:.9f} s"
            )
        if now_s > 0.0 and stamp_s - now_s > limits.max_future_s:
            raise ValueError(
                f"pose stamp {stamp_s - now_s:.3f} s in the future of the "
                f"node clock (max_future_s {limits.max_future_s:g})"
            )
        if not limits.in_workspace(position_m, limits.workspace_margin_m):
            raise ValueError(
                f"position {[float(v) for v in position_m]} m is outside the workspace "
                f"{limits.workspace_text(limits.workspace_margin_m)} "
                f"(workspace_min_m/workspace_max_m + workspace_margin_m "
                f"{limits.workspace_margin_m:g})"
            )
        self._last_stamp_s = stamp_s

    def act_time_s(self, stamp_s: float, now_s: float) -> tuple[float, bool]:
        """``(time the rates act [s], clocks agree)`` for a pose stamped ``stamp_s`` that passed
        at node time ``now_s``: ``max(now_s, stamp_s)`` while the stamp is at most
        ``max_latency_s`` old; ``stamp_s`` and ``False`` beyond (no latency compensation)."""
        if now_s - stamp_s > self.limits.max_latency_s:
            return stamp_s, False
        return max(now_s, stamp_s), True
