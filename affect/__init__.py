"""The affect model: perception, intrinsic emotions and expression learning.

This package never imports MuJoCo, dm_control or :mod:`nicosim`; it runs on a real robot too.
"""

from __future__ import annotations

__all__ = ["__version__"]
__version__ = "0.1.0"
