"""Audio front-end: decoding, mono mix, resampling, pre-emphasis, windows, log-mels."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from affect.media import MediaError, read_audio, write_mp4, write_wav
from affect.perception.audio import (
    AudioConfig,
    AudioTooShortError,
    audio_windows,
    clip_mels,
    log_mel,
    pre_emphasis,
    silent_windows,
    window_starts,
)
from tests.support import tone

CFG = AudioConfig()


def test_paper_geometry_is_64_mels_by_65_frames() -> None:
    out = log_mel(np.zeros((3, CFG.window_samples), np.float32), CFG)
    assert CFG.window_samples == 8000 and CFG.n_frames == 65
    assert out.shape == (3, 64, 65) and out.dtype == np.float32


def test_silent_windows_are_the_floor_not_nan() -> None:
    w = np.zeros((2, 8000), np.float32)
    out = log_mel(w, CFG)
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(out, np.log(CFG.amin), rtol=1e-6)
    assert silent_windows(w, CFG).tolist() == [True, True]


def test_pre_emphasis_by_hand() -> None:
    y = np.array([1.0, 2.0, 3.0], np.float32)
    np.testing.assert_allclose(pre_emphasis(y, 0.97), [1.0, 2.0 - 0.97, 3.0 - 1.94], rtol=1e-6)


def test_windows_follow_the_face_windows() -> None:
    starts = window_starts(16000 * 3, CFG, fps=25.0, frames_per_mean=12, n_windows=4)
    np.testing.assert_array_equal(starts, [0, 7680, 15360, 23040])  # 0.48 s apart
    # 30 fps: 12 frames are 0.4 s
    np.testing.assert_array_equal(
        window_starts(48000, CFG, fps=30.0, n_windows=3), [0, 6400, 12800]
    )


def test_last_window_is_padded_with_silence() -> None:
    y = np.ones(9000, np.float32)
    w = audio_windows(y, np.array([0, 7680]), CFG)
    assert w.shape == (2, 8000)
    assert np.all(w[1, 9000 - 7680 :] == 0.0)


def test_stereo_48k_wav_is_mixed_down_and_resampled(tmp_path: Path) -> None:
    path = tmp_path / "stereo.wav"
    write_wav(path, tone(1.0, 48000, 440.0, channels=2), 48000)
    y = read_audio(path)
    assert y.dtype == np.float32 and y.ndim == 1 and abs(len(y) - 16000) <= 2
    spec = np.abs(np.fft.rfft(y))
    assert abs(np.argmax(spec) * 16000 / len(y) - 440.0) < 3.0


def test_an_mp4_audio_track_is_decoded(tmp_path: Path) -> None:
    path = tmp_path / "a.mp4"
    frames = [np.zeros((64, 64, 3), np.uint8)] * 25
    write_mp4(path, frames, 25.0, tone(1.0, 48000), 48000)
    mels = clip_mels(path, CFG, fps=25.0, n_windows=2)
    assert mels.shape == (2, 64, 65) and np.all(np.isfinite(mels))


def test_audio_shorter_than_one_window_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "short.wav"
    write_wav(path, tone(0.3, 16000), 16000)
    with pytest.raises(AudioTooShortError, match=r"short.wav: 0.300 s of audio, shorter than"):
        clip_mels(path, CFG)


def test_zero_byte_wav_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "empty.wav"
    path.write_bytes(b"")
    with pytest.raises(MediaError, match=r"empty.wav: empty file \(0 bytes\)"):
        clip_mels(path, CFG)


def test_garbage_wav_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "noise.wav"
    path.write_bytes(b"RIFF" + bytes(range(256)) * 4)
    with pytest.raises(MediaError, match=r"noise.wav: "):
        clip_mels(path, CFG)


def test_video_without_audio_track_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "mute.mp4"
    write_mp4(path, [np.zeros((64, 64, 3), np.uint8)] * 25, 25.0, None)
    with pytest.raises(MediaError, match=r"mute.mp4: no audio stream"):
        read_audio(path)


def test_batched_log_mel_equals_librosa() -> None:
    import librosa

    rng = np.random.default_rng(3)
    w = np.concatenate(
        [
            0.1 * rng.standard_normal((70, CFG.window_samples)),  # more than one batch of 64
            tone(0.5, 16000, 440.0)[None, :],
            np.zeros((1, CFG.window_samples)),
        ]
    ).astype(np.float32)
    want = librosa.feature.melspectrogram(
        y=w,
        sr=16000,
        n_fft=1024,
        hop_length=125,
        win_length=160,
        window="hamming",
        n_mels=64,
        power=2.0,
    )
    got = log_mel(w, CFG)
    assert got.shape == (72, 64, 65) and got.dtype == np.float32
    np.testing.assert_allclose(got, np.log(np.maximum(want, CFG.amin)), rtol=0, atol=1e-4)
