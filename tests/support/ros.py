"""Helpers for ROS tests: availability check and spin-until-condition."""

from __future__ import annotations

import time
from collections.abc import Callable


def ros_available_reason() -> str:
    """Empty when rclpy and the built helix_msgs import; otherwise why ROS tests are skipped."""
    try:
        import rclpy  # noqa: F401

        import helix_msgs.msg  # noqa: F401
    except ImportError as error:
        return f"ROS tests need rclpy and the built workspace (run them with `make test`): {error}"
    return ""


def spin_until(
    executor, predicate: Callable[[], bool], timeout_s: float, step_s: float = 0.02
) -> bool:
    """Spin ``executor`` until ``predicate()`` holds or ``timeout_s`` passes; return the result."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=step_s)
    return True
