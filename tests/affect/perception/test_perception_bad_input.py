"""Bad input: every case is a clear error naming the file, or a counted skip."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from skimage import data

from affect.data import read_dataset
from affect.media import MediaError, write_mp4, write_wav
from affect.perception.audio import AudioConfig
from affect.perception.clip import clip_inputs
from affect.perception.face_crops import FaceConfig, NoFaceError
from affect.perception.features import NoUsableDataError, extract_dataset
from tests.support import face_frames, tone

FRAMED = FaceConfig(detector="none")


def _good(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_mp4(path, face_frames(24), 25.0, tone(1.0), 48000)
    return path


def test_truncated_mp4(tmp_path: Path) -> None:
    good = _good(tmp_path / "good.mp4")
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(MediaError, match=r"cut.mp4: not a readable media file"):
        clip_inputs(cut, None, FRAMED)


def test_corrupt_mp4(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mp4"
    bad.write_bytes(np.random.default_rng(0).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    with pytest.raises(MediaError, match=r"bad.mp4: not a readable media file"):
        clip_inputs(bad, None, FRAMED)


def test_zero_byte_separate_wav(tmp_path: Path) -> None:
    video = tmp_path / "v.mp4"
    write_mp4(video, face_frames(24), 25.0, None)
    wav = tmp_path / "empty.wav"
    wav.write_bytes(b"")
    with pytest.raises(MediaError, match=r"empty.wav: empty file \(0 bytes\)"):
        clip_inputs(video, wav, FRAMED)


def test_video_without_audio_with_and_without_a_wav(tmp_path: Path) -> None:
    video = tmp_path / "mute.mp4"
    write_mp4(video, face_frames(24), 25.0, None)
    with pytest.raises(MediaError, match=r"mute.mp4: the video has no audio track and no sep"):
        clip_inputs(video, None, FRAMED)
    wav = tmp_path / "voice.wav"
    write_wav(wav, tone(1.0, 22050), 22050)  # another sample rate: resampled
    ci = clip_inputs(video, wav, FRAMED)
    assert ci.faces.shape == (2, 3, 64, 64) and ci.mels.shape == (2, 64, 65)


def test_clip_of_one_frame(tmp_path: Path) -> None:
    one = tmp_path / "one.mp4"
    write_mp4(one, face_frames(1), 25.0, tone(1.0), 48000)
    with pytest.raises(NoFaceError, match=r"one.mp4: 1 frame\(s\); one face window needs 12"):
        clip_inputs(one, None, FRAMED)


def test_video_of_something_that_is_not_a_face(tmp_path: Path) -> None:
    coffee = np.ascontiguousarray(data.coffee()[:400, :600])
    clip = tmp_path / "coffee.mp4"
    write_mp4(clip, [coffee] * 12, 25.0, tone(1.0), 48000)
    with pytest.raises(NoFaceError, match=r"coffee.mp4: no face found by the dlib detector"):
        clip_inputs(clip, None, FaceConfig(min_face=80))


def test_batch_goes_on_past_a_bad_clip_and_names_it(tmp_path: Path) -> None:
    root = tmp_path / "data"
    _good(root / "Actor_01" / "01-01-03-01-01-01-01.mp4")
    _good(root / "Actor_02" / "01-01-04-01-01-01-02.mp4")
    bad = root / "Actor_02" / "01-01-05-01-01-01-02.mp4"
    bad.write_bytes(b"\x00" * 100)
    feats = extract_dataset(
        read_dataset("ravdess", root), FRAMED, AudioConfig(), tmp_path / "cache", progress=False
    )
    assert feats.clip_names == ["01-01-03-01-01-01-01.mp4", "01-01-04-01-01-01-02.mp4"]
    assert len(feats.failures) == 1 and feats.failures[0][0] == str(bad)
    assert "not a readable media file" in feats.failures[0][1]
    assert feats.faces.shape == (4, 3, 64, 64) and list(feats.labels) == [1, 1, 2, 2]
    # the cache is used the second time and gives the same inputs
    again = extract_dataset(
        read_dataset("ravdess", root), FRAMED, AudioConfig(), tmp_path / "cache", progress=False
    )
    np.testing.assert_array_equal(again.faces, feats.faces)


def test_folder_without_a_usable_clip(tmp_path: Path) -> None:
    (tmp_path / "Actor_01").mkdir()
    (tmp_path / "Actor_01" / "readme.mp4").write_bytes(b"")
    index = read_dataset("ravdess", tmp_path)
    with pytest.raises(NoUsableDataError, match=r"no usable ravdess clip"):
        extract_dataset(index, FRAMED, AudioConfig(), progress=False)
    (tmp_path / "Actor_01" / "01-01-03-01-01-01-01.mp4").write_bytes(b"broken")
    broken = r"none of 1 clips could be used \(.*01-01-03-01-01-01-01.mp4: "
    with pytest.raises(NoUsableDataError, match=broken):
        extract_dataset(read_dataset("ravdess", tmp_path), FRAMED, AudioConfig(), progress=False)
