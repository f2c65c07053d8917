"""Fixtures of the sweep tests: short runs (fig3 for a few simulated seconds), a real cluster."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SOURCES = [
    ROOT / name for name in ("helix_core", "helix_sim", "helix_control", "helix_experiments")
]


@pytest.fixture(scope="module")
def client():
    """A ``distributed.Client`` on the LocalCluster that ``sweep`` starts (2 workers)."""
    from helix_experiments.sweep_dask import dask_client

    with dask_client(None, 2) as dask:
        yield dask


def sweep_command(*args) -> list[str]:
    """``sweep ARGS`` as a child process of this interpreter, on the source tree."""
    return [sys.executable, "-m", "helix_experiments.sweep", *map(str, args)]


def sweep_env() -> dict[str, str]:
    """The environment of a ``sweep`` child: this test's, with the sources first on the path."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [str(path) for path in SOURCES] + [p for p in [env.get("PYTHONPATH")] if p]
    )
    env["PYTHONUNBUFFERED"] = "1"
    return env
