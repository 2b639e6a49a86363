"""One clip in, aligned inputs out: the threaded, early-stopping pipeline equals the plain one."""

from __future__ import annotations

import dataclasses
import os
import threading
from pathlib import Path

import numpy as np
import pytest

from affect.media import ClipInfo, decoder_threads, iter_frames, probe, write_mp4
from affect.perception import clip as clip_module
from affect.perception.audio import AudioConfig, clip_mels
from affect.perception.clip import clip_inputs
from affect.perception.face_crops import FaceConfig, NoFaceError, face_windows
from tests.support import (
    face_frames,
    tone,
    write_avi,
    write_synthetic_clip,
    write_tone_wav,
)

FRAMED = FaceConfig(detector="none")


@pytest.fixture(scope="module")
def clip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 1.6 s synthetic clip: 40 frames, three complete windows and 4 trailing frames."""
    return write_synthetic_clip(tmp_path_factory.mktemp("clip") / "actor.mp4")


def test_the_container_declares_the_frames(clip: Path) -> None:
    assert probe(clip).frames == 40


def test_max_frames_stops_decoding(clip: Path) -> None:
    head = list(iter_frames(clip, (64, 64), max_frames=36))
    full = list(iter_frames(clip, (64, 64)))
    assert len(head) == 36 and len(full) == 40
    for a, b in zip(head, full, strict=False):
        np.testing.assert_array_equal(a, b)
    assert list(iter_frames(clip, None, max_frames=0)) == []


def _threads() -> int:
    return len(list(Path("/proc/self/task").iterdir()))


def test_one_decoder_thread_gives_the_same_frames_without_ffmpeg_threads(clip: Path) -> None:
    before = _threads()
    with decoder_threads(1):
        frames = iter_frames(clip)
        one = [next(frames)]
        assert _threads() == before  # decoding on this thread alone
        one += list(frames)
    frames = iter_frames(clip)
    auto = [next(frames)]
    if (os.cpu_count() or 1) > 1:
        assert _threads() > before  # FFmpeg's choice: frame threads
    auto += list(frames)
    assert len(one) == len(auto)
    assert all(np.array_equal(a, b) for a, b in zip(one, auto, strict=True))


def test_the_decoder_setting_holds_in_its_block_and_thread_only() -> None:
    from affect.media import _DECODER_THREADS

    seen: list[int] = []
    with decoder_threads(1):
        t = threading.Thread(target=lambda: seen.append(_DECODER_THREADS.get()))
        t.start()
        t.join()
        seen.append(_DECODER_THREADS.get())
    assert seen == [0, 1] and _DECODER_THREADS.get() == 0
    with pytest.raises(ValueError, match="expected 0 or more, got -1"), decoder_threads(-1):
        pass


@pytest.mark.parametrize("config", [FRAMED, FaceConfig()], ids=["framed", "dlib"])
def test_pipeline_equals_the_stages_run_one_after_the_other(clip: Path, config: FaceConfig) -> None:
    ci = clip_inputs(clip, None, config)
    size = (64, 64) if config.detector == "none" else None
    fw = face_windows(iter_frames(clip, size), config, str(clip))
    mels = clip_mels(clip, AudioConfig(), 25.0, 12, fw.n_frames // 12)
    np.testing.assert_array_equal(ci.faces, fw.means)
    np.testing.assert_array_equal(ci.mels, mels[fw.window_index])
    np.testing.assert_allclose(ci.times, fw.window_index * 12 / 25.0)
    assert ci.n_frames == fw.n_frames == 40  # the 4 trailing frames are counted, not decoded
    assert (ci.frames_without_face, ci.windows_dropped) == (fw.frames_without_face, 0)


def test_same_clip_same_inputs(clip: Path) -> None:
    a, b = clip_inputs(clip, None, FRAMED), clip_inputs(clip, None, FRAMED)
    np.testing.assert_array_equal(a.faces, b.faces)
    np.testing.assert_array_equal(a.mels, b.mels)


def test_audio_shorter_than_the_video_drops_the_late_windows(tmp_path: Path) -> None:
    path = tmp_path / "short_audio.mp4"
    write_mp4(path, face_frames(60), 25.0, tone(1.0), 48000)  # 5 windows of video, 1 s audio
    ci = clip_inputs(path, None, FRAMED)
    # windows start every 0.48 s: those starting inside the 1 s of audio are kept
    assert len(ci.faces) == len(ci.mels) == 3 and ci.windows_dropped == 2
    assert ci.n_frames == 60


def test_a_video_error_is_reported_before_an_audio_error(tmp_path: Path) -> None:
    one = tmp_path / "one.mp4"
    write_mp4(one, face_frames(1), 25.0, None)
    wav = tmp_path / "empty.wav"
    wav.write_bytes(b"")
    with pytest.raises(NoFaceError, match=r"one.mp4: 1 frame\(s\)"):
        clip_inputs(one, wav, FRAMED)


@pytest.mark.parametrize("declared", [0, 400], ids=["unknown", "too many"])
def test_a_wrong_or_missing_frame_count_changes_nothing(
    clip: Path, declared: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    want = clip_inputs(clip, None, FRAMED)

    def fake_probe(path: Path) -> ClipInfo:
        return dataclasses.replace(probe(path), frames=declared)

    monkeypatch.setattr(clip_module, "probe", fake_probe)
    got = clip_inputs(clip, None, FRAMED)
    np.testing.assert_array_equal(got.faces, want.faces)
    np.testing.assert_array_equal(got.mels, want.mels)
    assert got.n_frames == 40


def test_an_avi_with_a_separate_stereo_wav(tmp_path: Path) -> None:
    video = write_avi(tmp_path / "sa01.avi", face_frames(30))
    wav = write_tone_wav(tmp_path / "sa01.wav", 1.5, 44100, channels=2)
    ci = clip_inputs(video, wav, FRAMED)
    mels = clip_mels(wav, AudioConfig(), 25.0, 12, 2)
    assert ci.faces.shape == (2, 3, 64, 64) and ci.n_frames == 30
    np.testing.assert_array_equal(ci.mels, mels)
