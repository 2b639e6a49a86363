"""Sub-commands of the ``nicosim`` command line.

Each module here defines ``register(subparsers)``, which adds its sub-command(s) with
``set_defaults(func=...)``; ``func(args)`` returns the exit code. The CLI discovers the modules
itself, so a new command is a new file here and nothing else.
"""

from __future__ import annotations

import shlex
from pathlib import Path


def open_hint(*paths: Path) -> str:
    """The closing line that names a command's results: ``open PATH [and PATH]``, each path
    quoted for a shell (a folder with a space in its name pastes as one argument)."""
    return "open " + " and ".join(shlex.quote(str(p)) for p in paths)
