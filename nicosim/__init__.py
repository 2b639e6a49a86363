"""nicosim: a headless MuJoCo testbed of the NICO robot head and its LED face.

Importing nicosim chooses MuJoCo's off-screen OpenGL back-end (see :mod:`nicosim.render`), so
import it before mujoco or dm_control.
"""

from __future__ import annotations

from nicosim.render import select_gl_backend

__all__ = ["GL_BACKEND", "__version__"]
__version__ = "0.1.0"

GL_BACKEND = select_gl_backend()
"""The off-screen back-end in use: ``MUJOCO_GL`` as the user set it, else egl or osmesa."""
