"""A parameter refusal, checked the same way on every node."""

from __future__ import annotations


def assert_refused(node, name: str, value, reason: str) -> None:
    """Setting ``name`` to ``value`` fails with ``reason`` in the result and changes nothing;
    a description with the range stays visible (``ros2 param describe``)."""
    from rclpy.parameter import Parameter

    before = node.get_parameter(name).value
    [result] = node.set_parameters([Parameter(name, value=value)])
    assert not result.successful
    assert reason in result.reason, result.reason
    assert node.get_parameter(name).value == before
    [descriptor] = node.describe_parameters([name])
    assert descriptor.description
