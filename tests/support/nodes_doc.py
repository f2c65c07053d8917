"""Generated parts of docs/nodes.md and README.md and the shipped parameter YAML files, from
the spec tuples.

    python tests/support/nodes_doc.py            # rewrite the generated blocks and YAML files
    python tests/support/nodes_doc.py --check    # exit 1 if any is out of date

The parameter tables come from ``helix_sim.params.PARAMETERS``,
``helix_control.mission.MISSION_PARAMETERS`` and the nodes' ``NODE_PARAMETERS``, so nothing
is listed twice; ``tests/nodes/test_nodes_docs.py`` checks the files match.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "nodes.md"
README = ROOT / "README.md"
SIM_YAML = ROOT / "helix_sim" / "config" / "simulator.yaml"
CONTROLLER_YAML = ROOT / "helix_control" / "config" / "controller.yaml"

_ROS_TYPES = {"float": "double", "int": "integer", "bool": "bool", "str": "string"}


def _ros_type(type_name: str) -> str:
    if type_name.startswith("float["):
        return f"double[{type_name[6:-1]}]"
    return _ROS_TYPES[type_name]


def _value_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_value_text(float(v)) for v in value) + "]"
    if isinstance(value, str):
        return f'"{value}"'
    return str(value)


def _default_cell(spec) -> str:
    text = _value_text(spec.default)
    if spec.unit == "rad" and isinstance(spec.default, float) and spec.default:
        text += f" ({math.degrees(spec.default):.4g} deg)"
    return f"`{text}`"


def _meaning(spec) -> str:
    text = spec.description.replace("|", "\\|")
    choices = getattr(spec, "choices", ())
    if choices:
        text += f" (one of {', '.join(choices)})"
    return text


def parameter_table(specs) -> str:
    rows = ["| name | type | unit | default | meaning |", "|---|---|---|---|---|"]
    for spec in specs:
        rows.append(
            f"| `{spec.name}` | {_ros_type(spec.type_name)} | {spec.unit or '-'} | "
            f"{_default_cell(spec)} | {_meaning(spec)} |"
        )
    return "\n".join(rows)


def simulator_specs():
    from helix_sim.params import PARAMETERS
    from helix_sim.simulator_node import NODE_PARAMETERS

    return NODE_PARAMETERS + PARAMETERS


def controller_specs():
    from helix_control.controller_node import NODE_PARAMETERS
    from helix_control.mission import MISSION_PARAMETERS

    return NODE_PARAMETERS + MISSION_PARAMETERS


def parameters_yaml(specs, title: str) -> str:
    lines = [
        f"# {title}",
        "# Generated from the parameter specs by tests/support/nodes_doc.py; every value here",
        "# is the default. Use: --ros-args --params-file THIS_FILE (edit a copy).",
        "/**:",
        "  ros__parameters:",
    ]
    for spec in specs:
        unit = f" [{spec.unit}]" if spec.unit else ""
        lines.append(f"    # {spec.description}{unit}")
        lines.append(f"    {spec.name}: {_value_text(spec.default)}")
    return "\n".join(lines) + "\n"


def _blocks() -> dict[str, str]:
    return {
        "simulator-parameters": parameter_table(simulator_specs()),
        "controller-parameters": parameter_table(controller_specs()),
    }


def render_doc(path: Path) -> str:
    """The text of ``path`` with every ``<!-- BEGIN name -->...<!-- END name -->`` block
    regenerated."""
    text = path.read_text()
    for name, body in _blocks().items():
        begin, end = f"<!-- BEGIN {name} -->", f"<!-- END {name} -->"
        head, sep, rest = text.partition(begin)
        if not sep:
            raise ValueError(f"{path} has no {begin} marker")
        _, sep, tail = rest.partition(end)
        if not sep:
            raise ValueError(f"{path} has no {end} marker")
        text = f"{head}{begin}\n{body}\n{end}{tail}"
    return text


def expected_files() -> dict[Path, str]:
    return {
        SIM_YAML: parameters_yaml(
            simulator_specs(),
            "helix_sim simulator node: plant, disturbance, sensor and timing parameters.",
        ),
        CONTROLLER_YAML: parameters_yaml(
            controller_specs(),
            "helix_control controller node: mission, law, gain, threshold and safety parameters.",
        ),
        DOC: render_doc(DOC),
        README: render_doc(README),
    }


def main(argv: list[str]) -> int:
    stale = []
    for path, text in expected_files().items():
        if not path.exists() or path.read_text() != text:
            stale.append(path)
            if "--check" not in argv:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(text)
    if stale and "--check" in argv:
        print("out of date:", ", ".join(str(p.relative_to(ROOT)) for p in stale))
        return 1
    for path in stale:
        print("wrote", path.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
