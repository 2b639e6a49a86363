"""Small real files for the perception tests, made by code (nothing is downloaded)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from affect.data.synthetic import SyntheticConfig, render_clip
from affect.media import write_mp4, write_wav

__all__ = ["SMALL", "tone", "write_synthetic_clip"]

SMALL = SyntheticConfig(n_actors=2, duration_s=1.6, seed=7)
"""A tiny synthetic config: 1.6 s clips (40 frames, 3 windows)."""


def tone(seconds: float, rate: int = 48000, freq: float = 220.0, channels: int = 1) -> np.ndarray:
    """A sine tone, (samples,) or (samples, channels)."""
    t = np.arange(round(seconds * rate)) / rate
    y = (0.3 * np.sin(2 * np.pi * freq * t)).astype(np.float32)
    return y if channels == 1 else np.stack([y] * channels, axis=1)


def write_synthetic_clip(
    path: Path,
    emotion: str = "happiness",
    actor: int = 1,
    config: SyntheticConfig = SMALL,
    with_audio: bool = True,
) -> Path:
    """Render one synthetic actor clip to ``path`` (mp4 with or without its audio track)."""
    import soxr

    frames, audio16 = render_clip(config, actor, emotion, 2, 1, 1)
    audio = soxr.resample(audio16, 16000, 48000).astype(np.float32) if with_audio else None
    path.parent.mkdir(parents=True, exist_ok=True)
    write_mp4(path, frames, config.fps, audio, 48000)
    return path


def write_tone_wav(path: Path, seconds: float, rate: int = 48000, channels: int = 1) -> Path:
    """A wav of a tone."""
    write_wav(path, tone(seconds, rate, channels=channels), rate)
    return path


def write_avi(path: Path, frames: list[np.ndarray], fps: int = 25) -> Path:
    """A real AVI (MPEG-4 part 2 video, no audio), as SAVEE's video clips are."""
    import av

    path.parent.mkdir(parents=True, exist_ok=True)
    with av.open(str(path), mode="w", format="avi") as out:
        vs = out.add_stream("mpeg4", rate=fps)
        vs.width, vs.height, vs.pix_fmt = frames[0].shape[1], frames[0].shape[0], "yuv420p"
        for img in frames:
            out.mux(vs.encode(av.VideoFrame.from_ndarray(img, format="rgb24")))
        out.mux(vs.encode(None))
    return path


def face_frames(n: int = 24, size: int = 64, seed: int = 0) -> list[np.ndarray]:
    """``n`` framed noise frames (for ``detector=none``)."""
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, (size, size, 3), dtype=np.uint8) for _ in range(n)]
