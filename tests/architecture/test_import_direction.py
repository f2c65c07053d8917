"""The packages' imports point one way (docs/architecture.md): read from the code, not trusted.

Each helix package may import only the packages below it in :data:`ALLOWED`; the ROS-free
cores (every module of ``helix_core`` and ``helix_experiments``, and the modules of the other
packages not listed in :data:`ROS_MODULES`) import no ROS package at all, so they run with
numpy and scipy alone. The checker itself is tested on a small tree that breaks each rule.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: package -> the helix packages it may import (helix_msgs is the interface package).
ALLOWED: dict[str, set[str]] = {
    "helix_core": set(),
    "helix_ros": {"helix_core"},
    "helix_sim": {"helix_core", "helix_ros", "helix_msgs"},
    "helix_control": {"helix_core", "helix_ros", "helix_msgs"},
    "helix_rerun": {"helix_core", "helix_ros", "helix_control", "helix_msgs"},
    "helix_experiments": {"helix_core", "helix_sim", "helix_control"},
    "helix_bringup": {
        "helix_core",
        "helix_ros",
        "helix_sim",
        "helix_control",
        "helix_rerun",
        "helix_experiments",
        "helix_msgs",
    },
}

#: Modules that are ROS nodes or message plumbing (may import rclpy and messages); every
#: other module of these packages is core. ``helix_ros`` and ``helix_bringup`` are ROS as a
#: whole.
ROS_MODULES: dict[str, set[str]] = {
    "helix_sim": {"simulator_node", "camera_standin_node"},
    "helix_control": {"controller_node", "goal_command", "conversions"},
    "helix_rerun": {"rerun_bridge_node"},
}
ROS_PACKAGES = ("helix_ros", "helix_bringup")

_ROS_TOP_LEVEL = {
    "rclpy",
    "launch",
    "launch_ros",
    "ament_index_python",
    "builtin_interfaces",
    "rcl_interfaces",
    "rosgraph_msgs",
    "std_srvs",
    "action_msgs",
    "unique_identifier_msgs",
    "helix_msgs",
}


def _is_ros(module: str) -> bool:
    top = module.split(".")[0]
    return top in _ROS_TOP_LEVEL or top.endswith("_msgs") or top in ROS_PACKAGES


def imported_modules(path: Path) -> set[str]:
    """Every absolute module a Python file imports (at any depth of the file)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module)
    return found


def violations(
    root: Path, allowed: dict[str, set[str]], ros_modules: dict[str, set[str]]
) -> list[str]:
    """One line per import against the intended direction below ``root``."""
    problems = []
    for package in sorted(allowed):
        source = root / package / package
        for path in sorted(source.rglob("*.py")):
            module = path.stem
            is_core = package not in ROS_PACKAGES and module not in ros_modules.get(package, ())
            for imported in sorted(imported_modules(path)):
                top = imported.split(".")[0]
                where = f"{path.relative_to(root)} imports {imported}"
                if top.startswith("helix_") and top != package and top not in allowed[package]:
                    problems.append(f"{where}: {package} may not import {top}")
                elif is_core and _is_ros(imported):
                    problems.append(f"{where}: a core module imports ROS")
    return problems


def package_cycles(allowed: dict[str, set[str]]) -> list[list[str]]:
    """Cycles of the package graph (each as a path that returns to its start)."""
    cycles, state = [], {}

    def visit(package: str, path: list[str]) -> None:
        state[package] = "open"
        for target in sorted(allowed.get(package, ())):
            if state.get(target) == "open":
                cycles.append(
                    path[path.index(target) :] + [target] if target in path else path + [target]
                )
            elif target not in state:
                visit(target, path + [target])
        state[package] = "done"

    for package in sorted(allowed):
        if package not in state:
            visit(package, [package])
    return cycles


def test_every_package_is_in_the_rules():
    packages = {p.name for p in ROOT.glob("helix_*") if (p / "setup.py").is_file()}
    assert packages <= set(ALLOWED), f"add {sorted(packages - set(ALLOWED))} to ALLOWED"


def test_imports_point_one_way():
    assert violations(ROOT, ALLOWED, ROS_MODULES) == []


def test_the_package_graph_has_no_cycle():
    assert package_cycles(ALLOWED) == []


def test_the_ros_modules_named_in_the_rules_exist():
    for package, modules in ROS_MODULES.items():
        for module in modules:
            assert (ROOT / package / package / f"{module}.py").is_file(), (package, module)


@pytest.fixture
def broken_tree(tmp_path):
    def write(package: str, module: str, text: str) -> None:
        folder = tmp_path / package / package
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{module}.py").write_text(text)

    write("helix_core", "rotations", "import numpy\nfrom helix_sim.plant import Plant\n")
    write("helix_sim", "plant", "def f():\n    from helix_control.mission import Mission\n")
    write("helix_sim", "simulator_node", "import rclpy\nfrom helix_ros.qos import POSE_QOS\n")
    write("helix_control", "laws", "from rclpy.node import Node\n")
    return tmp_path


def test_the_checker_finds_each_kind_of_violation(broken_tree):
    problems = violations(
        broken_tree,
        {
            "helix_core": set(),
            "helix_ros": {"helix_core"},
            "helix_sim": {"helix_core", "helix_ros"},
            "helix_control": {"helix_core"},
        },
        {"helix_sim": {"simulator_node"}},
    )
    assert problems == [
        "helix_control/helix_control/laws.py imports rclpy.node: a core module imports ROS",
        "helix_core/helix_core/rotations.py imports helix_sim.plant: helix_core may not "
        "import helix_sim",
        "helix_sim/helix_sim/plant.py imports helix_control.mission: helix_sim may not "
        "import helix_control",
    ]


def test_the_cycle_finder_finds_a_cycle():
    assert package_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    assert package_cycles({"a": {"b"}, "b": set()}) == []
