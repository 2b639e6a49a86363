"""Audio front-end: 16 kHz mono, pre-emphasis, 0.5 s windows, 64 x 65 log-mel spectrograms.

The paper's audio channel sees the mel spectrogram of each half second of speech, resampled
to 16 kHz and pre-emphasised: 1024-point FFT, a 10 ms (160-sample) Hamming window, 64 mel
bins; with a hop of 125 samples (and centred frames) 8000 samples give 65 frames.

Windows are aligned with the face means: window ``k`` starts at the time of frame
``12 k`` of the video (``12 k / fps`` seconds) and lasts 0.5 s. For audio alone, windows
start every 0.48 s. A window that runs past the end of the audio by less than its length is
padded with silence. Silent windows are allowed: their log-mel is the floor value
``log(amin)``, never NaN, and :func:`silent_windows` reports them.

The spectrograms are librosa's (``melspectrogram`` with centred, zero-padded frames and its
Slaney mel filters), computed for all windows in one batched FFT: only the 160 samples under
the Hamming window of each frame are transformed (zero-padded to ``n_fft``), which gives the
same power spectrum as librosa's window padded to 1024 samples.
"""

from __future__ import annotations

import functools
import os
import threading
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from affect.media import MediaError, read_audio

__all__ = [
    "AudioConfig",
    "AudioTooShortError",
    "audio_mels",
    "audio_windows",
    "clip_mels",
    "log_mel",
    "pre_emphasis",
    "prepare",
    "silent_windows",
    "window_starts",
]


class AudioTooShortError(MediaError):
    """The audio is shorter than one analysis window."""


@dataclass(frozen=True)
class AudioConfig:
    """Settings of the audio front-end (the paper's values by default)."""

    sample_rate: int = 16000
    """Rate the audio is resampled to (Hz)."""
    window_s: float = 0.5
    """Length of one analysis window (seconds)."""
    hop_s: float = 0.48
    """Start-to-start spacing of windows for audio without video (12 frames at 25 fps)."""
    pre_emphasis: float = 0.97
    """Coefficient of the pre-emphasis filter y[n] = x[n] - a x[n-1]."""
    n_fft: int = 1024
    """FFT size ("frequency resolution of 1024")."""
    win_length: int = 160
    """Hamming window length in samples (10 ms at 16 kHz)."""
    hop_length: int = 125
    """STFT hop in samples (8000 / 125 + 1 = 65 frames)."""
    n_mels: int = 64
    """Mel bins."""
    amin: float = 1e-10
    """Power floor before the logarithm (silence maps to log(amin))."""
    silence_rms: float = 1e-4
    """RMS below which a window counts as silent."""

    @property
    def window_samples(self) -> int:
        """Samples per window (8000)."""
        return round(self.window_s * self.sample_rate)

    @property
    def n_frames(self) -> int:
        """Spectrogram frames per window (65)."""
        return self.window_samples // self.hop_length + 1


def pre_emphasis(y: npt.NDArray[np.float32], a: float = 0.97) -> npt.NDArray[np.float32]:
    """First-order high-pass y[n] - a y[n-1] (the first sample is kept)."""
    out = np.empty_like(y)
    out[:1] = y[:1]
    out[1:] = y[1:] - a * y[:-1]
    return out


def window_starts(
    n_samples: int,
    config: AudioConfig,
    fps: float | None = None,
    frames_per_mean: int = 12,
    n_windows: int | None = None,
) -> npt.NDArray[np.int64]:
    """Start samples of the windows: at the face windows' times when ``fps`` is given.

    Without ``n_windows``, every window that starts inside the audio and is at least half
    covered by it is returned.
    """
    hop = frames_per_mean / fps if fps else config.hop_s
    if n_windows is None:
        usable = n_samples - config.window_samples // 2
        n_windows = (
            max(0, int(np.floor(usable / (hop * config.sample_rate))) + 1) if usable >= 0 else 0
        )
        # The first window must be complete: shorter audio is refused by the caller.
    return np.round(np.arange(n_windows) * hop * config.sample_rate).astype(np.int64)


_BATCH = 32
"""Windows transformed at once (bounds the temporary arrays to a few MB)."""


@functools.lru_cache(maxsize=4)
def _filters(
    sample_rate: int, n_fft: int, win_length: int, n_mels: int
) -> tuple[
    npt.NDArray[np.float64], npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.float64]
]:
    """librosa's periodic Hamming window and its mel filters as sparse rows.

    Returns:
        The window, then for the filters one after the other: the FFT bins each weighs, where
        each filter's bins start in that list, and the weights.
    """
    import librosa  # lazy: librosa's first import is slow

    window = np.asarray(librosa.filters.get_window("hamming", win_length, fftbins=True))
    basis = np.asarray(librosa.filters.mel(sr=sample_rate, n_fft=n_fft, n_mels=n_mels))
    rows = [np.flatnonzero(r) if np.any(r) else np.zeros(1, np.intp) for r in basis]
    bins = np.concatenate(rows).astype(np.intp)
    starts = np.cumsum([0] + [len(r) for r in rows[:-1]]).astype(np.intp)
    weights = np.concatenate([basis[m, r] for m, r in enumerate(rows)]).astype(np.float64)
    return window.astype(np.float64), bins, starts, weights


_PREPARED_LOCK = threading.Lock()


