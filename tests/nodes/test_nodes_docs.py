"""docs/nodes.md and the shipped parameter files match the code; its `ros2 topic pub` line
produces a goal the controller takes."""

from __future__ import annotations

import re
import shlex

import numpy as np
import pytest

from support import nodes_doc


def test_parameter_tables_and_yaml_files_are_generated_from_the_specs():
    pytest.importorskip("rclpy")
    assert nodes_doc.main(["--check"]) == 0, "run: python tests/support/nodes_doc.py"


def test_every_parameter_is_in_the_yaml_files():
    pytest.importorskip("rclpy")
    yaml = pytest.importorskip("yaml")
    for path, specs in (
        (nodes_doc.SIM_YAML, nodes_doc.simulator_specs()),
        (nodes_doc.CONTROLLER_YAML, nodes_doc.controller_specs()),
    ):
        loaded = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
        assert list(loaded) == [spec.name for spec in specs]


def _set_fields(msg, values: dict):
    for name, value in values.items():
        assert hasattr(msg, name), f"{type(msg).__name__} has no field {name!r}"
        if isinstance(value, dict):
            _set_fields(getattr(msg, name), value)
        else:
            setattr(msg, name, type(getattr(msg, name))(value))


@pytest.mark.ros
def test_documented_ros2_topic_pub_line_gives_the_fig6_goal(ros_context):
    yaml = pytest.importorskip("yaml")
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from helix_control.controller_node import ControllerNode
    from helix_msgs.msg import Goal as GoalMsg
    from support.probe import Probe, spinning
    from support.ros import spin_until

    line = next(
        text
        for text in nodes_doc.DOC.read_text().splitlines()
        if text.startswith("ros2 topic pub --once")
    )
    words = shlex.split(line)
    options = dict(re.findall(r"--(qos-\w+) (\w+)", line))
    topic, type_name, values = words[-3:]
    assert topic == "/helix/goal" and type_name == "helix_msgs/msg/Goal"
    assert options == {"qos-durability": "transient_local", "qos-reliability": "reliable"}
    msg = GoalMsg()
    _set_fields(msg, yaml.safe_load(values))
    # What `ros2 topic pub` makes of those options: system default plus the two overrides.
    qos = QoSProfile(
        depth=10,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        reliability=ReliabilityPolicy.RELIABLE,
    )
    controller = ControllerNode(context=ros_context)
    probe = Probe(ros_context, namespace="/")
    publisher = probe.create_publisher(GoalMsg, topic, qos)
    with spinning(ros_context, controller, probe) as executor:
        assert spin_until(executor, lambda: publisher.get_subscription_count() > 0, 10.0)
        publisher.publish(msg)
        assert spin_until(executor, lambda: controller.mission.goal is not None, 10.0)
    goal = controller.mission.goal
    np.testing.assert_allclose(goal.position_m, (-0.010, -0.015, 0.020))
    np.testing.assert_allclose(goal.approach, np.array((4.0, 7.0, -4.0)) / 9.0, atol=1e-15)
