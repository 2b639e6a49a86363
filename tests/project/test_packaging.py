"""A non-editable install carries the robot model and the reference renders."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.support import ROOT


@pytest.mark.slow
def test_wheel_install_finds_assets_and_renders(tmp_path: Path) -> None:
    dist = tmp_path / "dist"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "-q",
            "-w",
            str(dist),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
    )
    wheel = next(dist.glob("nicosim-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "nicosim/_data/assets/nico_head/scene.xml" in names
    assert "nicosim/_data/assets/nico_head/nico_head.urdf" in names
    assert "nicosim/_data/renders/happiness.png" in names
    assert "nicosim/web/static/annotate.html" in names  # the pages the servers serve
    assert {"nicosim/templates/replay.html", "nicosim/templates/tables.html"} <= set(names)
    assert any(n.startswith("affect/") for n in names)

    target = tmp_path / "site"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--no-index",
            "-q",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
    )
    probe = (
        "import nicosim, mujoco; from nicosim import paths; "
        "m = mujoco.MjModel.from_xml_path(str(paths.scene_xml())); "
        "print(nicosim.__file__); print(paths.scene_xml()); print(paths.renders_dir()); "
        "print(m.ncam)"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe],
        check=True,
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(target), "MUJOCO_GL": "egl", "PATH": "/usr/bin:/bin"},
        cwd=tmp_path,
    ).stdout.split()
    module, scene, renders, ncam = out
    assert module.startswith(str(target)), "the installed copy is the one imported"
    assert scene.startswith(str(target)) and renders.startswith(str(target))
    assert int(ncam) >= 3
