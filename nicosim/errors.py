"""The project's errors, as the testbed raises them (defined in :mod:`affect.errors`).

The library (the head, the tasks, the Gymnasium environment, the renderers and writers, the
replay) raises :class:`InvalidInput` for bad input, a ``ValueError`` too, so a dm_control or
Gymnasium user catches what they would expect. The command line catches :class:`NicosimError`
and prints its message as one line with exit code 2; tracebacks are kept for real bugs.
"""

from __future__ import annotations

from affect.errors import InvalidInput, InvalidSetting, NicosimError

__all__ = ["InvalidInput", "InvalidSetting", "NicosimError"]
