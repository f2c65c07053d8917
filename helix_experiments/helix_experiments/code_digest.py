"""A digest of the helix code a run executes, so that a sweep never mixes the results of two
versions of it (ROS-free).

The sweep's ``run_id`` hashes what a run is given (case, parameters, seed), not the code that
runs it: a change to the estimator or a law that adds no parameter keeps every id. Each row
records :func:`code_digest`, and a sweep refuses a directory that holds rows of other code.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
from pathlib import Path

#: The packages whose code decides a run's result.
PACKAGES = ("helix_core", "helix_control", "helix_sim", "helix_experiments")


@functools.cache
def code_digest() -> str:
    """The first 12 hex digits of a SHA-256 over every ``*.py`` file of :data:`PACKAGES` as
    this process imports them (each file's path within its package and its bytes, in path
    order). Any edit to those files, a comment included, changes it."""
    digest = hashlib.sha256()
    for name in PACKAGES:
        module_file = importlib.import_module(name).__file__
        assert module_file is not None  # regular packages, not namespace packages
        root = Path(module_file).parent
        for path in sorted(root.rglob("*.py")):
            digest.update(f"{name}/{path.relative_to(root).as_posix()}\0".encode())
            digest.update(path.read_bytes())
            digest.update(b"\0")
    return digest.hexdigest()[:12]
