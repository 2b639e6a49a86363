"""Writing clips in the formats the readers expect: mp4 (H.264 video + AAC audio) and wav.

Files are written atomically (a temporary sibling renamed into place), so an interrupted
generator never leaves a half-written clip that a later reader would trip on.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import av
import numpy as np
import numpy.typing as npt
import soundfile as sf

from affect.io import atomic_write
from affect.perception.media import frame_rate_fraction

__all__ = ["write_mp4", "write_wav"]


def write_mp4(
    path: str | os.PathLike[str],
    frames: Sequence[npt.NDArray[np.uint8]] | npt.NDArray[np.uint8],
    fps: float = 25.0,
    audio: npt.NDArray[np.floating] | None = None,
    sample_rate: int = 48000,
    crf: int = 20,
    preset: str = "veryfast",
) -> None:
    """Write RGB frames (and optional mono audio in [-1, 1]) as an H.264/AAC mp4.

    Args:
        path: the mp4 to write; its folder must exist.
        frames: RGB uint8 frames, all of one even width and height.
        fps: frame rate.
        audio: mono float samples, or None for a video without an audio track.
        sample_rate: sample rate of ``audio``.
        crf: x264 constant rate factor (lower is better quality).
        preset: x264 speed preset. ``veryfast`` (the default, as a camera's CABAC stream) is
            not bit-reproducible when one process encodes several files; ``ultrafast`` and
            ``superfast`` are, so data that must be the same in every run use ``ultrafast``
            (the synthetic data set, the replay's participants).

    Raises:
        ValueError: no frames, frames of different or odd sizes.
    """
    if len(frames) == 0:
        raise ValueError(f"{path}: no frames to write")
    h, w = frames[0].shape[:2]
    if h % 2 or w % 2:
        raise ValueError(f"{path}: H.264 (yuv420p) needs even frame sizes, got {w}x{h}")
    with atomic_write(path) as fh, av.open(fh, mode="w", format="mp4") as out:
        vs = out.add_stream("libx264", rate=frame_rate_fraction(fps))
        vs.width, vs.height, vs.pix_fmt = w, h, "yuv420p"
        # One thread keeps the encoding deterministic and polite on a shared machine.
        vs.options = {"crf": str(crf), "preset": preset, "threads": "1"}
        as_ = None
        if audio is not None:
            as_ = out.add_stream("aac", rate=sample_rate, layout="mono")
        for i, img in enumerate(frames):
            if img.shape[:2] != (h, w):
                raise ValueError(f"{path}: frame {i} is {img.shape[1]}x{img.shape[0]}, not {w}x{h}")
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(img), format="rgb24")
            out.mux(vs.encode(frame))
        out.mux(vs.encode(None))
        if as_ is not None and audio is not None:
            pcm = np.clip(np.asarray(audio, dtype=np.float32), -1.0, 1.0)[None, :]
            aframe = av.AudioFrame.from_ndarray(
                np.ascontiguousarray(pcm), format="fltp", layout="mono"
            )
            aframe.sample_rate = sample_rate
            out.mux(as_.encode(aframe))
            out.mux(as_.encode(None))


def write_wav(
    path: str | os.PathLike[str], audio: npt.NDArray[np.floating], sample_rate: int = 48000
) -> None:
    """Write mono or (samples x channels) float audio in [-1, 1] as 16-bit PCM wav."""
    data = np.clip(np.asarray(audio, dtype=np.float32), -1.0, 1.0)
    with atomic_write(path) as fh:
        sf.write(fh, data, sample_rate, subtype="PCM_16", format="WAV")
