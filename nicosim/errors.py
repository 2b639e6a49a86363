"""The one exception type the command line turns into a one-line message and exit code 2."""

from __future__ import annotations

__all__ = ["UserError"]


class UserError(Exception):
    """Bad input from the user: the message says what was wrong and what was expected."""
