"""Parameter specs (:class:`helix_core.parameters.ParamSpec`) as ROS 2 parameters.

Every helix node declares its parameters from specs with :func:`declare`: a static type (so
``ros2 param set /helix/controller p_gain 60`` is refused, ``60.0`` accepted), a
``FloatingPointRange`` / ``IntegerRange`` (``ros2 param describe`` shows it; rclpy refuses a
value outside it), ``read_only`` where a change needs a restart, and the description with its
unit. :func:`checked_changes` validates a set-request against the same specs (an exclusive
lower bound, array elements and string choices, which a descriptor cannot express).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from helix_core.parameters import ParamSpec

_TYPES = {
    "float": Parameter.Type.DOUBLE,
    "int": Parameter.Type.INTEGER,
    "bool": Parameter.Type.BOOL,
    "str": Parameter.Type.STRING,
}


def parameter_type(spec: ParamSpec) -> Parameter.Type:
    """The ROS parameter type of a spec (``float[N]`` is a DOUBLE_ARRAY)."""
    return Parameter.Type.DOUBLE_ARRAY if spec.is_array else _TYPES[spec.type_name]


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The ``ParameterDescriptor`` of a spec: static type, range, read-only, description."""
    result = ParameterDescriptor(
        name=spec.name,
        type=parameter_type(spec).value,
        description=spec.describe(),
        read_only=spec.read_only,
    )
    if spec.low is not None and spec.high is not None and spec.type_name == "float":
        result.floating_point_range = [
            FloatingPointRange(from_value=spec.low, to_value=spec.high, step=0.0)
        ]
    elif spec.low is not None and spec.high is not None and spec.type_name == "int":
        result.integer_range = [
            IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)
        ]
    if spec.is_array or spec.low_exclusive or spec.choices:
        result.additional_constraints = spec.range_text() + (
            " (each element)" if spec.is_array else ""
        )
    return result


def ros_default(spec: ParamSpec):
    """The default as a ROS parameter value (tuples become lists of floats)."""
    if spec.is_array:
        return [float(v) for v in spec.default]  # type: ignore[attr-defined]
    return spec.default


def declare(node: Node, specs: Iterable[ParamSpec]) -> dict[str, object]:
    """Declare every spec on ``node``; return ``{name: checked value}``.

    Raises ``ValueError`` with a one-line reason for a start-up value (``-p`` or a params
    file) of the wrong type or out of range, which :func:`helix_ros.node_main.run_node` turns
    into one fatal log line and exit status 2.
    """
    values = {}
    for spec in specs:
        try:
            node.declare_parameter(spec.name, ros_default(spec), descriptor(spec))
        except ParameterException as error:
            raise ValueError(f"{spec.name}: {error}") from None
        values[spec.name] = spec.check(_python(node.get_parameter(spec.name).value))
    return values


def _python(value):
    """ROS array values (array.array, lists) as tuples."""
    return tuple(value) if hasattr(value, "__len__") and not isinstance(value, str) else value


def checked_changes(
    specs: Mapping[str, ParamSpec], parameters: Iterable[Parameter], current: Mapping[str, object]
) -> dict[str, object]:
    """``current`` with the changes of a set-request applied, each checked by its spec.

    Parameters this node does not own (``use_sim_time``) are passed over. Raises
    ``ValueError`` with the reason for the first bad value.
    """
    values = dict(current)
    for parameter in parameters:
        spec = specs.get(parameter.name)
        if spec is not None:
            values[parameter.name] = spec.check(_python(parameter.value))
    return values
