"""The project's exception hierarchy, shared by the model (``affect``) and testbed (``nicosim``).

``affect`` sits below ``nicosim`` and never imports it, so the base classes live here and
``nicosim.errors`` re-exports them. A library caller catches :class:`InvalidInput` (also a
``ValueError``, so ``except ValueError`` keeps working); the command line catches
:class:`NicosimError` and prints its message as one line with exit code 2.
"""

from __future__ import annotations

import re
from collections.abc import Callable

__all__ = ["InvalidInput", "InvalidSetting", "NicosimError", "UnwritablePath"]


class NicosimError(Exception):
    """Base of every error the project raises on purpose; the message says what and where."""


class InvalidInput(NicosimError, ValueError):
    """An argument, file or value the library was given is not what it expects.

    The message names the file or argument, the field and what was expected.
    """


class UnwritablePath(InvalidInput):
    """An output path that cannot be written: its folder is missing or read-only, or it is a
    folder itself (the message names the path)."""


class InvalidSetting(InvalidInput):
    """A configuration's setting that cannot be used, named by its field, not by a flag.

    ``template`` names settings as ``{field}`` (dotted into nested configs:
    ``{learner.rated_fraction}``); ``str(exc)`` shows them as the fields, for a Python caller,
    and a command line shows them as its own options with :meth:`named`.

    Args:
        template: the message, with ``{field}`` wherever a setting is named.
    """

    _FIELD = re.compile(r"\{([A-Za-z_][\w.]*)\}")

    def __init__(self, template: str) -> None:
        self.template = template
        super().__init__(self.named(lambda field: field))

    @property
    def settings(self) -> tuple[str, ...]:
        """The fields the message names, in order."""
        return tuple(dict.fromkeys(self._FIELD.findall(self.template)))

    def named(self, name: Callable[[str], str]) -> str:
        """The message with each setting shown as ``name(field)`` (e.g. its option)."""
        return self._FIELD.sub(lambda m: name(m.group(1)), self.template)
