"""The ``nicosim`` command: render NICO's face, make videos, train and replay.

The commands are thin adapters: each builds the library's typed configuration from its options
and calls the library. Errors the project raises on purpose (:class:`nicosim.errors.NicosimError`:
bad codes, unknown emotions or cameras, unwritable paths, bad files) are printed as one line on
stderr with exit code 2; tracebacks are kept for real bugs.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

import nicosim.commands
from nicosim.errors import NicosimError

__all__ = ["build_parser", "main"]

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
    parser = argparse.ArgumentParser(
        prog="nicosim",
        description=_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"nicosim {nicosim.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(nicosim.commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"nicosim.commands.{info.name}")
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except NicosimError as exc:
        print(f"nicosim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM/SIGHUP (nicosim.interrupt)
        print(f"nicosim {args.command}: interrupted", file=sys.stderr)
        return 128 + getattr(exc, "signum", 2)


if __name__ == "__main__":
    sys.exit(main())
