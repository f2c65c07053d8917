"""Shared pytest fixtures: an isolated rclpy context and DDS domain per test.

Every ROS test gets its own ``rclpy.Context`` initialised on a domain id that no other test,
worker or pytest run on this machine holds meanwhile (``support.domains``: a lock file per
id), and child processes get the same domain through ``ros_env``; discovery is always
localhost-only, so test runs on one machine never hear each other or the network. Waiting is
by condition (``spin_until``), never by sleeping.
"""

from __future__ import annotations

import itertools
import os

import pytest

from support.domains import TEST_DOMAINS, reserved_domains
from support.ros import ros_available_reason, spin_until  # noqa: F401  (re-exported helper)

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

# Where each test starts looking for a free id: spread by pid, then one step per test, so a
# domain a test just left (whose processes may still be ending) is not the next one taken.
_search_starts = itertools.count(os.getpid() * 7)


@pytest.fixture
def ros_domain_id():
    """A DDS domain id of this test's own (1..100; 0 is everyone's default), held until the
    test ends."""
    with reserved_domains(1, domains=TEST_DOMAINS, start=next(_search_starts)) as [domain]:
        yield domain


@pytest.fixture
def ros_env(ros_domain_id) -> dict[str, str]:
    """Environment for child processes: same domain as the test, localhost-only discovery."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(ros_domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.fixture
def ros_context(ros_domain_id):
    """An initialised rclpy context on this test's domain; shut down after the test."""
    reason = ros_available_reason()
    if reason and os.environ.get("HELIX_REQUIRE_ROS"):
        pytest.fail(reason)  # under `make test` a missing build is an error, not a skip
    if reason:
        pytest.skip(reason)
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)
