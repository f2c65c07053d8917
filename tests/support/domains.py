"""DDS domains reserved across every process on this machine: a lock file each, so no two
holders share one, whichever pytest run, worker or checkout they belong to.

Two ranges, away from the main job's 101..200: every ROS test's own domain
(``conftest.ros_domain_id``, :data:`TEST_DOMAINS`, held for the test) and the domains of the
graph tests that run many graphs or long ones (the signal trials, the Fig. 6 graph runs,
:data:`PRIVATE_DOMAINS`). Before the locks, tests were spread over 1..100 by pid, and two runs
on a busy machine once met in one domain: a stranger's simulator fed our controller (a pose
stamped 0 s in the middle of a Fig. 6 run, 'pose stamp out of order').
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
import time
from pathlib import Path

TEST_DOMAINS = range(1, 101)
PRIVATE_DOMAINS = range(201, 233)  # 232 is the highest id the default port mapping allows
_LOCK_DIR = Path(tempfile.gettempdir())


def _try_lock(domain: int):
    handle = open(_LOCK_DIR / f"helix-dds-domain-{domain}.lock", "w")
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        handle.close()
        return None
    return handle


@contextlib.contextmanager
def reserved_domains(
    count: int, timeout_s: float = 300.0, domains: range = PRIVATE_DOMAINS, start: int = 0
):
    """Yield ``count`` ids of ``domains`` that no other holder on this machine has, tried from
    position ``start`` on (cyclically); released on exit."""
    held: dict[int, object] = {}
    deadline = time.monotonic() + timeout_s
    order = [domains[(start + k) % len(domains)] for k in range(len(domains))]
    try:
        while len(held) < count:
            for domain in order:
                if len(held) == count:
                    break
                if domain not in held:
                    handle = _try_lock(domain)
                    if handle is not None:
                        held[domain] = handle
            if len(held) < count:
                if time.monotonic() > deadline:
                    raise TimeoutError(f"no {count} free DDS domains in {domains}")
                time.sleep(0.5)  # others hold them: wait for a release (bounded above)
        yield sorted(held)
    finally:
        for handle in held.values():
            handle.close()  # closing the file drops the lock


@contextlib.contextmanager
def private_ros():
    """An rclpy context and a child environment on a reserved domain: ``(context, env)``."""
    import rclpy
    from rclpy.context import Context

    with reserved_domains(1) as [domain]:
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        env["PYTHONUNBUFFERED"] = "1"
        try:
            yield context, env
        finally:
            rclpy.try_shutdown(context=context)
