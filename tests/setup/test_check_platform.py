"""tools/check_platform.sh: unsupported machines stop with one clear sentence."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
CHECK = ROOT / "tools" / "check_platform.sh"


def fake_tool(directory: pathlib.Path, name: str, body: str) -> None:
    path = directory / name
    path.write_text(f"#!/bin/sh\n{body}\n")
    path.chmod(0o755)


def run_check(tmp_path, python=sys.executable, arch="x86_64", hide_cmake=False):
    """Run the check with a fake `uname` (and no `cmake` on PATH when hide_cmake)."""
    fake_tool(tmp_path, "uname", f"echo {arch}")
    path = [str(tmp_path)]
    for entry in os.environ["PATH"].split(os.pathsep):
        if hide_cmake and (pathlib.Path(entry) / "cmake").exists():
            continue
        path.append(entry)
    env = {k: v for k, v in os.environ.items() if k != "ROS_DISTRO"}
    env["PATH"] = os.pathsep.join(path)
    if hide_cmake:  # bash, dirname, etc. must still be found: link the few tools the script uses
        for tool in ("bash", "sh", "dirname"):
            target = subprocess.run(["which", tool], capture_output=True, text=True).stdout.strip()
            (tmp_path / tool).symlink_to(target)
        env["PATH"] = str(tmp_path)
    return subprocess.run(["bash", str(CHECK), python], capture_output=True, text=True, env=env)


def test_this_machine_passes(tmp_path):
    result = run_check(tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""


@pytest.mark.parametrize("arch", ["aarch64", "armv7l"])
def test_other_architectures_get_one_sentence(tmp_path, arch):
    result = run_check(tmp_path, arch=arch)
    assert result.returncode == 1
    assert result.stderr.count("\n") == 1
    assert f"this machine is {arch}" in result.stderr
    assert "x86_64 only" in result.stderr and "/opt/ros/jazzy/setup.bash" in result.stderr


def test_old_python_gets_one_sentence(tmp_path):
    fake_tool(tmp_path, "python3.9", "echo 3.9")
    result = run_check(tmp_path, python=str(tmp_path / "python3.9"))
    assert result.returncode == 1
    assert result.stderr.count("\n") == 1
    assert "is Python 3.9, but helix needs Python 3.10-3.13" in result.stderr


def test_missing_python_gets_one_sentence(tmp_path):
    result = run_check(tmp_path, python="no-such-python3")
    assert result.returncode == 1
    assert "no Python found as 'no-such-python3'" in result.stderr


def test_missing_cmake_gets_one_sentence(tmp_path):
    result = run_check(tmp_path, hide_cmake=True)
    assert result.returncode == 1
    assert result.stderr.count("\n") == 1
    assert "CMake is not installed" in result.stderr
