"""nicosim: a headless MuJoCo testbed of the NICO robot head and its LED face."""

from __future__ import annotations

__all__ = ["__version__"]
__version__ = "0.1.0"
