"""Command lines of the installed node executables with their shipped parameter files, and
waiting for a node process's output."""

from __future__ import annotations

from support.nodes_doc import CONTROLLER_YAML, SIM_YAML
from support.processes import executable
from support.waiting import wait_until

_PARAMS_FILES = {"simulator": SIM_YAML, "controller": CONTROLLER_YAML}


def node_command(package: str, name: str, *parameters: str) -> list[str]:
    """``EXE --ros-args --params-file <shipped yaml> -p P ...`` for ``package``'s ``name``."""
    command = [executable(package, name), "--ros-args", "--params-file", str(_PARAMS_FILES[name])]
    for parameter in parameters:
        command += ["-p", parameter]
    return command


def wait_for_output(child, text: str, timeout_s: float) -> bool:
    """Poll ``child``'s output until ``text`` appears, it exits, or the deadline passes."""
    wait_until(lambda: text in child.output() or child.poll() is not None, timeout_s, 0.05)
    return text in child.output()
