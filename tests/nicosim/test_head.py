"""NicoHead: expressions on the LED textures, neck, cameras, both rendering paths, bad input."""

from __future__ import annotations

from collections.abc import Iterator

import mujoco
import numpy as np
import pytest
from dm_control import mujoco as dm_mujoco

from affect.expression.layout import preset, wavelet_slice
from nicosim import paths
from nicosim.errors import InvalidInput
from nicosim.head import NicoHead
from nicosim.wavelet import rasterize

pytestmark = pytest.mark.render


@pytest.fixture(scope="module")
def head() -> Iterator[NicoHead]:
    with NicoHead() as h:
        yield h


@pytest.fixture()
def neutral(head: NicoHead) -> NicoHead:
    head.set_expression(preset("neutral"))
    head.set_neck(0.0, 0.0)
    return head


def test_render_every_camera(neutral: NicoHead) -> None:
    assert set(neutral.cameras) >= {"front", "left_eye", "right_eye"}
    for camera in neutral.cameras:
        img = neutral.render(camera, 64, 48)
        assert img.shape == (48, 64, 3) and img.dtype == np.uint8


def test_expression_lights_the_panels(neutral: NicoHead) -> None:
    before = neutral.render("front", 320, 240).astype(int)
    assert neutral.set_expression(preset("happiness"))
    after = neutral.render("front", 320, 240).astype(int)
    changed = np.abs(after - before).sum(axis=2) > 30
    rows, cols = np.nonzero(changed)
    assert changed.sum() > 100, "the LEDs visibly changed"
    # Only the LED panels change: nothing outside the face's central region moves.
    assert rows.min() > 20 and rows.max() < 200 and cols.min() > 80 and cols.max() < 240
    # Newly lit LEDs glow red.
    redness = lambda img: img[:, :, 0] - img[:, :, 1]  # noqa: E731
    assert ((redness(after) - redness(before)) > 80).sum() > 50


def test_leds_follow_the_code(neutral: NicoHead) -> None:
    code = preset("anger")
    neutral.set_expression(code)
    assert neutral.leds == rasterize(code)
    np.testing.assert_array_equal(neutral.code, code)


def test_textures_change_only_when_leds_change(
    neutral: NicoHead, monkeypatch: pytest.MonkeyPatch
) -> None:
    from nicosim import leds

    uploads: list[tuple[int, int]] = []
    real_upload = leds.upload_rows

    def counting_upload(gl_name: int, atlas: np.ndarray, top: int, bottom: int) -> None:
        uploads.append((top, bottom))
        real_upload(gl_name, atlas, top, bottom)

    monkeypatch.setattr(leds, "upload_rows", counting_upload)
    neutral.render("front", 320, 240)
    uploads.clear()
    version = neutral.texture_version
    for _ in range(3):
        assert not neutral.set_expression(preset("neutral"))
        neutral.render("front", 320, 240)
    # A tiny change of one parameter that moves no LED uploads nothing either.
    code = preset("neutral")
    code[wavelet_slice("upper_lip")][3] += 0.001
    assert not neutral.set_expression(code)
    neutral.render("front", 320, 240)
    assert uploads == [] and neutral.texture_version == version
    # Changing only the mouth uploads, once, just the atlas rows from the first to the last
    # mouth row whose LEDs changed.
    before = neutral.leds.mouth
    code = preset("neutral")
    code[wavelet_slice("upper_lip")] = preset("happiness")[wavelet_slice("upper_lip")]
    assert neutral.set_expression(code)
    img = neutral.render("front", 320, 240)
    neutral.render("front", 320, 240)
    changed = np.flatnonzero((neutral.leds.mouth != before).any(axis=1))
    mouth_top, t = leds.PANEL_ORIGIN["mouth"][0], leds.TEXELS
    assert uploads == [(mouth_top + t * changed[0], mouth_top + t * (changed[-1] + 1))]
    # What was uploaded is what a fresh context shows.
    with NicoHead(code=code) as fresh:
        np.testing.assert_array_equal(fresh.render("front", 320, 240), img)


def test_read_back_is_exactly_mujocos(neutral: NicoHead) -> None:
    """The head reads frames back as RGBA and converts them itself: the same pixels as
    ``mujoco.Renderer.render`` of the same context gives."""
    neutral.set_expression(preset("surprise"))
    for camera in ("front", "left_eye"):
        img = neutral.render(camera, 200, 150)
        renderer = neutral._views[(200, 150)].renderer
        renderer.update_scene(neutral.data, camera, scene_option=neutral.scene_option(camera))
        np.testing.assert_array_equal(img, renderer.render())
        assert img.flags.c_contiguous and img is not neutral.render(camera, 200, 150)


