"""Core parameter specs <-> ROS 2 parameters (descriptors, defaults, checked values).

The cores describe their parameters with spec tuples whose entries have ``name``,
``type_name``, ``unit``, ``default`` and ``description``; ``type_name`` is ``float``, ``int``,
``bool``, ``str`` or ``float[N]`` (a DOUBLE_ARRAY of N values).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rcl_interfaces.msg import ParameterDescriptor


@dataclass(frozen=True)
class NodeParameter:
    """A parameter of a node itself (not of a core); same fields as the cores' specs."""

    name: str
    type_name: str
    unit: str
    default: object
    description: str


def parameter_descriptor(spec) -> ParameterDescriptor:
    """The ``ParameterDescriptor`` of a spec: description with the unit, dynamic typing (so
    ``-p real_time_factor:=5`` is accepted as 5.0; the node's set-callback checks types)."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    choices = getattr(spec, "choices", ())
    extra = f" (one of: {', '.join(choices)})" if choices else ""
    return ParameterDescriptor(
        name=spec.name, description=f"{spec.description}{unit}{extra}", dynamic_typing=True
    )


def parameter_default(spec):
    """The default of a spec as a ROS parameter value (tuples become lists)."""
    if isinstance(spec.default, tuple):
        return [float(v) for v in spec.default]
    return spec.default


def parameter_value(spec, value):
    """The core value of ROS parameter ``value`` for ``spec``; raises ``ValueError`` with a
    reason for the wrong type, a wrong array length or non-finite numbers.

    Integers are accepted for ``float`` (and integer arrays for ``float[N]``); booleans never
    count as numbers.
    """
    type_name = spec.type_name
    if type_name == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{spec.name} must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"{spec.name} must be finite, got {value!r}")
        return value
    if type_name == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"{spec.name} must be an integer, got {value!r}")
        return int(value)
    if type_name == "bool":
        if not isinstance(value, bool):
            raise ValueError(f"{spec.name} must be true or false, got {value!r}")
        return value
    if type_name == "str":
        if not isinstance(value, str):
            raise ValueError(f"{spec.name} must be a string, got {value!r}")
        return value
    if type_name.startswith("float[") and type_name.endswith("]"):
        size = int(type_name[6:-1])
        if (
            isinstance(value, (str, bytes))
            or not hasattr(value, "__len__")
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
        ):
            raise ValueError(f"{spec.name} must be an array of {size} numbers, got {value!r}")
        values = tuple(float(v) for v in value)
        if len(values) != size:
            raise ValueError(f"{spec.name} must have {size} values, got {len(values)}")
        if not all(map(math.isfinite, values)):
            raise ValueError(f"{spec.name} must be finite, got {list(values)}")
        return values
    raise ValueError(f"{spec.name}: unknown parameter type {type_name!r}")  # pragma: no cover
