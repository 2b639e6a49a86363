"""Face front-end: the real dlib and Haar detectors, crops, 12-frame means, failures."""

from __future__ import annotations

import numpy as np
import pytest
from skimage import data

from affect.data.synthetic import SyntheticConfig, render_clip
from affect.perception.face_crops import (
    Box,
    FaceConfig,
    FaceDetector,
    NoFaceError,
    crop_face,
    face_windows,
)

ASTRONAUT_DLIB = Box(179, 83, 266, 170)  # dlib, no upsampling (ENVIRONMENT.md)


def test_dlib_finds_exactly_the_astronaut_face() -> None:
    boxes = FaceDetector(FaceConfig(detector="dlib", min_face=80)).detect_all(data.astronaut())
    assert boxes == [ASTRONAUT_DLIB]


def test_dlib_on_a_downscaled_frame_maps_the_box_back() -> None:
    # The astronaut enlarged 2x: with min_face 160 the search runs on a half-size copy, which
    # is the original image, so the box must come back as twice the known one.
    img = data.astronaut()
    big = np.ascontiguousarray(np.repeat(np.repeat(img, 2, axis=0), 2, axis=1))
    det = FaceDetector(FaceConfig(min_face=160))
    box = det.detect(big)
    assert box is not None
    want = ASTRONAUT_DLIB.scaled(2.0)
    assert (
        max(abs(a - b) for a, b in zip(box.__dict__.values(), want.__dict__.values(), strict=True))
        <= 4
    )


def test_tracking_finds_the_face_again_near_the_previous_box() -> None:
    img = data.astronaut()
    det = FaceDetector(FaceConfig(min_face=80))
    box = det.detect(img, previous=ASTRONAUT_DLIB)
    assert box is not None
    centre = ((box.left + box.right) / 2, (box.top + box.bottom) / 2)
    assert abs(centre[0] - 222.5) < 8 and abs(centre[1] - 126.5) < 8
    assert 70 <= box.size <= 110


def test_haar_finds_the_astronaut_face() -> None:
    boxes = FaceDetector(FaceConfig(detector="haar", min_face=80)).detect_all(data.astronaut())
    assert len(boxes) == 1
    b = boxes[0]
    assert abs(b.left - 177) < 10 and abs(b.top - 66) < 10 and 80 < b.size < 110


def test_no_face_in_a_picture_that_is_not_a_face() -> None:
    det = FaceDetector(FaceConfig(min_face=80))
    assert det.detect(data.coffee()) is None
    with pytest.raises(NoFaceError, match=r"coffee.*no face found by the dlib detector"):
        face_windows([data.coffee()] * 12, FaceConfig(min_face=80), "coffee.png")


def test_crop_is_64x64_rgb_and_clamped_to_the_frame() -> None:
    img = data.astronaut()
    crop = crop_face(img, ASTRONAUT_DLIB)
    assert crop.shape == (64, 64, 3) and crop.dtype == np.uint8
    edge = crop_face(img, Box(-30, -30, 40, 40), 64)
    assert edge.shape == (64, 64, 3)


def test_dlib_finds_the_synthetic_actors_faces_in_every_frame() -> None:
    cfg = SyntheticConfig(n_actors=3, duration_s=0.96, seed=3)
    det = FaceDetector(FaceConfig())
    for actor, emotion in [(1, "anger"), (2, "surprise"), (3, "sadness")]:
        frames, _ = render_clip(cfg, actor, emotion, 2, 1, 1)
        fw = face_windows(frames, FaceConfig(), f"actor {actor}", det)
        assert fw.frames_without_face == 0, (actor, emotion)
        assert fw.means.shape == (2, 3, 64, 64) and fw.means.dtype == np.float32
        assert 0.0 <= fw.means.min() and fw.means.max() <= 1.0


def test_means_are_the_average_of_12_crops_and_windows_are_grouped_by_index() -> None:
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (64, 64, 3), dtype=np.uint8) for _ in range(30)]
    fw = face_windows(frames, FaceConfig(detector="none"))
    # 30 frames: two complete windows, the 6 trailing frames are not a window
    assert fw.means.shape == (2, 3, 64, 64)
    np.testing.assert_allclose(
        fw.means[1], np.mean(frames[12:24], axis=0).transpose(2, 0, 1) / 255.0, atol=1e-5
    )
    assert list(fw.window_index) == [0, 1] and fw.frames_without_face == 0


def test_frames_without_a_face_are_skipped_and_counted() -> None:
    face = data.astronaut()
    blank = np.full_like(face, 128)
    frames = [face] * 8 + [blank] * 4 + [blank] * 12 + [face] * 12
    fw = face_windows(frames, FaceConfig(min_face=80))
    assert fw.frames_without_face == 16
    assert fw.windows_dropped == 1  # the all-blank window
    assert list(fw.window_index) == [0, 2]


def test_one_frame_is_too_short() -> None:
    with pytest.raises(NoFaceError, match=r"1 frame\(s\); one face window needs 12"):
        face_windows([data.astronaut()], FaceConfig(min_face=80), "one.mp4")


def test_bad_config_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown face detector"):
        FaceConfig(detector="mtcnn")  # type: ignore[arg-type]
