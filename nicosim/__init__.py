"""nicosim: a headless MuJoCo testbed of the NICO robot head and its LED face.

Importing nicosim changes no environment variable: the off-screen OpenGL back-end is chosen
when the first renderer is made (see :mod:`nicosim.render`). It registers the Gymnasium
environment ``nicosim/Express-v0`` (``import nicosim`` is enough for ``gymnasium.make``).
"""

from __future__ import annotations

import os

__all__ = ["__version__"]
__version__ = "0.1.0"


def _register_gym() -> None:
    """Register ``nicosim/Express-v0`` lazily: the entry point is imported by ``gym.make``.

    gymnasium's import sets ``PYGAME_HIDE_SUPPORT_PROMPT``; the environment is put back as it
    was, so that importing nicosim changes no variable.
    """
    before = dict(os.environ)
    try:
        import gymnasium
    except ImportError:  # pragma: no cover - a dependency, but the simulator works without it
        return
    finally:
        for name in os.environ.keys() - before.keys():
            del os.environ[name]
        for name, value in before.items():
            if os.environ.get(name) != value:
                os.environ[name] = value
    if "nicosim/Express-v0" not in gymnasium.registry:
        gymnasium.register(id="nicosim/Express-v0", entry_point="nicosim.gym:ExpressEnv")


_register_gym()
