"""``nicosim train WHAT``: train one of the project's learners.

Each trainable is a row of :data:`TRAINABLES`: its name on the command line, the module that
implements it and a one-line help. That module defines

* ``add_train_arguments(parser)``: adds its options to the ``nicosim train NAME`` parser;
* ``train_command(args) -> int``: runs the training and returns the exit code (raising
  :class:`nicosim.errors.InvalidInput` for bad input).

Adding a trainable is one line here plus its own module. A module under
``nicosim/commands/`` is also discovered by the CLI and must then define ``register`` too
(a no-op if it adds no top-level command).
"""

from __future__ import annotations

import argparse
import importlib
from typing import Any

__all__ = ["TRAINABLES", "register"]

TRAINABLES: dict[str, tuple[str, str]] = {
    "perception": (
        "nicosim.commands.perception",
        "the audio-visual emotion perception network (MCCNN) on synthetic actors, RAVDESS or SAVEE",
    ),
    "expression": ("nicosim.commands.train_expression", "the DDPG expression generator (paper)"),
}
"""name -> (module, help) of everything ``nicosim train`` can train."""


class _Formatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Option defaults in the help, examples in the epilog kept as written."""


def register(subparsers: Any) -> None:
    """Add ``train`` and one sub-command per trainable."""
    parser = subparsers.add_parser(
        "train",
        help="train a learner (" + ", ".join(TRAINABLES) + ")",
        description="Train one of nicosim's learners; `nicosim train WHAT --help` for its options.",
    )
    sub = parser.add_subparsers(dest="what", metavar="WHAT", required=True)
    for name, (module_name, help_text) in TRAINABLES.items():
        module = importlib.import_module(module_name)
        child = sub.add_parser(
            name,
            help=help_text,
            description=(module.__doc__ or help_text).strip().splitlines()[0],
            formatter_class=_Formatter,
        )
        module.add_train_arguments(child)
        child.set_defaults(func=module.train_command)
