"""The ``nicosim`` command: render NICO's face, make videos, train and replay.

The commands are thin adapters: each builds the library's typed configuration from its options
and calls the library. Errors the project raises on purpose (:class:`nicosim.errors.NicosimError`:
bad codes, unknown emotions or cameras, unwritable paths, bad files) are printed as one line on
stderr with exit code 2; tracebacks are kept for real bugs.

Two failures of the machine rather than of the code are one line too, whatever command meets
them: a file system that refuses a path (:data:`REFUSALS`: permission, read-only, full) is
``error: PATH: why`` with exit code 2, and a reader that closed the pipe the output goes to
(``nicosim face --calibrate | head``) ends the command quietly with exit code 141, as a
shell's own tools do (128 + SIGPIPE).
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence
from typing import Final

import nicosim.commands
from nicosim.commands import CommandParser, HelpFormatter
from nicosim.errors import InvalidSetting, NicosimError

__all__ = ["EXIT_CLOSED_PIPE", "REFUSALS", "build_parser", "main"]

EXIT_CLOSED_PIPE: Final = 141
"""The exit code when the reader of the output went away: 128 + SIGPIPE, as ``yes | head``."""

REFUSALS: Final = frozenset(
    {errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOSPC, errno.EDQUOT, errno.ENOTDIR}
)
"""``OSError`` numbers that mean the file system refused a path the user gave (not a bug):
printed as one line naming the path."""

_DESCRIPTION = """\
nicosim: a headless simulation of the NICO robot head and its LED face.

NICO shows emotions with three LED matrices (two 8x8 brows, one 16x8 mouth) lit by four Ricker
wavelets, 16 numbers in [-1, 1]. nicosim renders that face in MuJoCo without a screen,
trains the perception of a user's audio-visual clips, and learns which faces express the
robot's mood.

examples:
  nicosim replay --out out/                      the simulated user study (the main job)
  nicosim replay --out out/ --resume             continue it after an interruption
  nicosim demo --out out/                        gallery of the five emotions and a video
  nicosim render --emotion happiness --out face.png
  nicosim render --code 1 0 1 0 1 0 1 0 -1 -.5 1 0 -1 -.5 1 0 --out c.png
  nicosim video --emotions anger,happiness,neutral --seconds-per 1.5 --out faces.mp4
  nicosim train perception --out runs/perception  the MCCNN on generated synthetic actors
  nicosim encode clip.mp4 --checkpoint runs/perception/mccnn.pt   300-d features per 0.5 s
  nicosim train expression --out runs/expression  DDPG pre-training of the face (1000 episodes)
  nicosim face --port /dev/ttyACM0 --emotion happiness   the same face on the real robot
  nicosim face --emulate                         NICO's face firmware on a pseudo-terminal

`nicosim COMMAND --help` explains each command's options.
"""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command of :mod:`nicosim.commands`."""
    parser = CommandParser(prog="nicosim", description=_DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"nicosim {nicosim.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", help="what to do")
    for info in sorted(pkgutil.iter_modules(nicosim.commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"nicosim.commands.{info.name}")
        module.register(sub)
    _format_all(parser)
    return parser


def _format_all(parser: argparse.ArgumentParser) -> None:
    """Give ``parser`` and every sub-command's parser the one help style
    (:class:`nicosim.commands.HelpFormatter`)."""
    parser.formatter_class = HelpFormatter
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in dict.fromkeys(action.choices.values()):
                _format_all(child)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    try:
        try:
            return _run(argv)
        finally:  # argparse's --help and version too: they print, then raise SystemExit
            if sys.stdout is not None:
                sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_CLOSED_PIPE


def _run(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except NicosimError as exc:
        print(f"nicosim {args.command}: error: {_message(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:
        if exc.errno not in REFUSALS or exc.filename is None:
            raise  # a bug, or a failure no path explains: keep the traceback
        print(f"nicosim {args.command}: error: {exc.filename}: {exc.strerror}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM/SIGHUP (nicosim.interrupt)
        print(f"nicosim {args.command}: interrupted", file=sys.stderr)
        return 128 + getattr(exc, "signum", 2)


def _message(exc: NicosimError) -> str:
    """The error as the person at the command line wrote it: a setting named by the library
    (:class:`~nicosim.errors.InvalidSetting`, by its field) is shown as its option."""
    if not isinstance(exc, InvalidSetting):
        return str(exc)
    from nicosim.replay.config import flag

    return exc.named(flag)


def _silence_stdout() -> None:
    """Point stdout at /dev/null: what is still buffered for the closed pipe is dropped, and
    the interpreter's last flush has nothing to complain about."""
    with contextlib.suppress(OSError, ValueError):  # a stdout without a descriptor (a test's)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


if __name__ == "__main__":
    sys.exit(main())
