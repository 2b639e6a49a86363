"""The URDF and the MJCF describe one kinematic chain: forward kinematics agree."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import yourdfpy

from nicosim import paths

FRAMES = {  # URDF link -> (MuJoCo object type, name)
    "left_eye": ("camera", "left_eye"),
    "right_eye": ("camera", "right_eye"),
    "left_brow_panel": ("body", "left_brow_panel"),
    "right_brow_panel": ("body", "right_brow_panel"),
    "mouth_panel": ("body", "mouth_panel"),
    "head": ("body", "head"),
}


@pytest.fixture(scope="module")
def models() -> tuple[mujoco.MjModel, mujoco.MjData, yourdfpy.URDF]:
    model = mujoco.MjModel.from_xml_path(str(paths.scene_xml()))
    urdf = yourdfpy.URDF.load(str(paths.urdf_path()), build_scene_graph=True, load_meshes=False)
    return model, mujoco.MjData(model), urdf


def _mujoco_pose(model: mujoco.MjModel, data: mujoco.MjData, kind: str, name: str) -> np.ndarray:
    if kind == "camera":
        pos, mat = data.cam(name).xpos, data.cam(name).xmat
    else:
        pos, mat = data.body(name).xpos, data.body(name).xmat
    base = data.body("neck_base")
    t_base = np.eye(4)
    t_base[:3, :3], t_base[:3, 3] = base.xmat.reshape(3, 3), base.xpos
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = mat.reshape(3, 3), pos
    return np.linalg.inv(t_base) @ t


def _angle_deg(r: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0))))


def test_urdf_joints_match_mjcf(models: tuple) -> None:
    model, _, urdf = models
    for name in ("head_pan", "head_tilt"):
        joint = urdf.joint_map[name]
        np.testing.assert_allclose(
            [joint.limit.lower, joint.limit.upper], model.joint(name).range, atol=1e-5
        )
        np.testing.assert_allclose(joint.axis, model.joint(name).axis, atol=1e-9)


def test_forward_kinematics_agree(models: tuple) -> None:
    model, data, urdf = models
    rng = np.random.default_rng(7)
    pan_lo, pan_hi = model.joint("head_pan").range
    tilt_lo, tilt_hi = model.joint("head_tilt").range
    for _ in range(25):
        pan, tilt = rng.uniform(pan_lo, pan_hi), rng.uniform(tilt_lo, tilt_hi)
        data.qpos[model.joint("head_pan").qposadr[0]] = pan
        data.qpos[model.joint("head_tilt").qposadr[0]] = tilt
        mujoco.mj_kinematics(model, data)
        mujoco.mj_camlight(model, data)  # camera poses are computed here
        urdf.update_cfg({"head_pan": pan, "head_tilt": tilt})
        for link, (kind, name) in FRAMES.items():
            t_urdf = urdf.get_transform(frame_to=link, frame_from="neck_base")
            t_mj = _mujoco_pose(model, data, kind, name)
            err_mm = 1000 * np.linalg.norm(t_urdf[:3, 3] - t_mj[:3, 3])
            err_deg = _angle_deg(t_urdf[:3, :3].T @ t_mj[:3, :3])
            assert err_mm < 1.0, f"{link}: {err_mm:.3f} mm apart at pan={pan:.3f}, tilt={tilt:.3f}"
            assert err_deg < 0.5, (
                f"{link}: {err_deg:.3f} deg apart at pan={pan:.3f}, tilt={tilt:.3f}"
            )


def test_eye_cameras_look_forward(models: tuple) -> None:
    """At zero pose both eyes look along +x (out of the face) with 60 degree field of view."""
    model, data, _ = models
    data.qpos[:] = 0
    mujoco.mj_forward(model, data)
    for eye in ("left_eye", "right_eye"):
        view_dir = -data.cam(eye).xmat.reshape(3, 3)[:, 2]
        np.testing.assert_allclose(view_dir, [1, 0, 0], atol=1e-9)
        assert model.cam(eye).fovy[0] == pytest.approx(60.0)
    assert data.cam("left_eye").xpos[1] > 0 > data.cam("right_eye").xpos[1]
