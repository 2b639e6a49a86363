"""One live recording: the rules an upload must meet, its decoding and its perception.

A recording must decode, last at least :data:`MIN_SECONDS`, have sound, and show a face to the
perception; anything else is a :class:`RecordingRefused` whose message is shown to the person.

A camera delivers frames at whatever times it manages (Chromium's recordings give no frame
rate, only millisecond timestamps, and a busy machine's fake camera gave 6 frames a second),
while the perception's windows are 12 frames at 25 fps with the audio aligned to them. So the
video is resampled by the frames' own timestamps to :data:`FPS` (the latest frame at each
tick: :func:`affect.media.read_frames_at`), and the clip's inputs are built from the frames
and the sound by :func:`affect.perception.clip.decoded_inputs`, as for a clip file.

:class:`KnownFaces` remembers the face detector's answers for the previews of a recording
(the recording so far, which the page sends while the person speaks), so most of the
perception is done when the upload ends, with exactly the result it would have without them.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np
import numpy.typing as npt

from affect.media import MediaError, probe, read_audio, read_frames_at
from affect.perception.clip import decoded_inputs
from affect.perception.encoder import Encoding, Perception
from affect.perception.face_crops import Box, Detector, FaceDetector, NoFaceError

__all__ = [
    "FPS",
    "MAX_BYTES",
    "MIN_SECONDS",
    "Decoded",
    "KnownFaces",
    "RecordingRefused",
    "decode_recording",
    "perceive_recording",
]

FPS: Final = 25
"""The perception's frame rate (12 frames = one 0.48 s window)."""
MIN_SECONDS: Final = 1.0
"""The shortest recording perceived: two face windows."""
MAX_BYTES: Final = 64 * 1024 * 1024
"""The largest upload (a minute of webcam WebM is about 5 MB)."""


class RecordingRefused(MediaError):
    """An upload that is not kept; the message is shown to the person on the page (a
    :class:`~affect.media.MediaError`, so a session meeting one skips the dialogue)."""


@dataclass(frozen=True)
class Decoded:
    """A recording decoded: frames at :data:`FPS` and mono audio at the perception's rate."""

    frames: list[npt.NDArray[np.uint8]]
    audio: npt.NDArray[np.float32]
    seconds: float
    """The recording's duration (its last frame held until its sound ends)."""
    source_frames: int
    """Frames the camera delivered."""
    shown: dict[int, float]
    """``id`` of each frame array -> its time in the stream (which frame it is)."""


def decode_recording(
    path: Path,
    sample_rate: int = 16000,
    label: str = "",
    partial: bool = False,
    stop: threading.Event | None = None,
) -> Decoded:
    """Decode a recording (any container PyAV reads; the browser's WebM) at :data:`FPS`;
    ``label`` names it in messages (default: the file's name).

    With ``partial`` the file is the beginning of a recording still being made (the page's
    preview): its frames up to the last complete one, no sound, no length check; decoding
    ends early once ``stop`` is set.

    Raises:
        RecordingRefused: not decodable, no picture or no sound, or shorter than
            :data:`MIN_SECONDS`.
    """
    label = label or path.name

    def why(exc: MediaError) -> str:
        return str(exc).removeprefix(f"{path}: ")  # a scratch file's name means nothing

    try:
        if probe(path).fps is None:
            raise RecordingRefused(f"{label}: the recording has no picture (no camera?)")
        until = stop.is_set if stop is not None else None
        video = read_frames_at(path, FPS, partial=partial, stop=until)
    except RecordingRefused:
        raise
    except MediaError as exc:
        if partial:
            raise RecordingRefused(f"{label}: the recording holds no picture") from None
        raise RecordingRefused(f"{label}: not a recording NICO can read ({why(exc)})") from None
    audio = np.zeros(0, np.float32)
    if not partial:
        try:
            audio = read_audio(path, sample_rate)
        except MediaError as exc:
            raise RecordingRefused(
                f"{label}: the recording has no usable sound, no microphone? ({why(exc)})"
            ) from None
    # A camera that stalls (a busy machine) still showed its last frame until the end.
    seconds = max(video.seconds, len(audio) / sample_rate)
    if seconds < MIN_SECONDS and not partial:
        raise RecordingRefused(
            f"{label}: the recording is {seconds:.1f} s long; tell the whole dialogue "
            f"(at least {MIN_SECONDS:g} s)"
        )
    video = video.held_until(seconds)
    shown = {
        id(rgb): float(video.times[i]) for rgb, i in zip(video.frames, video.source, strict=True)
    }
    return Decoded(video.frames, audio, seconds, len(video.times), shown)


class KnownFaces:
    """The perception's face detector, remembering each answer by (frame, previous box).

    A detection is a pure function of the frame and of the box it tracks from; within one
    take a frame is known by its time in the stream (:attr:`Decoded.shown`), and a take by
    its bytes: a preview (the recording so far, which the page sends while the person speaks)
    is the beginning of the recording that follows, byte for byte, or another take. So the
    previews let the detector do most of its work before the upload ends, and the upload's
    perception gives exactly what it would have computed from scratch.
    """

    def __init__(self, detector: FaceDetector) -> None:
        self.detector = detector
        self.known: dict[tuple[float, Box | None], Box | None] = {}
        self.shown: dict[int, float] = {}
        """The frames of the recording being perceived (see :attr:`Decoded.shown`)."""
        self.prefix = b""
        """The bytes the remembered detections were made from."""

    def same_take(self, body: bytes) -> bool:
        """Whether ``body`` continues the bytes the detections were made from."""
        return body.startswith(self.prefix)

    def detect(self, frame: npt.NDArray[np.uint8], previous: Box | None = None) -> Box | None:
        """As :meth:`FaceDetector.detect`."""
        at = self.shown.get(id(frame))
        if at is None:
            return self.detector.detect(frame, previous)
        key = (at, previous)
        if key not in self.known:
            self.known[key] = self.detector.detect(frame, previous)
        return self.known[key]


def perceive_recording(
    perception: Perception,
    path: Path,
    detector: FaceDetector | KnownFaces | None = None,
    label: str = "",
    seconds: dict[str, float] | None = None,
) -> Encoding:
    """The perception's encoding of a recording, windows aligned as for a clip file
    (``label``: its name in messages; ``seconds``, if given, receives the time of each stage:
    ``decode``, ``faces`` (the faces' detection and crops, and the sound's windows),
    ``network``).

    Raises:
        RecordingRefused: see :func:`decode_recording`; also no face in it.
    """
    fcfg, acfg = perception.face_config, perception.checkpoint.audio_config
    label = label or path.name
    clock = {"start": time.perf_counter()}
    d = decode_recording(path, acfg.sample_rate, label)
    clock["decode"] = time.perf_counter()
    det: Detector = detector or FaceDetector(fcfg)
    if isinstance(det, KnownFaces):
        det.shown = d.shown
    try:
        inputs = decoded_inputs(d.frames, d.audio, FPS, fcfg, acfg, det, label)
    except (NoFaceError, MediaError) as exc:
        raise RecordingRefused(
            f"NICO could not see your face in the recording ({exc}): sit facing the camera, "
            "in good light, and record again"
        ) from None
    clock["faces"] = time.perf_counter()
    encoding = perception.encode_inputs(inputs)
    clock["network"] = time.perf_counter()
    if seconds is not None:
        stages = list(clock.items())
        seconds |= {k: t - stages[i][1] for i, (k, t) in enumerate(stages[1:])}
    return encoding
