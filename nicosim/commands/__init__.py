"""Sub-commands of the ``nicosim`` command line.

Each module here defines ``register(subparsers)``, which adds its sub-command(s) with
``set_defaults(func=...)``; ``func(args)`` returns the exit code. The CLI discovers the modules
itself, so a new command is a new file here and nothing else.
"""

from __future__ import annotations

import argparse
import difflib
import re
import shlex
import sys
import textwrap
from collections.abc import Callable, Iterable, Sequence
from gettext import gettext
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

if TYPE_CHECKING:
    from nicosim.replay.config import Option, ReplayConfig

__all__ = ["CommandParser", "HelpFormatter", "add_settings", "open_hint"]


class CommandParser(argparse.ArgumentParser):
    """The parser of ``nicosim`` and of every sub-command: a usage error is one line,
    ``nicosim replay: error: ...`` with exit code 2, said by the sub-command it is about
    (argparse would say an unknown option of ``nicosim replay`` from the top parser, after
    its usage block), and a mistyped option or command names the near one."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.register("action", "parsers", _SubCommands)  # sub-commands report their own
        self._given: list[str] = []

    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        """argparse's, remembering the arguments for :meth:`error`."""
        self._given = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def error(self, message: str) -> NoReturn:
        """Print ``PROG: error: MESSAGE`` as one line (no usage block) and exit with 2. An
        unknown option is said before a missing required one: ``--ot x`` is a mistyped
        ``--out``, not a missing one."""
        unknown = [a for a in self._given if a.startswith("--") and not self._knows(a)]
        if message.startswith(_UNRECOGNIZED):
            self.unrecognized(message.removeprefix(_UNRECOGNIZED).split())
        if message.startswith(_REQUIRED) and unknown:
            self.unrecognized(unknown)
        if (said := re.match(r"argument (\S+): (\1 .*)", message)) is not None:
            message = said.group(2)  # a type's own message naming its option, once
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())}\n")

    def _knows(self, arg: str) -> bool:
        """Whether ``arg`` (``--name`` or ``--name=value``) is one of this parser's options,
        or an abbreviation argparse accepts."""
        name = arg.split("=", 1)[0]
        known = name == "--" or name in self._option_string_actions
        return known or bool(self._get_option_tuples(name))

    def unrecognized(self, extras: list[str]) -> NoReturn:
        """Refuse the arguments this parser did not know, the first by name (with the
        option nearest to it, if one is near)."""
        first = next((e for e in extras if e.startswith("-")), None)
        if first is None:
            self.error(f"unexpected argument {extras[0]!r} ({self._help_hint()})")
        name = first.split("=", 1)[0]
        known = [s for a in self._actions for s in a.option_strings if s.startswith("--")]
        near = difflib.get_close_matches(name, known, n=1)
        hint = f"did you mean {near[0]}?" if near else self._help_hint()
        self.error(f"unrecognized option {name} ({hint})")

    def _help_hint(self) -> str:
        return f"`{self.prog} --help` lists the options"

    def _check_value(self, action: argparse.Action, value: Any) -> None:
        """argparse's check of a choice, naming the near command for a mistyped one."""
        if isinstance(action, _SubCommands) and value not in action.choices:
            near = difflib.get_close_matches(value, list(action.choices), n=1)
            choices = ", ".join(action.choices)
            hint = f"did you mean {near[0]}?" if near else f"one of {choices}"
            raise argparse.ArgumentError(None, f"unknown command {value!r} ({hint})")
        super()._check_value(action, value)


_UNRECOGNIZED = gettext("unrecognized arguments: %s").split("%s")[0]
_REQUIRED = gettext("the following arguments are required: %s").split("%s")[0]
"""The starts of argparse's own messages (translated as argparse translates them)."""


class _SubCommands(argparse._SubParsersAction):
    """argparse's sub-commands, the chosen one refusing what it did not recognize (rather
    than the top parser, which does not know the sub-command's options)."""

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        name = values[0]
        super().__call__(parser, namespace, values, option_string)
        extras = getattr(namespace, argparse._UNRECOGNIZED_ARGS_ATTR, None)
        chosen = self._name_parser_map[name]
        if extras and isinstance(chosen, CommandParser):
            chosen.unrecognized(extras)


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
