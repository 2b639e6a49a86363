"""Reading clips: video frames and audio tracks of mp4/avi/wav files, through PyAV (FFmpeg).

Every failure is a :class:`MediaError` whose message names the file and the reason, so a batch
job can report which clip was bad and go on.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av
import numpy as np
import numpy.typing as npt
from av.video.reformatter import VideoReformatter

__all__ = ["ClipInfo", "MediaError", "iter_frames", "probe", "read_audio", "read_frames"]

_FFmpegError = av.error.FFmpegError
_DECODER_THREADS = 0
"""FFmpeg decoder threads (0: FFmpeg's choice, one more than the cores)."""


class MediaError(ValueError):
    """A clip cannot be used: missing, empty, corrupt, or lacking the stream asked for."""


@dataclass(frozen=True)
class ClipInfo:
    """What a media file holds."""

    path: Path
    """The file."""
    fps: float | None
    """Video frame rate, or None without a video stream."""
    width: int
    """Frame width in pixels (0 without video)."""
    height: int
    """Frame height in pixels (0 without video)."""
    has_audio: bool
    """Whether the file has an audio stream."""
    duration_s: float | None
    """Container duration in seconds, where the container says."""
    frames: int = 0
    """Video frames the container declares (0 where it does not say)."""


def _open(path: str | os.PathLike[str]) -> av.container.InputContainer:
    p = Path(path)
    if not p.is_file():
        raise MediaError(f"{p}: no such file")
    if p.stat().st_size == 0:
        raise MediaError(f"{p}: empty file (0 bytes)")
    try:
        return av.open(str(p), mode="r")
    except (_FFmpegError, UnicodeDecodeError, OSError) as exc:
        raise MediaError(f"{p}: not a readable media file ({exc})") from exc


def probe(path: str | os.PathLike[str]) -> ClipInfo:
    """Describe a media file without decoding it.

    Raises:
        MediaError: missing, empty or unreadable file.
    """
    p = Path(path)
    with _open(p) as c:
        fps: float | None = None
        width = height = frames = 0
        if c.streams.video:
            vs = c.streams.video[0]
            rate = vs.average_rate or vs.base_rate or vs.guessed_rate
            fps = float(rate) if rate else None
            width, height = vs.codec_context.width, vs.codec_context.height
            frames = max(0, int(vs.frames or 0))
        duration = float(c.duration) / 1e6 if c.duration else None
        return ClipInfo(p, fps, width, height, bool(c.streams.audio), duration, frames)


def iter_frames(
    path: str | os.PathLike[str],
    size: tuple[int, int] | None = None,
    max_frames: int | None = None,
) -> Iterator[npt.NDArray[np.uint8]]:
    """Yield the video frames of ``path`` as RGB ``uint8`` arrays (height x width x 3).

    Decoding runs on FFmpeg's frame threads; the colour conversion (and scaling) of each
    frame runs in this thread with one reused swscale context (swscale's own threads cost
    more than they save on frames this small).

    Args:
        path: the video.
        size: (width, height) to scale frames to inside the decoder (area averaging), which
            is much cheaper than converting full frames and resizing them afterwards (and
            skips the deblocking filter).
        max_frames: stop after this many frames (None: the whole stream).

    Raises:
        MediaError: no video stream, or a decoding error (the message gives the frame index).
    """
    p = Path(path)
    with _open(p) as c:
        if not c.streams.video:
            raise MediaError(f"{p}: no video stream")
        stream = c.streams.video[0]
        stream.thread_type = "AUTO"
        stream.thread_count = _DECODER_THREADS
        if size is not None:
            # Frames bound for a small size do not need H.264's deblocking (about 15% of
            # the decoding time); the block edges it smooths vanish in the downscaling.
            stream.codec_context.options = {"skip_loop_filter": "all"}
        width, height = size if size is not None else (None, None)
        how = "AREA" if size is not None else None  # no scaling: swscale's plain conversion
        rgb = VideoReformatter()
        index = 0
        try:
            for frame in c.decode(stream):
                if max_frames is not None and index >= max_frames:
                    break
                out = rgb.reformat(frame, width, height, "rgb24", interpolation=how, threads=1)
                yield np.asarray(out.to_ndarray(), np.uint8)
                index += 1
                if index == max_frames:
                    break
        except _FFmpegError as exc:
            raise MediaError(f"{p}: video decoding failed at frame {index} ({exc})") from exc


def read_frames(path: str | os.PathLike[str]) -> tuple[list[npt.NDArray[np.uint8]], float]:
    """All video frames of ``path`` (RGB uint8) and the frame rate.

    Raises:
        MediaError: see :func:`iter_frames`; also a file with no decodable frame.
    """
    info = probe(path)
    frames = list(iter_frames(path))
    if not frames:
        raise MediaError(f"{info.path}: the video stream has no decodable frame")
    return frames, float(info.fps or 25.0)


def read_audio(path: str | os.PathLike[str], sample_rate: int = 16000) -> npt.NDArray[np.float32]:
    """Decode the audio of ``path`` (a wav, or the audio track of a video), mono, resampled.

    Channels are mixed down by their mean; resampling uses soxr (high quality). Integer
    samples are scaled to [-1, 1].

    Raises:
        MediaError: missing/empty/corrupt file, no audio stream, or no decodable sample.
    """
    import soxr  # soxr ships with librosa; imported here to keep `import affect` light

    p = Path(path)
    chunks: list[np.ndarray] = []
    rate = 0
    with _open(p) as c:
        if not c.streams.audio:
            raise MediaError(f"{p}: no audio stream")
        stream = c.streams.audio[0]
        # Decode to float planar so every codec and bit depth arrive the same way.
        resampler = av.AudioResampler(format="fltp")
        try:
            for frame in c.decode(stream):
                rate = frame.sample_rate
                for out in resampler.resample(frame):
                    chunks.append(out.to_ndarray())
            for out in resampler.resample(None):
                chunks.append(out.to_ndarray())
        except _FFmpegError as exc:
            raise MediaError(f"{p}: audio decoding failed ({exc})") from exc
    if not chunks or rate <= 0:
        raise MediaError(f"{p}: the audio stream has no decodable sample")
    samples = np.concatenate(chunks, axis=1).astype(np.float32)  # channels x samples
    mono = samples.mean(axis=0)
    if not np.all(np.isfinite(mono)):
        raise MediaError(f"{p}: audio contains NaN or infinite samples")
    if rate != sample_rate:
        mono = soxr.resample(mono, rate, sample_rate, quality="HQ").astype(np.float32)
    return np.ascontiguousarray(mono, dtype=np.float32)


def frame_rate_fraction(fps: float) -> Fraction:
    """A frame rate as the exact fraction encoders want (25 -> 25/1, 29.97 -> 30000/1001)."""
    return Fraction(fps).limit_denominator(1001)
