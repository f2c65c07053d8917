"""Generated parts of docs/nodes.md, docs/plant.md, docs/localizer.md and README.md and the
shipped parameter YAML files, from the spec tuples.

    python tests/support/nodes_doc.py            # rewrite the generated blocks and YAML files
    python tests/support/nodes_doc.py --check    # exit 1 if any is out of date

The tables and files are rendered by :mod:`helix_core.parameters` from
``helix_sim.params.PARAMETERS``, ``helix_control.mission.MISSION_PARAMETERS``,
``helix_sim.camera_model.CAMERA_PARAMETERS`` and the nodes' ``NODE_PARAMETERS``, so nothing
is listed twice; ``tests/nodes/test_nodes_docs.py`` checks the files match.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
if __name__ == "__main__":  # the sources, not an installed overlay that may be older
    sys.path[:0] = [str(p) for p in sorted(ROOT.glob("helix_*")) if (p / "setup.py").is_file()]

from helix_core.parameters import markdown_table, parameters_yaml  # noqa: E402

DOC = ROOT / "docs" / "nodes.md"
README = ROOT / "README.md"
PLANT_DOC = ROOT / "docs" / "plant.md"
LOCALIZER_DOC = ROOT / "docs" / "localizer.md"
SIM_YAML = ROOT / "helix_sim" / "config" / "simulator.yaml"
CONTROLLER_YAML = ROOT / "helix_control" / "config" / "controller.yaml"


def plant_specs():
    from helix_sim.params import PARAMETERS

    return PARAMETERS


def simulator_specs():
    from helix_sim.params import PARAMETERS
    from helix_sim.simulator_node import NODE_PARAMETERS

    return NODE_PARAMETERS + PARAMETERS


def controller_specs():
    from helix_control.controller_node import NODE_PARAMETERS
    from helix_control.mission import MISSION_PARAMETERS

    return NODE_PARAMETERS + MISSION_PARAMETERS


def camera_specs():
    from helix_sim.camera_model import CAMERA_PARAMETERS

    return CAMERA_PARAMETERS


def _blocks() -> dict[str, str]:
    return {
        "simulator-parameters": markdown_table(simulator_specs()),
        "controller-parameters": markdown_table(controller_specs()),
        "plant-parameters": markdown_table(plant_specs()),
        "camera-standin-parameters": markdown_table(camera_specs()),
    }


def render_doc(path: Path) -> str:
    """The text of ``path`` with each ``<!-- BEGIN name -->...<!-- END name -->`` block it has
    regenerated."""
    text = path.read_text()
    for name, body in _blocks().items():
        begin, end = f"<!-- BEGIN {name} -->", f"<!-- END {name} -->"
        head, sep, rest = text.partition(begin)
        if not sep:
            continue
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
        PLANT_DOC: render_doc(PLANT_DOC),
        LOCALIZER_DOC: render_doc(LOCALIZER_DOC),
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
