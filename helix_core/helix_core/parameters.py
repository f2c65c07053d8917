"""The one parameter-spec type of helix (ROS-free).

Every tunable value of the plant, the sensor, the mission and the nodes is described once, by a
:class:`ParamSpec`: name, type, unit, default, description, a finite range (or choices) and
whether a change needs a restart. From the specs come the dataclass checks of the cores, the
``--param NAME=VALUE`` parsing of every command line, the ROS parameter descriptors of every
node (:mod:`helix_ros.parameters`: static type, ``FloatingPointRange`` / ``IntegerRange``,
``read_only``), the shipped YAML files and the docs tables.

Types (``type_name``): ``float``, ``int``, ``bool``, ``str`` and ``float[N]`` (N floats, each in
the range). Integers are accepted for floats; booleans never count as numbers.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import MISSING as _MISSING
from dataclasses import dataclass

_TRUE = ("true", "1", "yes", "on")
_FALSE = ("false", "0", "no", "off")


@dataclass(frozen=True)
class ParamSpec:
    """One parameter.

    Attributes
    ----------
    name : str
    type_name : str
        ``float``, ``int``, ``bool``, ``str`` or ``float[N]``.
    default : object
        A valid value (tuples for arrays).
    description : str
        What it does; the unit is added by :meth:`describe`.
    unit : str
        SI unit (``""`` for none).
    low, high : float or None
        Finite bounds of a number (each element of an array); both inclusive unless
        ``low_exclusive``. Every number has both.
    low_exclusive : bool
        The value must be strictly above ``low`` (e.g. a gain > 0).
    choices : tuple of str
        The allowed values of a string.
    read_only : bool
        A change needs a restart (ROS: declared read-only; set it with ``-p`` or a params file).
    """

    name: str
    type_name: str
    default: object
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    low_exclusive: bool = False
    choices: tuple[str, ...] = ()
    read_only: bool = False

    def __post_init__(self) -> None:
        numeric = self.type_name in ("float", "int") or self.is_array
        if numeric and not (
            self.low is not None
            and self.high is not None
            and math.isfinite(self.low)
            and math.isfinite(self.high)
            and self.low < self.high
        ):
            raise ValueError(f"{self.name}: a number needs finite bounds low < high")
        if self.type_name == "str" and not self.choices and self.low is not None:
            raise ValueError(f"{self.name}: a string has choices, not bounds")
        self.check(self.default)

    @property
    def is_array(self) -> bool:
        return self.type_name.startswith("float[")

    @property
    def size(self) -> int:
        """Number of elements of a ``float[N]`` (1 for scalars)."""
        return int(self.type_name[6:-1]) if self.is_array else 1

    def range_text(self) -> str:
        """``(0, 100]``, ``[0, 1]`` or ``one of a, b`` ("" for free strings and bools)."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        if self.low is None:
            return ""
        return f"{'(' if self.low_exclusive else '['}{self.low:g}, {self.high:g}]"

    def describe(self) -> str:
        """The description with its unit and range, as ROS descriptors and ``--help`` show it."""
        unit = f" [{self.unit}]" if self.unit else ""
        bounds = self.range_text()
        return f"{self.description}{unit}" + (f"; {bounds}" if bounds else "")

    def _number(self, label: str, value) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{label} must be a number, got {value!r}")
        number = float(value)
        assert self.low is not None and self.high is not None
        above = number > self.low if self.low_exclusive else number >= self.low
        if not (math.isfinite(number) and above and number <= self.high):
            unit = f" {self.unit}" if self.unit else ""
            raise ValueError(f"{label} must be in {self.range_text()}{unit}, got {value!r}")
        return number

    def check(self, value):
        """``value`` as this parameter's type (tuples for arrays), or ``ValueError`` naming it."""
        if self.type_name == "float":
            return self._number(self.name, value)
        if self.type_name == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"{self.name} must be an integer, got {value!r}")
            return int(self._number(self.name, value))
        if self.type_name == "bool":
            if not isinstance(value, bool):
                raise ValueError(f"{self.name} must be true or false, got {value!r}")
            return value
        if self.type_name == "str":
            if not isinstance(value, str):
                raise ValueError(f"{self.name} must be a string, got {value!r}")
            if self.choices and value not in self.choices:
                raise ValueError(
                    f"{self.name} must be one of {', '.join(self.choices)}, got {value!r}"
                )
            return value
        if (
            isinstance(value, (str, bytes))
            or not hasattr(value, "__len__")
            or len(value) != self.size
        ):
            raise ValueError(f"{self.name} must be {self.size} numbers, got {value!r}")
        return tuple(self._number(f"{self.name}[{k}]", v) for k, v in enumerate(value))

    def parse(self, value):
        """A command-line string (``"0.05"``, ``"true"``, ``"0,0.05,0"``, ``"[0, 0.05, 0]"``)
        as a checked value; a typed value is only checked."""
        if not isinstance(value, str) or self.type_name == "str":
            return self.check(value.strip() if isinstance(value, str) else value)
        text = value.strip()
        try:
            if self.type_name == "float":
                parsed: object = float(text)
            elif self.type_name == "int":
                parsed = int(text)
            elif self.type_name == "bool":
                if text.lower() not in _TRUE + _FALSE:
                    raise ValueError
                parsed = text.lower() in _TRUE
            else:
                parsed = tuple(float(p) for p in text.strip("[]()").replace(",", " ").split())
        except ValueError:
            raise ValueError(f"{self.name}: cannot read {value!r} as {self.type_name}") from None
        return self.check(parsed)


