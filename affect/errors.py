"""The project's exception hierarchy, shared by the model (``affect``) and testbed (``nicosim``).

``affect`` sits below ``nicosim`` and never imports it, so the base classes live here and
``nicosim.errors`` re-exports them. A library caller catches :class:`InvalidInput` (also a
``ValueError``, so ``except ValueError`` keeps working); the command line catches
:class:`NicosimError` and prints its message as one line with exit code 2.
"""

from __future__ import annotations

__all__ = ["InvalidInput", "NicosimError", "UnwritablePath"]


class NicosimError(Exception):
    """Base of every error the project raises on purpose; the message says what and where."""


class InvalidInput(NicosimError, ValueError):
    """An argument, file or value the library was given is not what it expects.

    The message names the file or argument, the field and what was expected.
    """


class UnwritablePath(InvalidInput):
    """An output path that cannot be written: its folder is missing or read-only, or it is a
    folder itself (the message names the path)."""
