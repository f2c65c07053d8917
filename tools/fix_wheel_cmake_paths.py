"""Point the ROS wheels' exported CMake files at this interpreter's headers.

The ROS 2 Jazzy wheels on PyPI were built on a manylinux image; their exported CMake targets
(``$VENV/share/*/cmake/*.cmake``) name that machine's Python and numpy include directories
(``/opt/python/cpXY-cpXY/...``), and CMake's generate step fails on paths that do not exist.
This rewrites them, inside the venv only, to ``sysconfig``'s include dir and
``numpy.get_include()``. Idempotent; rerun after installing more message wheels.

Usage: python tools/fix_wheel_cmake_paths.py VENV_DIR
"""

from __future__ import annotations

import pathlib
import re
import sys
import sysconfig

import numpy

BUILD_MACHINE_PYTHON_INCLUDE = re.compile(r"/opt/python/cp3\d+-cp3\d+/include/python3\.\d+t?")
BUILD_MACHINE_NUMPY_INCLUDE = re.compile(
    r"/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+t?/site-packages/numpy/_core/include"
)


def fix_file(path: pathlib.Path, python_include: str, numpy_include: str) -> bool:
    """Rewrite one file; return True when it changed."""
    text = path.read_text()
    fixed = BUILD_MACHINE_NUMPY_INCLUDE.sub(numpy_include, text)
    fixed = BUILD_MACHINE_PYTHON_INCLUDE.sub(python_include, fixed)
    if fixed == text:
        return False
    path.write_text(fixed)
    return True


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    share = pathlib.Path(argv[1]) / "share"
    python_include = sysconfig.get_paths()["include"]
    if not (pathlib.Path(python_include) / "Python.h").is_file():
        print(
            f"Python.h not found in {python_include}: install this Python's development "
            "headers (Debian: python3-dev) to build helix_msgs.",
            file=sys.stderr,
        )
        return 1
    changed = sum(
        fix_file(path, python_include, numpy.get_include())
        for path in share.glob("*/cmake/*.cmake")
    )
    print(f"fix_wheel_cmake_paths: {changed} CMake file(s) rewritten under {share}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