def by_name(specs: Iterable[ParamSpec]) -> dict[str, ParamSpec]:
    """``{name: spec}``; raises ``ValueError`` on a name defined twice."""
    table: dict[str, ParamSpec] = {}
    for spec in specs:
        if spec.name in table:
            raise ValueError(f"parameter {spec.name} is defined twice")
        table[spec.name] = spec
    return table


def parse_overrides(
    specs: Mapping[str, ParamSpec], overrides: Mapping[str, object], what: str = "parameter"
) -> dict[str, object]:
    """``{name: checked value}`` of ``overrides`` (strings or typed values).

    Raises ``ValueError`` naming an unknown entry (with the known names) or a bad value.
    """
    unknown = sorted(set(overrides) - set(specs))
    if unknown:
        raise ValueError(f"unknown {what}(s) {', '.join(unknown)}; known: {', '.join(specs)}")
    return {name: specs[name].parse(value) for name, value in overrides.items()}


def check_fields(instance, specs: Iterable[ParamSpec]) -> None:
    """Check and normalise the fields of a frozen dataclass named like ``specs`` (for
    ``__post_init__``): each becomes its checked value, or ``ValueError`` names it."""
    for spec in specs:
        object.__setattr__(instance, spec.name, spec.check(getattr(instance, spec.name)))


def field_spec(
    cls, name: str, type_name: str, description: str, unit: str = "", **limits
) -> ParamSpec:
    """The spec of dataclass field ``cls.name``, with its default taken from the class
    (``limits``: ``low``, ``high``, ``low_exclusive``, ``choices``, ``read_only``)."""
    field = cls.__dataclass_fields__[name]
    default = field.default if field.default_factory is _MISSING else field.default_factory()
    return ParamSpec(name, type_name, default, description, unit, **limits)


# -- rendering: docs tables and parameter files -------------------------------------------------

_ROS_TYPE_NAMES = {"float": "double", "int": "integer", "bool": "bool", "str": "string"}


def ros_type_name(spec: ParamSpec) -> str:
    """``double``, ``integer``, ``bool``, ``string`` or ``double[N]``."""
    return f"double[{spec.size}]" if spec.is_array else _ROS_TYPE_NAMES[spec.type_name]


def value_text(value) -> str:
    """A value as YAML / ``-p name:=VALUE`` writes it (floats keep their dot)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(value_text(float(v)) for v in value) + "]"
    if isinstance(value, str):
        return f'"{value}"'
    return str(value)


def markdown_table(specs: Iterable[ParamSpec]) -> str:
    """The docs table of ``specs``: name, ROS type, unit, default, range, meaning."""
    rows = ["| name | type | unit | default | range | meaning |", "|---|---|---|---|---|---|"]
    for spec in specs:
        default = value_text(spec.default)
        if spec.unit == "rad" and isinstance(spec.default, float) and spec.default:
            default += f" ({math.degrees(spec.default):.4g} deg)"
        meaning = spec.description.replace("|", "\\|")
        if spec.read_only:
            meaning += " (read-only: set at start-up)"
        rows.append(
            f"| `{spec.name}` | {ros_type_name(spec)} | {spec.unit or '-'} | `{default}` | "
            f"{spec.range_text().replace('|', '/') or '-'} | {meaning} |"
        )
    return "\n".join(rows)


def parameters_yaml(specs: Iterable[ParamSpec], title: str) -> str:
    """A ROS 2 params file (``/**: ros__parameters:``) with every default, commented."""
    lines = [
        f"# {title}",
        "# Generated from the parameter specs by tests/support/nodes_doc.py; every value here",
        "# is the default. Use: --ros-args --params-file THIS_FILE (edit a copy).",
        "/**:",
        "  ros__parameters:",
    ]
    for spec in specs:
        lines.append(f"    # {spec.describe()}")
        lines.append(f"    {spec.name}: {value_text(spec.default)}")
    return "\n".join(lines) + "\n"


def help_text(specs: Iterable[ParamSpec], title: str) -> str:
    """The ``--help`` block of ``specs`` for a command's ``--param NAME=VALUE``: name, type,
    default, then the description with unit and range."""
    lines = [f"{title} (--param NAME=VALUE; vectors as X,Y,Z):"]
    for spec in specs:
        lines.append(
            f"  {spec.name:<28} {spec.type_name:<8} default {value_text(spec.default):<22.22}"
            f" {spec.describe()}"
        )
    return "\n".join(lines)
