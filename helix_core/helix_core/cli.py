"""Command-line plumbing shared by ``open_loop`` and ``experiment``."""

from __future__ import annotations

import argparse


class UsageError(Exception):
    """Bad command-line input: reported as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` that raises :class:`UsageError` instead of exiting."""

    def error(self, message):
        raise UsageError(message)


def parse_overrides(items) -> dict[str, str]:
    """``--param NAME=VALUE`` items as ``{NAME: VALUE}`` (values still strings)."""
    overrides = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise UsageError(f"--param expects NAME=VALUE, got {item!r}")
        overrides[name.strip()] = value
    return overrides
