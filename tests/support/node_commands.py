"""Command lines of the installed node executables with their shipped parameter files."""

from __future__ import annotations

from support.nodes_doc import CONTROLLER_YAML, SIM_YAML
from support.processes import executable

_PARAMS_FILES = {"simulator": SIM_YAML, "controller": CONTROLLER_YAML}


def node_command(package: str, name: str, *parameters: str) -> list[str]:
    """``EXE --ros-args --params-file <shipped yaml> -p P ...`` for ``package``'s ``name``."""
    command = [executable(package, name), "--ros-args", "--params-file", str(_PARAMS_FILES[name])]
    for parameter in parameters:
        command += ["-p", parameter]
    return command
