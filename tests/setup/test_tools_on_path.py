"""After `source env.sh` in a clean shell, the headless tools and the main job are commands:
`experiment`, `open_loop`, `paper_figures`, `sweep`, `main_job` (links in bin/ to the one
`helix` shim, which dispatches on the name it was called by), and `helix TOOL ...` too."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TOOLS = ("experiment", "open_loop", "paper_figures", "sweep", "main_job")

pytestmark = pytest.mark.ros  # the tools are the built workspace's entry points


@pytest.fixture(autouse=True)
def _needs_the_workspace(ros_context):
    """Skips (or fails under make test) like every ROS test when the build is missing."""


def clean_shell(command: str, source: bool = True) -> subprocess.CompletedProcess:
    """``command`` in bash with a minimal environment (after ``source env.sh``)."""
    env = {"HOME": os.environ.get("HOME", "/root"), "PATH": "/usr/bin:/bin"}
    script = (f"source {shlex.quote(str(ROOT / 'env.sh'))} && " if source else "") + command
    return subprocess.run(
        ["bash", "-c", script], env=env, capture_output=True, text=True, timeout=120, cwd=ROOT
    )


def test_every_tool_is_a_link_to_the_one_shim():
    for tool in TOOLS:
        link = ROOT / "bin" / tool
        assert link.is_symlink() and os.readlink(link) == "helix", tool
    found = clean_shell("command -v " + " ".join(TOOLS))
    assert found.stdout.split() == [str(ROOT / "bin" / t) for t in TOOLS], found.stderr


def test_tools_by_name_and_through_helix_bad_input_first():
    bad = clean_shell("helix bogus")
    assert bad.returncode == 2 and "unknown command 'bogus'" in bad.stderr
    bad_case = clean_shell("experiment nosuchcase")
    assert bad_case.returncode == 2 and "nosuchcase" in bad_case.stderr
    assert "Traceback" not in bad.stderr + bad_case.stderr
    by_name = clean_shell("experiment fig6 --json")
    through_helix = clean_shell("helix experiment fig6 --json")
    assert by_name.returncode == 0 and through_helix.returncode == 0, by_name.stderr
    metrics, again = json.loads(by_name.stdout), json.loads(through_helix.stdout)
    metrics.pop("wall_time_s"), again.pop("wall_time_s")
    assert metrics == again and metrics["converged"] is True
    rates = clean_shell("open_loop --rates 50 50 50 --duration 0.1 --json")
    assert rates.returncode == 0 and json.loads(rates.stdout), rates.stderr
    for tool in ("paper_figures", "main_job"):
        shown = clean_shell(f"{tool} --help")
        assert shown.returncode == 0 and "usage:" in shown.stdout, shown.stderr


def test_sweep_runs_once_a_package_installs_it():
    installed = "sweep" in clean_shell("helix executables").stdout.split()
    result = clean_shell("sweep --help")
    if installed:
        assert result.returncode == 0 and "usage:" in result.stdout, result.stderr
    else:
        assert result.returncode == 1
        assert "'sweep' is not installed in the sourced workspace" in result.stderr


def test_without_env_sh_the_shim_says_what_to_do():
    result = clean_shell(f"{shlex.quote(str(ROOT / 'bin' / 'experiment'))} fig6", source=False)
    assert result.returncode == 1
    assert "not sourced: run `source env.sh`" in result.stderr
    assert "Traceback" not in result.stderr
