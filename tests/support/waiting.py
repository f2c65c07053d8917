"""Waiting for a condition by polling it, with a deadline (for tests that have nothing to
spin; with an executor use :func:`support.ros.spin_until`)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def wait_until(predicate: Callable[[], T], timeout_s: float, step_s: float = 0.02) -> T:
    """Call ``predicate()`` every ``step_s`` [s] until its result is truthy or ``timeout_s``
    [s] has passed; return its last result."""
    deadline = time.monotonic() + timeout_s
    while True:
        result = predicate()
        if result or time.monotonic() > deadline:
            return result
        time.sleep(step_s)
