"""The GL back-end is chosen at the first renderer: importing nicosim changes no environment
variable, and rendering works with MUJOCO_GL unset (egl or osmesa, probed) or set (respected)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tests.support import ROOT

pytestmark = pytest.mark.render

# Run in a fresh interpreter: MuJoCo and dm_control choose a back-end when first imported.
_SCRIPT = """
import json, os
before = dict(os.environ)
import nicosim, nicosim.head, nicosim.tasks, nicosim.gym, nicosim.cli
changed = sorted(k for k in before.keys() | os.environ.keys() if before.get(k) != os.environ.get(k))
import mujoco
import numpy as np
from dm_control import _render
from nicosim import render, tasks
from nicosim.head import NicoHead

with NicoHead() as head:
    image = head.render("front", 64, 48)
env = tasks.load("nico_head", "express", task_kwargs={"random": 0})
env.reset()
pixels = env.physics.face_pixels("front", 64, 48)
print(json.dumps({
    "changed": changed,
    "backend": render.ensure_gl_backend(),
    "mujoco": mujoco.GLContext.__module__,
    "dm_control": _render.BACKEND,
    "lit": int(image.std() > 0),
    "same": bool(np.array_equal(image, pixels)),
}))
env.physics.close_head()
env.physics.free()
"""


def _run(gl: str | None) -> dict[str, object]:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    if gl is not None:
        env["MUJOCO_GL"] = gl
    env["PYTHONPATH"] = str(ROOT)
    run = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", _SCRIPT],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=ROOT,
    )
    assert run.returncode == 0, run.stderr
    result: dict[str, object] = json.loads(run.stdout.strip().splitlines()[-1])
    return result


def test_import_changes_no_variable_and_the_first_renderer_chooses() -> None:
    result = _run(None)
    assert result["changed"] == []  # MUJOCO_GL stays unset: no lasting choice at import
    backend = result["backend"]
    assert backend in ("egl", "osmesa")
    # MuJoCo and dm_control, imported without MUJOCO_GL, would have made GLFW contexts.
    assert result["mujoco"] == f"mujoco.{backend}" and result["dm_control"] == backend
    assert result["lit"] and result["same"]  # the head and the dm_control physics both render


def test_a_users_mujoco_gl_is_respected() -> None:
    result = _run("osmesa")
    assert result["backend"] == "osmesa" and result["mujoco"] == "mujoco.osmesa"
    assert result["dm_control"] == "osmesa"
    assert result["lit"] and result["same"]
