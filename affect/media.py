"""Reading and writing clips through PyAV (FFmpeg): video frames and audio of mp4/avi/wav files.

Reading: every failure is a :class:`MediaError` whose message names the file and the reason, so a
batch job can report which clip was bad and go on. Writing: :func:`write_mp4` (H.264 + AAC) and
:func:`write_wav` (16-bit PCM), each atomic (:func:`affect.io.atomic_write`), so an interrupted
writer never leaves a half-written clip that a later reader would trip on.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av
import numpy as np
import numpy.typing as npt
from av.video.reformatter import VideoReformatter

from affect.errors import InvalidInput
from affect.io import atomic_write
from affect.types import UInt8Array

__all__ = [
    "ClipInfo",
    "FramesAt",
    "MediaError",
    "decoder_threads",
    "frame_rate_fraction",
    "iter_frames",
    "probe",
    "read_audio",
    "read_frames",
    "read_frames_at",
    "write_mp4",
    "write_wav",
]

_FFmpegError = av.error.FFmpegError
_DECODER_THREADS: ContextVar[int] = ContextVar("decoder_threads", default=0)
"""FFmpeg decoder threads of :func:`iter_frames` here (0: FFmpeg's choice, one more than the
cores); set by :func:`decoder_threads`."""


@contextmanager
def decoder_threads(n: int) -> Iterator[None]:
    """Decode video on ``n`` FFmpeg threads within this block (0: FFmpeg's choice).

    The setting is a context variable: it holds for this thread (and the generators it
    iterates), not for others. A replay sets 1: the processes of a study's cluster each get
    one core, and FFmpeg's frame threads would compete with the other workers for theirs.
    The frames are the same with any number of threads.
    """
    if n < 0:
        raise ValueError(f"decoder threads: expected 0 or more, got {n}")
    token = _DECODER_THREADS.set(n)
    try:
        yield
    finally:
        _DECODER_THREADS.reset(token)


class MediaError(InvalidInput):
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

    Decoding runs on FFmpeg's frame threads (see :func:`decoder_threads`); the colour
    conversion (and scaling) of each frame runs in this thread with one reused swscale context
    (swscale's own threads cost more than they save on frames this small).

    Args:
        path: the video.
        size: (width, height) to scale frames to inside the decoder (area averaging), which
            is much cheaper than converting full frames and resizing them afterwards (and
            skips the deblocking filter).
        max_frames: stop after this many frames (None: the whole stream).

    Raises:
        MediaError: no video stream, or a decoding error (the message gives the frame index).
    """
    for _, rgb in _decode(Path(path), size, max_frames):
        yield rgb


def _decode(
    p: Path,
    size: tuple[int, int] | None,
    max_frames: int | None,
    partial: bool = False,
    stop: Callable[[], bool] | None = None,
) -> Iterator[tuple[float | None, npt.NDArray[np.uint8]]]:
    """(time in the stream or None, RGB frame) of each decoded frame: see :func:`iter_frames`
    (``partial`` and ``stop``: see :func:`read_frames_at`)."""
    with _open(p) as c:
        if not c.streams.video:
            raise MediaError(f"{p}: no video stream")
        stream = c.streams.video[0]
        stream.thread_type = "AUTO"
        stream.thread_count = _DECODER_THREADS.get()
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
                if stop is not None and stop():
                    break
                out = rgb.reformat(frame, width, height, "rgb24", interpolation=how, threads=1)
                pts, base = frame.pts, frame.time_base
                at = float(pts * base) if pts is not None and base is not None else None
                yield at, np.asarray(out.to_ndarray(), np.uint8)
                index += 1
                if index == max_frames:
                    break
        except _FFmpegError as exc:
            if not partial:
                raise MediaError(f"{p}: video decoding failed at frame {index} ({exc})") from exc


@dataclass(frozen=True)
class FramesAt:
    """A video's frames resampled to a fixed rate by their timestamps (:func:`read_frames_at`)."""

    decoded: list[npt.NDArray[np.uint8]]
    """Every decoded frame with a timestamp, in time order."""
    times: npt.NDArray[np.float64]
    """The time of each decoded frame, in seconds from the first."""
    source: npt.NDArray[np.int64]
    """Per tick ``k / fps``, the index in :attr:`decoded` of the frame on screen then."""
    fps: float
    """The rate of the ticks."""

    @property
    def frames(self) -> list[npt.NDArray[np.uint8]]:
        """The frame on screen at each tick (a held frame is the same array again)."""
        return [self.decoded[int(i)] for i in self.source]

    @property
    def seconds(self) -> float:
        """How long the video lasts: its last frame is shown for one tick."""
        return float(self.times[-1]) + 1.0 / self.fps

    def held_until(self, seconds: float) -> FramesAt:
        """The ticks until ``seconds``, the last frame held after its time (a sound track that
        ends after the picture: a camera that stalled still showed its last frame)."""
        extra = int(np.floor(seconds * self.fps)) - len(self.source)
        if extra <= 0:
            return self
        held = np.full(extra, len(self.decoded) - 1, np.int64)
        return FramesAt(self.decoded, self.times, np.concatenate([self.source, held]), self.fps)


def read_frames_at(
    path: str | os.PathLike[str],
    fps: float,
    *,
    partial: bool = False,
    stop: Callable[[], bool] | None = None,
) -> FramesAt:
    """The video frames of ``path`` (RGB uint8) at ``fps``, the latest frame shown at each tick
    ``k / fps`` by the frames' own timestamps, for a video whose frames come at irregular
    times (a camera's recording: a browser's WebM gives no frame rate, only timestamps).

    Decoding runs as in :func:`iter_frames` (the :func:`decoder_threads` setting holds); frames
    without a timestamp are passed over.

    Args:
        path: the video.
        fps: the rate to resample to.
        partial: the file is the beginning of a video still being written: a decoding error
            ends the frames, and the last frame (perhaps cut) is left out.
        stop: called before each frame; decoding ends once it says True.

    Raises:
        MediaError: missing, empty or unreadable file, no video stream, a decoding error
            (unless ``partial``), or no frame with a timestamp.
    """
    p = Path(path)
    timed: list[tuple[float, npt.NDArray[np.uint8]]] = []
    for at, rgb in _decode(p, None, None, partial, stop):
        if at is not None:
            timed.append((at, rgb))
    if partial:
        timed = timed[:-1]  # the last frame may be cut: only whole ones are certain
    if not timed:
        raise MediaError(f"{p}: the video holds no frame with a timestamp")
    timed.sort(key=lambda tf: tf[0])
    times = np.array([t for t, _ in timed], np.float64)
    times -= times[0]
    step = 1.0 / fps
    ticks = np.arange(int(np.floor((float(times[-1]) + step) * fps))) * step
    # The frame on screen at each tick: the latest one shown at or before it.
    source = np.maximum(np.searchsorted(times, ticks + 1e-6, side="right") - 1, 0)
    return FramesAt([rgb for _, rgb in timed], times, source.astype(np.int64), fps)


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


def write_mp4(
    path: str | os.PathLike[str],
    frames: Iterable[UInt8Array],
    fps: float = 25.0,
    audio: npt.NDArray[np.floating] | Callable[[], npt.NDArray[np.floating]] | None = None,
    sample_rate: int = 48000,
    *,
    crf: int = 20,
    preset: str = "veryfast",
    threads: int = 1,
    fast_yuv: bool = False,
    total: int | None = None,
    progress: bool = False,
    faststart: bool = False,
) -> Path:
    """Atomically encode RGB frames (and an optional mono sound track) as an H.264/AAC mp4.

    The video is yuv420p, so every player opens it; the frame rate is stored as the exact
    fraction (:func:`frame_rate_fraction`: 25 -> 25/1, 29.97 -> 30000/1001).

    Args:
        path: the ``.mp4`` to write; its folder must exist.
        frames: RGB uint8 frames, all of one even width and height (any iterable: a generator
            is encoded as it yields, never held in memory).
        fps: frame rate.
        audio: mono float samples in [-1, 1], or a function giving them, called after the
            last frame (so a frame generator can build the track as it goes); None: no
            audio track.
        sample_rate: sample rate of ``audio``.
        crf: x264 constant rate factor (lower is better quality).
        preset: x264 speed preset. ``veryfast`` (the default, as a camera's CABAC stream) is
            not bit-reproducible when one process encodes several files; ``ultrafast`` and
            ``superfast`` are, so data that must be the same in every run use ``ultrafast``
            (the synthetic data set, the replay's participants).
        threads: x264 frame threads. A fixed number (never x264's automatic one, which
            follows the machine's cores) keeps the bytes the same on every machine.
        fast_yuv: convert RGB to YUV with OpenCV (BT.601 limited range, 2x2 chroma means),
            about five times cheaper than swscale's conversion (the default) but not
            bit-equal to it. The data sets are written with swscale, the face videos with
            OpenCV, each as it always was.
        total: number of frames, for the progress bar only.
        progress: show a progress bar on stderr (off when stderr is not a terminal).
        faststart: put the index (``moov``) before the frames, so that a browser shows the
            first frame without first fetching the end of the file (for videos served to
            web pages).

    Returns:
        The path written.

    Raises:
        InvalidInput: not an ``.mp4`` path, no frames, frames of odd or different sizes.
    """
    import cv2
    from tqdm import tqdm

    target = Path(path)
    if target.suffix.lower() != ".mp4":
        raise InvalidInput(f"video path {target} must end in .mp4")
    with atomic_write(target) as fh, av.open(fh, mode="w", format="mp4") as out:
        stream = sound = None
        h = w = 0
        for i, img in enumerate(
            tqdm(
                frames,
                total=total,
                desc=f"video {target.name}",
                unit="frame",
                disable=None if progress else True,  # None: off when stderr is not a terminal
                leave=False,
            )
        ):
            if stream is None:
                h, w = img.shape[:2]
                if h % 2 or w % 2:
                    raise InvalidInput(
                        f"{target}: H.264 (yuv420p) needs even frame sizes, got {w}x{h}"
                    )
                stream = out.add_stream("libx264", rate=frame_rate_fraction(fps))
                stream.width, stream.height, stream.pix_fmt = w, h, "yuv420p"
                stream.options = {"crf": str(crf), "preset": preset, "threads": str(threads)}
                # Streams must exist before the first packet is written: the sound track's
                # stream is added now, its samples encoded after the last frame.
                if audio is not None:
                    sound = out.add_stream("aac", rate=sample_rate, layout="mono")
            elif img.shape[:2] != (h, w):
                raise InvalidInput(
                    f"{target}: frame {i} is {img.shape[1]}x{img.shape[0]}, not {w}x{h}"
                )
            rgb = np.ascontiguousarray(img)
            if fast_yuv:
                yuv = np.asarray(cv2.cvtColor(rgb, cv2.COLOR_RGB2YUV_I420), dtype=np.uint8)
                frame = av.VideoFrame.from_ndarray(yuv, format="yuv420p")
            else:
                frame = av.VideoFrame.from_ndarray(rgb, format="rgb24")
            out.mux(stream.encode(frame))
        if stream is None:
            raise InvalidInput(f"{target}: no frames to write")
        out.mux(stream.encode(None))
        if sound is not None and audio is not None:
            samples = audio() if callable(audio) else audio
            pcm = np.clip(np.asarray(samples, dtype=np.float32).reshape(1, -1), -1.0, 1.0)
            if pcm.size:
                aframe = av.AudioFrame.from_ndarray(
                    np.ascontiguousarray(pcm), format="fltp", layout="mono"
                )
                aframe.sample_rate = sample_rate
                out.mux(sound.encode(aframe))
            out.mux(sound.encode(None))
    if faststart:
        _index_first(target)
    return target


def _index_first(path: Path) -> None:
    """Remux ``path`` with its index before the frames (FFmpeg's faststart), atomically."""
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".mp4", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        # Moving the index reads the new file back: FFmpeg writes it by name, not through
        # a Python file object.
        options = {"movflags": "+faststart"}
        with av.open(str(path)) as src, av.open(name, "w", format="mp4", options=options) as dst:
            streams = {s.index: dst.add_stream_from_template(s) for s in src.streams}
            for packet in src.demux():
                if packet.dts is None:  # the demuxer's flush packets
                    continue
                packet.stream = streams[packet.stream.index]
                dst.mux(packet)
        tmp.chmod(path.stat().st_mode & 0o777)
        with tmp.open("rb") as fh:
            os.fsync(fh.fileno())
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_wav(
    path: str | os.PathLike[str], audio: npt.NDArray[np.floating], sample_rate: int = 48000
) -> Path:
    """Atomically write mono or (samples x channels) float audio in [-1, 1] as 16-bit PCM wav."""
    import soundfile as sf

    data = np.clip(np.asarray(audio, dtype=np.float32), -1.0, 1.0)
    with atomic_write(path) as fh:
        sf.write(fh, data, sample_rate, subtype="PCM_16", format="WAV")
    return Path(path)