def test_a_context_that_missed_changes_gets_all_of_them() -> None:
    """A context that skipped several versions is sent every row changed since it rendered,
    not only the rows of the latest change (here the brows, then the mouth, change)."""
    code = preset("neutral")
    with NicoHead(code=code) as head:
        head.render("front", 160, 120)  # this context holds the neutral face
        for wavelets, emotion in (
            (("left_brow", "right_brow"), "anger"),
            (("upper_lip",), "happiness"),
        ):
            for w in wavelets:
                code[wavelet_slice(w)] = preset(emotion)[wavelet_slice(w)]
            assert head.set_expression(code)
            head.render("front", 96, 72)  # another context follows every change
        with NicoHead(code=code) as fresh:
            for width, height in ((160, 120), (96, 72)):
                np.testing.assert_array_equal(
                    head.render("front", width, height), fresh.render("front", width, height)
                )


def test_neck_turns_the_head_and_the_eyes(neutral: NicoHead) -> None:
    eye_before = neutral.data.cam("left_eye").xpos.copy()
    img_before = neutral.render("front", 160, 120)
    neutral.set_neck(0.6, -0.3)
    assert neutral.neck.pan == pytest.approx(0.6) and neutral.neck.tilt == pytest.approx(-0.3)
    assert not np.allclose(neutral.data.cam("left_eye").xpos, eye_before)
    assert np.abs(neutral.render("front", 160, 120).astype(int) - img_before).mean() > 5
    # The pose is held: actuator targets equal the joint angles, so stepping keeps it.
    for _ in range(200):
        mujoco.mj_step(neutral.model, neutral.data)
    assert neutral.neck.pan == pytest.approx(0.6, abs=0.02)
    assert neutral.neck.tilt == pytest.approx(-0.3, abs=0.02)


def test_dm_control_physics_renders_the_same_face() -> None:
    physics = dm_mujoco.Physics.from_xml_path(str(paths.scene_xml()))
    wrapped = NicoHead(physics=physics)
    wrapped.set_expression(preset("happiness"))
    wrapped.render("front", 320, 240)
    wrapped.set_expression(preset("anger"))  # needs a texture upload to the physics' context
    via_head = wrapped.render("front", 320, 240)
    direct = physics.render(240, 320, camera_id="front")  # physics.render shows the LEDs too
    np.testing.assert_array_equal(direct, via_head)
    with NicoHead() as own:
        for emotion in ("anger", "happiness"):
            own.set_expression(preset(emotion))
            wrapped.set_expression(preset(emotion))
            b = own.render("front", 320, 240)
            # Rendering alternates between two GL contexts on one thread: both stay right.
            a = wrapped.render("front", 320, 240)
            assert np.sqrt(np.mean((a.astype(float) - b) ** 2)) < 1.0, emotion


@pytest.mark.parametrize(
    ("code", "message"),
    [
        (np.zeros(12), "16 numbers"),
        (np.r_[np.zeros(15), np.nan], "non-finite"),
        (np.r_[np.zeros(15), 1.01], "outside"),
    ],
)
def test_bad_codes(head: NicoHead, code: np.ndarray, message: str) -> None:
    before = head.leds
    with pytest.raises(InvalidInput, match=message):
        head.set_expression(code)
    assert head.leds == before, "a rejected code changes nothing"


def test_bad_camera_size_and_neck(head: NicoHead) -> None:
    with pytest.raises(InvalidInput, match="valid cameras: front"):
        head.render("nose")
    for size in [(0, 240), (320, 10**6), (320.5, 240)]:
        with pytest.raises(InvalidInput, match="must be an integer"):
            head.render("front", *size)  # type: ignore[arg-type]
    with pytest.raises(InvalidInput, match=r"head_tilt .* outside"):
        head.set_neck(0.0, 2.0)
    with pytest.raises(InvalidInput, match="head_pan"):
        head.set_neck(float("nan"), 0.0)


def test_atlas_holds_each_panel_image() -> None:
    """The texture atlas in model.tex_data holds exactly the panels' LED images."""
    from nicosim.leds import PANEL_ORIGIN, panel_image

    head = NicoHead(code=preset("surprise"))
    for emotion in ("anger", "happiness", "neutral"):
        head.set_expression(preset(emotion))
        tex = head.model.texture("face_leds")
        atlas = head.model.tex_data[tex.adr[0] : tex.adr[0] + tex.height[0] * tex.width[0] * 3]
        atlas = atlas.reshape(tex.height[0], tex.width[0], 3)
        for name, matrix in head.leds.panels().items():
            img = panel_image(matrix)
            r0, c0 = PANEL_ORIGIN[name]
            region = atlas[r0 : r0 + img.shape[0], c0 : c0 + img.shape[1]]
            np.testing.assert_array_equal(region, img, err_msg=f"{emotion}: {name}")