def prepare(config: AudioConfig) -> None:
    """Import librosa and soxr and build ``config``'s mel filters, once, in the calling thread.

    The front-end runs clips in threads and each clip's audio in another one. CPython 3.11
    before 3.11.9 can raise ``SystemError: AST constructor recursion depth mismatch`` when
    two threads compile code at the same moment (python/cpython#106905), which first imports
    do; so no worker thread may be the first to import these, or to build the filters.
    """
    with _PREPARED_LOCK:
        import librosa  # noqa: F401  (lazy elsewhere: its first import is slow)
        import soxr  # noqa: F401

        log_mel(np.zeros((1, config.window_samples), np.float32), config)


def log_mel(windows: npt.NDArray[np.float32], config: AudioConfig) -> npt.NDArray[np.float32]:
    """Natural-log mel power spectrogram of each row of ``windows`` (n x 8000) -> n x 64 x 65.

    Equal (to float32 rounding) to ``log(max(librosa.feature.melspectrogram(...), amin))``
    with centred, zero-padded frames. The mel filters are applied as the sparse rows they are
    (each FFT bin feeds at most two filters), in float64 and without BLAS, whose idle worker
    threads would spin on cores the video decoder needs.
    """
    w = np.ascontiguousarray(windows, dtype=np.float32)
    n, length = w.shape
    window, bins, starts, weights = _filters(
        config.sample_rate, config.n_fft, config.win_length, config.n_mels
    )
    win, hop, half = config.win_length, config.hop_length, config.n_fft // 2
    frames = 1 + (length + 2 * half - config.n_fft) // hop
    # librosa centres frame t at sample t*hop and its window at the middle of n_fft samples:
    # the window covers samples t*hop + offset .. + win of the (zero-extended) signal.
    offset = (config.n_fft - win) // 2 - half
    right = max(0, (frames - 1) * hop + offset + win - length)
    out = np.empty((n, config.n_mels, frames), np.float32)
    for i in range(0, n, _BATCH):
        padded = np.pad(w[i : i + _BATCH], ((0, 0), (-offset, right)))
        segs = np.lib.stride_tricks.sliding_window_view(padded, win, axis=-1)[:, ::hop][:, :frames]
        spec = np.fft.rfft(segs * window, n=config.n_fft, axis=-1)
        power = spec.real**2 + spec.imag**2
        mel = np.add.reduceat(power[..., bins] * weights, starts, axis=-1)
        out[i : i + _BATCH] = np.log(np.maximum(mel, config.amin)).transpose(0, 2, 1)
    return out


def audio_windows(
    y: npt.NDArray[np.float32], starts: npt.NDArray[np.int64], config: AudioConfig
) -> npt.NDArray[np.float32]:
    """Cut pre-emphasised windows (n x 8000) at ``starts``, zero-padding past the end."""
    n = config.window_samples
    emph = pre_emphasis(np.asarray(y, np.float32), config.pre_emphasis)
    padded = np.concatenate([emph, np.zeros(n, np.float32)])
    if len(starts) and starts[-1] > len(emph):
        raise ValueError(f"window start {starts[-1]} beyond the audio ({len(emph)} samples)")
    return (
        np.stack([padded[s : s + n] for s in starts])
        if len(starts)
        else np.zeros((0, n), np.float32)
    )


def silent_windows(windows: npt.NDArray[np.float32], config: AudioConfig) -> npt.NDArray[np.bool_]:
    """Which windows are silent (RMS below ``config.silence_rms``)."""
    return np.sqrt(np.mean(np.square(windows, dtype=np.float64), axis=1)) < config.silence_rms


def audio_mels(
    y: npt.NDArray[np.float32],
    source: str,
    config: AudioConfig | None = None,
    fps: float | None = None,
    frames_per_mean: int = 12,
    n_windows: int | None = None,
) -> npt.NDArray[np.float32]:
    """Log-mel windows of decoded audio (mono, at ``config.sample_rate``): n x 64 x 65.

    Args:
        y: the samples, as :func:`affect.media.read_audio` returns them.
        source: the file they came from, for error messages.
        config: front-end settings.
        fps: the video's frame rate, to align windows with its face windows.
        frames_per_mean: frames per face window.
        n_windows: how many windows to return (the face windows' count); windows past the end
            of the audio are padded with silence.

    Raises:
        AudioTooShortError: below one window.
    """
    cfg = config or AudioConfig()
    if len(y) < cfg.window_samples:
        raise AudioTooShortError(
            f"{source}: {len(y) / cfg.sample_rate:.3f} s of audio, shorter than one "
            f"{cfg.window_s} s window"
        )
    starts = window_starts(len(y), cfg, fps, frames_per_mean, n_windows)
    starts = starts[starts < len(y)]
    return log_mel(audio_windows(y, starts, cfg), cfg)


def clip_mels(
    path: str | os.PathLike[str],
    config: AudioConfig | None = None,
    fps: float | None = None,
    frames_per_mean: int = 12,
    n_windows: int | None = None,
) -> npt.NDArray[np.float32]:
    """Log-mel windows of a clip's audio (a wav, or a video's audio track): n x 64 x 65.

    :func:`audio_mels` of the file's decoded audio; ``path`` is the audio or video file, the
    other arguments are :func:`audio_mels`'s.

    Raises:
        MediaError: unreadable file or no audio; AudioTooShortError below one window.
    """
    cfg = config or AudioConfig()
    y = read_audio(path, cfg.sample_rate)
    return audio_mels(y, str(path), cfg, fps, frames_per_mean, n_windows)
