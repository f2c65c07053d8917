"""DDS domains reserved across every process on this machine, for the graph tests that run
many graphs or long ones (the signal trials, the Fig. 6 graph runs).

``conftest.py`` spreads tests over domains 1..100 by pid, which every pytest run of every
checkout on the machine shares: on a busy machine two runs can meet in one domain, and a
stranger's simulator then feeds our controller (seen once: a pose stamped 0 s in the middle of
a Fig. 6 run, 'pose stamp out of order'). These domains, 201..232 (away from those and from
the main job's 101..200), are taken with a lock file each, so no two holders share one.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
import time
from pathlib import Path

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
def reserved_domains(count: int, timeout_s: float = 300.0):
    """Yield ``count`` domain ids no other holder on this machine has; released on exit."""
    held: dict[int, object] = {}
    deadline = time.monotonic() + timeout_s
    try:
        while len(held) < count:
            for domain in PRIVATE_DOMAINS:
                if len(held) == count:
                    break
                if domain not in held:
                    handle = _try_lock(domain)
                    if handle is not None:
                        held[domain] = handle
            if len(held) < count:
                if time.monotonic() > deadline:
                    raise TimeoutError(f"no {count} free DDS domains in {PRIVATE_DOMAINS}")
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
