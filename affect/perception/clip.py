"""One clip in, aligned network inputs out: face means and log-mel windows per 0.48 s.

Window ``k`` is frames ``12k .. 12k+11`` of the video and the 0.5 s of audio starting at the
first of them. Windows without enough faces are dropped from both channels, so the two
inputs of every kept window describe the same moment.

The audio is decoded and turned into log-mels in a second thread while the video decodes
(FFmpeg, numpy's FFT and soxr release the GIL), and decoding stops after the last complete
face window where the container gives the frame count (the trailing frames are never used).
A clip decoded already (a live recording, resampled to the perception's frame rate) goes
through :func:`decoded_inputs`, with the same alignment.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from affect.media import MediaError, iter_frames, probe, read_audio
from affect.perception.audio import AudioConfig, audio_mels, prepare
from affect.perception.face_crops import Detector, FaceConfig, FaceWindows, face_windows

__all__ = ["ClipInputs", "clip_inputs", "decoded_inputs"]


@dataclass(frozen=True)
class ClipInputs:
    """Aligned inputs of one clip."""

    faces: npt.NDArray[np.float32]
    """Mean faces, (windows, 3, 64, 64) RGB in [0, 1]."""
    mels: npt.NDArray[np.float32]
    """Log-mel spectrograms, (windows, 64, 65)."""
    times: npt.NDArray[np.float64]
    """Start time of each window in seconds."""
    n_frames: int
    """Video frames of the clip (frames after the last complete window are counted from the
    container, not decoded)."""
    frames_without_face: int
    """Frames skipped for want of a face."""
    windows_dropped: int
    """Windows dropped for want of faces."""


def clip_inputs(
    video: str | os.PathLike[str],
    audio: str | os.PathLike[str] | None = None,
    face_config: FaceConfig | None = None,
    audio_config: AudioConfig | None = None,
    detector: Detector | None = None,
) -> ClipInputs:
    """Face means and aligned log-mels of a video clip.

    Args:
        video: the video file (mp4, avi, ...).
        audio: a separate audio file; by default the video's own audio track.
        face_config: face front-end settings.
        audio_config: audio front-end settings.
        detector: a detector to reuse across clips (built from ``face_config`` otherwise).

    Raises:
        MediaError: unreadable video or audio, or a video with no audio track and no ``audio``.
        NoFaceError: too few frames, or no face.
    """
    fcfg = face_config or FaceConfig()
    acfg = audio_config or AudioConfig()
    vpath = Path(video)
    info = probe(vpath)
    if info.fps is None:
        raise MediaError(f"{vpath}: no video stream")
    fps, n = info.fps, fcfg.frames_per_mean
    apath = Path(audio) if audio is not None else vpath
    if audio is None and not info.has_audio:
        raise MediaError(
            f"{vpath}: the video has no audio track and no separate audio file was given"
        )
    declared = info.frames // n  # complete windows the container announces (0: unknown)
    limit = declared * n if declared else None

    def audio_side() -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32] | None]:
        y = read_audio(apath, acfg.sample_rate)
        return y, audio_mels(y, str(apath), acfg, fps, n, declared) if declared else None

    # A framed clip only ever needs crop-sized frames: let the decoder scale them.
    size = (fcfg.crop_size, fcfg.crop_size) if fcfg.detector == "none" else None
    prepare(acfg)  # first imports happen here, never in two threads at once
    with ThreadPoolExecutor(1, thread_name_prefix="clip-audio") as pool:
        pending: Future[tuple[npt.NDArray[np.float32], npt.NDArray[np.float32] | None]]
        pending = pool.submit(audio_side)
        try:
            fw = face_windows(iter_frames(vpath, size, limit), fcfg, str(vpath), detector)
        except BaseException:
            pending.cancel()
            raise
        y, mels = pending.result()
    n_all = fw.n_frames // n
    if mels is None or n_all > declared:
        mels = audio_mels(y, str(apath), acfg, fps, n, n_all)
    n_frames = info.frames if fw.n_frames == limit else fw.n_frames
    return _aligned(fw, mels, fps, n, n_frames, str(apath))


def decoded_inputs(
    frames: Iterable[npt.NDArray[np.uint8]],
    audio: npt.NDArray[np.float32],
    fps: float,
    face_config: FaceConfig | None = None,
    audio_config: AudioConfig | None = None,
    detector: Detector | None = None,
    source: str = "clip",
) -> ClipInputs:
    """Face means and aligned log-mels of a clip decoded already, as :func:`clip_inputs`
    gives them for a file.

    Args:
        frames: the RGB frames, at ``fps``.
        audio: the mono samples at ``audio_config.sample_rate`` (:func:`affect.media.read_audio`).
        fps: the frames' rate.
        face_config: face front-end settings.
        audio_config: audio front-end settings.
        detector: the detector to use (built from ``face_config`` otherwise).
        source: the clip's name in messages.

    Raises:
        MediaError: audio shorter than one window, or ending before the first face window.
        NoFaceError: too few frames, or no face.
    """
    fcfg = face_config or FaceConfig()
    acfg = audio_config or AudioConfig()
    n = fcfg.frames_per_mean
    prepare(acfg)
    fw = face_windows(frames, fcfg, source, detector)
    mels = audio_mels(audio, source, acfg, fps, n, fw.n_frames // n)
    return _aligned(fw, mels, fps, n, fw.n_frames, source)


def _aligned(
    fw: FaceWindows,
    mels: npt.NDArray[np.float32],
    fps: float,
    n: int,
    n_frames: int,
    source: str,
) -> ClipInputs:
    """The face windows paired with their log-mel windows (``mels[k]`` starts with window
    ``k``'s first frame), windows past the end of the audio dropped."""
    mels = mels[: fw.n_frames // n]
    keep = fw.window_index < len(mels)
    if not np.any(keep):
        raise MediaError(f"{source}: the audio ends before the first face window")
    idx = fw.window_index[keep]
    return ClipInputs(
        faces=fw.means[keep],
        mels=mels[idx],
        times=idx * n / fps,
        n_frames=n_frames,
        frames_without_face=fw.frames_without_face,
        windows_dropped=fw.windows_dropped + int(np.sum(~keep)),
    )
