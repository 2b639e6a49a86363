"""The command line to paste into a shell to run an interrupted command again."""

from __future__ import annotations

import shlex
import sys

__all__ = ["typed_command"]


def typed_command(command: str, fallback: str) -> str:
    """``nicosim COMMAND ...`` as this process was started (its options as typed), or
    ``fallback`` where it was not started by that command line (a program that called
    :func:`nicosim.cli.main` itself)."""
    argv = sys.argv[1:]
    if argv and argv[0] == command:
        return shlex.join(["nicosim", *argv])
    return fallback
