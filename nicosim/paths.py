"""Where the robot model and the reference renders live, in a checkout or an installed wheel.

A non-editable install carries ``assets/`` and ``renders/`` inside the package, under
``nicosim/_data`` (see ``[tool.hatch.build.targets.wheel.force-include]`` in pyproject.toml);
a checkout or an editable install reads them from the repository root. ``NICOSIM_ASSETS``
overrides the asset folder (for a modified model).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["assets_dir", "renders_dir", "repo_root", "robot_xml", "scene_xml", "urdf_path"]

_PACKAGE = Path(__file__).resolve().parent


def repo_root() -> Path | None:
    """The repository root when running from a checkout, else None."""
    root = _PACKAGE.parent
    return root if (root / "pyproject.toml").is_file() and (root / "assets").is_dir() else None


def _find(name: str) -> Path:
    packaged = _PACKAGE / "_data" / name
    if packaged.is_dir():
        return packaged
    root = repo_root()
    if root is not None and (root / name).is_dir():
        return root / name
    raise FileNotFoundError(
        f"nicosim data folder {name!r} not found in {packaged} nor in a repository checkout"
    )


def assets_dir() -> Path:
    """The folder holding ``nico_head/`` (``NICOSIM_ASSETS`` overrides it)."""
    override = os.environ.get("NICOSIM_ASSETS")
    if override:
        path = Path(override)
        if not (path / "nico_head" / "scene.xml").is_file():
            raise FileNotFoundError(f"NICOSIM_ASSETS={override}: no nico_head/scene.xml there")
        return path
    return _find("assets")


def renders_dir() -> Path:
    """The folder of reference renders that the regression tests compare against."""
    return _find("renders")


def scene_xml() -> Path:
    """MJCF scene: the NICO head with lights, backdrop and cameras."""
    return assets_dir() / "nico_head" / "scene.xml"


def robot_xml() -> Path:
    """MJCF of the robot head alone (included by the scene)."""
    return assets_dir() / "nico_head" / "nico_head.xml"


def urdf_path() -> Path:
    """URDF of the same kinematic chain, for ROS-side tools and yourdfpy."""
    return assets_dir() / "nico_head" / "nico_head.urdf"
