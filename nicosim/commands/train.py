"""``nicosim train WHAT``: train one of the project's learners.

Each trainable is a row of :data:`TRAINABLES`: its name on the command line, the module that
implements it and a one-line help. That module defines

* ``add_train_arguments(parser)``: adds its options to the ``nicosim train NAME`` parser and
  sets its description and examples (``parser.description``, ``parser.epilog``);
* ``train_command(args) -> int``: runs the training and returns the exit code (raising
  :class:`nicosim.errors.InvalidInput` for bad input).

Adding a trainable is one line here plus its own module. A module under
``nicosim/commands/`` is also discovered by the CLI and must then define ``register`` too
(a no-op if it adds no top-level command).
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["TRAINABLES", "register"]

_EPILOG = """\
examples:
  nicosim train perception --out runs/perception    the perception, on synthetic actors
  nicosim train expression --out runs/expression    the face's DDPG pre-training
"""

TRAINABLES: dict[str, tuple[str, str]] = {
    "perception": (
        "nicosim.commands.perception",
        "the audio-visual emotion perception network (MCCNN) on synthetic actors, RAVDESS or SAVEE",
    ),
    "expression": ("nicosim.commands.train_expression", "the DDPG expression generator (paper)"),
}
"""name -> (module, help) of everything ``nicosim train`` can train."""


def register(subparsers: Any) -> None:
    """Add ``train`` and one sub-command per trainable."""
    parser = subparsers.add_parser(
        "train",
        help="train a learner (" + ", ".join(TRAINABLES) + ")",
        description="Train one of nicosim's learners; `nicosim train WHAT --help` for its options.",
        epilog=_EPILOG,
    )
    sub = parser.add_subparsers(dest="what", metavar="WHAT", required=True, help="what to train")
    for name, (module_name, help_text) in TRAINABLES.items():
        module = importlib.import_module(module_name)
        # The module sets its own description and examples (never its docstring).
        child = sub.add_parser(name, help=help_text, description=f"Train {help_text}.")
        module.add_train_arguments(child)
        child.set_defaults(func=module.train_command)
