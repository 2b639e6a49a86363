"""Sub-commands of the ``nicosim`` command line.

Each module here defines ``register(subparsers)``, which adds its sub-command(s) with
``set_defaults(func=...)``; ``func(args)`` returns the exit code. The CLI discovers the modules
itself, so a new command is a new file here and nothing else.
"""

from __future__ import annotations

import argparse
import re
import shlex
import textwrap
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from nicosim.replay.config import Option, ReplayConfig

__all__ = ["HelpFormatter", "add_settings", "open_hint"]


class HelpFormatter(argparse.HelpFormatter):
    """The help of every command: prose paragraphs wrapped to the terminal, example blocks
    (any block with an indented line) kept as written, and an option's default shown once,
    where its help does not say it already and there is one to say."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        blocks = re.split(r"\n\s*\n", text.strip("\n"))
        out = []
        for block in blocks:
            if any(line.startswith(" ") for line in block.splitlines()):
                out.append("\n".join(indent + line for line in block.splitlines()))
            else:
                out.append(
                    textwrap.fill(
                        " ".join(block.split()),
                        width,
                        initial_indent=indent,
                        subsequent_indent=indent,
                    )
                )
        return "\n\n".join(out)

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            "default" in text
            or action.required
            or not action.option_strings
            or any(default is nothing for nothing in (None, False, argparse.SUPPRESS))
            or default == ()
        ):
            return text
        return f"{text} (default %(default)s)"


def open_hint(*paths: Path) -> str:
    """The closing line that names a command's results: ``open PATH [and PATH]``, each path
    quoted for a shell (a folder with a space in its name pastes as one argument)."""
    return "open " + " and ".join(shlex.quote(str(p)) for p in paths)


_METAVARS: dict[Any, str] = {int: "N", float: "X", Path: "PATH"}
"""An option's value in the help, by its type (unless the option names its own)."""


def add_settings(
    options: Iterable[Option],
    base: ReplayConfig,
    group: Callable[[Option], Any],
) -> None:
    """Add each of a replay's setting ``options`` to the parser ``group(option)`` returns,
    its help's default that of ``base`` (the config the command starts from) and its value
    None unless given, so a command tells a given option from a default."""
    for o in options:
        kind: dict[str, Any] = {"action": "store_true"}
        if o.type is not None:
            metavar = o.metavar or (None if o.choices else _METAVARS.get(o.type))
            kind = {"type": o.type, "choices": o.choices, "metavar": metavar}
        group(o).add_argument(o.option, default=None, help=o.help_for(base), **kind)
