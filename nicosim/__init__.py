"""nicosim: a headless MuJoCo testbed of the NICO robot head and its LED face.

Importing nicosim chooses MuJoCo's off-screen OpenGL back-end (see :mod:`nicosim.render`), so
import it before mujoco or dm_control; it also registers the Gymnasium environment
``nicosim/Express-v0`` (``import nicosim`` is enough for ``gymnasium.make``).
"""

from __future__ import annotations

from nicosim.render import select_gl_backend

__all__ = ["GL_BACKEND", "__version__"]
__version__ = "0.1.0"

GL_BACKEND = select_gl_backend()
"""The off-screen back-end in use: ``MUJOCO_GL`` as the user set it, else egl or osmesa."""


def _register_gym() -> None:
    """Register ``nicosim/Express-v0`` lazily: the entry point is imported by ``gym.make``."""
    try:
        import gymnasium
    except ImportError:  # pragma: no cover - a dependency, but the simulator works without it
        return
    if "nicosim/Express-v0" not in gymnasium.registry:
        gymnasium.register(id="nicosim/Express-v0", entry_point="nicosim.gym:ExpressEnv")


_register_gym()
