"""An older revision of this repository, checked out beside this one, for benchmarks that
time it against this checkout in the same run (``bench/headless_speed.py``,
``bench/headless_against.py``)."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@contextmanager
def worktree(rev: str) -> Iterator[Path]:
    """``rev`` checked out in a temporary git worktree (removed afterwards); needs the
    revision in this clone's history (not a shallow clone)."""
    with tempfile.TemporaryDirectory(prefix="helix-checkout-") as scratch:
        root = Path(scratch) / "checkout"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(root), rev],
            check=True,
        )
        try:
            yield root
        finally:
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(root)], check=True
            )


def run_child(code: str, *args: str) -> dict:
    """Run ``code`` in a fresh interpreter with ``args`` as ``sys.argv[1:]``; its last line
    of output is JSON, returned parsed."""
    result = subprocess.run(
        [sys.executable, "-c", code, *args], check=True, capture_output=True, text=True
    )
    return json.loads(result.stdout.splitlines()[-1])
