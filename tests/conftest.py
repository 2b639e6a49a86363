"""Shared test set-up: choose the off-screen GL back-end before any test imports MuJoCo.

MuJoCo reads MUJOCO_GL once, at import; importing nicosim first sets it (respecting a value
the caller set, else EGL, else OSMesa).
"""

from __future__ import annotations

import nicosim  # noqa: F401
