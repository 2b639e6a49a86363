"""Perception through NICO's left eye: the clip played in the scene, seen by the eye camera.

:meth:`EyeSensing.perceive` plays a participant's clip on the stand-in's screen
(:mod:`nicosim.eyes.stand_in`) and, frame by frame, steps the physics by one frame's time with
the neck steered toward the face seen in the frame before (:mod:`nicosim.eyes.neck`), renders
the left eye (:mod:`nicosim.eyes.camera`) and hands the image to the unchanged face front-end
(:func:`affect.perception.clip.decoded_inputs`): the same detector, crops, 12-frame means and
network as ``direct`` sensing, only the pixels' origin changes. The audio still comes from the
clip. Every clip starts with the head at rest, so its perception depends only on the clip and
the scene (and is cached as such, :mod:`nicosim.cache.perception`).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import numpy.typing as npt

from affect.media import MediaError, iter_frames, probe, read_audio
from affect.perception.clip import decoded_inputs
from affect.perception.encoder import Encoding, Perception
from affect.perception.face_crops import Box, FaceDetector
from nicosim.eyes.camera import EyeView
from nicosim.eyes.config import SensingConfig
from nicosim.eyes.neck import NeckConfig, NeckTracker
from nicosim.eyes.stand_in import SeatedScene
from nicosim.head import NeckPose, NicoHead

__all__ = ["CAMERA", "SIGHT_FORMAT", "SIGHT_VERSION", "EyeSensing", "Sight", "box_of"]

CAMERA = "left_eye"
"""The eye the perception sees through."""
SIGHT_FORMAT = "nicosim.sight"
"""A dialogue's frame-by-frame record of the eye (``pan``, ``tilt``, ``boxes``; npz)."""
SIGHT_VERSION = 1


@dataclass(frozen=True)
class Sight:
    """What the eye saw of one clip, besides the perception's encoding."""

    encoding: Encoding
    pan: npt.NDArray[np.float32]
    """The neck's pan at each frame (radians, positive to the robot's left)."""
    tilt: npt.NDArray[np.float32]
    """The neck's tilt at each frame (radians, positive down)."""
    boxes: npt.NDArray[np.int32]
    """The face box found in each frame (left, top, right, bottom; -1s: none), eye pixels."""
    framing: npt.NDArray[np.int32]
    """The face box in the clip's first frame that placed the clip on the screen (clip
    pixels; -1s: none found, the whole frame was shown)."""

    def arrays(self) -> dict[str, npt.NDArray[np.generic]]:
        """The eye's record as arrays (the sight files and the perception cache)."""
        return {"pan": self.pan, "tilt": self.tilt, "boxes": self.boxes, "framing": self.framing}

    @property
    def final(self) -> NeckPose:
        """The neck at the clip's last frame."""
        return NeckPose(float(self.pan[-1]), float(self.tilt[-1]))

    def window_neck_deg(self, frames_per_window: int) -> dict[str, list[float]]:
        """Mean pan and tilt (degrees, 2 decimals) of each complete window of frames."""
        n = len(self.pan) // frames_per_window * frames_per_window
        out = {}
        for name, angles in (("pan_deg", self.pan), ("tilt_deg", self.tilt)):
            means = np.degrees(angles[:n].reshape(-1, frames_per_window).mean(axis=1))
            out[name] = [round(float(v), 2) for v in means]
        return out

    @property
    def faces_found(self) -> int:
        """Frames in which the detector found a face."""
        return int(np.sum(self.boxes[:, 0] >= 0))


def _box_array(box: Box | None) -> npt.NDArray[np.int32]:
    if box is None:
        return np.full(4, -1, np.int32)
    return np.array([box.left, box.top, box.right, box.bottom], np.int32)


def box_of(values: npt.NDArray[np.int32]) -> Box | None:
    """The box of a row of :attr:`Sight.boxes` (None: -1s, no face)."""
    if values[0] < 0:
        return None
    return Box(*(int(v) for v in values))


class _Remembering:
    """The front-end's detector, remembering its last answer for the neck."""

    def __init__(self, detector: FaceDetector) -> None:
        self.detector = detector
        self.last: Box | None = None
        self.found: list[Box | None] = []

    def detect(self, frame: npt.NDArray[np.uint8], previous: Box | None = None) -> Box | None:
        self.last = self.detector.detect(frame, previous)
        self.found.append(self.last)
        return self.last


@dataclass
class EyeSensing:
    """A head of its own in the scene, the participant seated, the eye looking.

    Args:
        perception: the perception network (and its face front-end settings).
        config: where the participant sits and the eye camera's resolution.
        neck: how the neck follows the face.
    """

    perception: Perception
    config: SensingConfig
    neck: NeckConfig = field(default_factory=NeckConfig)

    def __post_init__(self) -> None:
        self.head = NicoHead()
        res = self.config.resolution
        self.scene = SeatedScene(self.head, self.config, res)
        self.seat = self.scene.seat
        self.view = EyeView(self.head, CAMERA, res, self.seat.changing)
        self.tracker = NeckTracker(self.head, CAMERA, res, self.neck)
        self._detector = FaceDetector(self.perception.face_config)  # dlib's is slow to build
        self.last_seen: list[Box | None] = []
        """The face found in each frame of the last clip perceived (or tried)."""

    def close(self) -> None:
        """Free the GL context."""
        self.head.close()

    def perceive(
        self, video: str | os.PathLike[str], audio: str | os.PathLike[str] | None = None
    ) -> Sight:
        """The clip seen through the eye (its audio track, or ``audio``).

        Raises:
            MediaError: unreadable clip or audio; NoFaceError: no face, or too short.
        """
        vpath = Path(video)
        info = probe(vpath)
        if info.fps is None:
            raise MediaError(f"{vpath}: no video stream")
        if audio is None and not info.has_audio:
            raise MediaError(
                f"{vpath}: the video has no audio track and no separate audio file was given"
            )
        acfg = self.perception.checkpoint.audio_config
        samples = read_audio(audio if audio is not None else vpath, acfg.sample_rate)
        detector = _Remembering(self._detector)
        self.last_seen = detector.found  # kept when the clip turns out to have no face
        pans: list[float] = []
        tilts: list[float] = []
        framing: list[Box | None] = []
        n = self.perception.face_config.frames_per_mean
        limit = info.frames // n * n or None  # the frames after the last window are never used
        frames = self._frames(vpath, info.fps, limit, detector, pans, tilts, framing)
        ci = decoded_inputs(
            frames, samples, info.fps, self.perception.face_config, acfg, detector, str(vpath)
        )
        boxes = np.array([_box_array(b) for b in detector.found], np.int32).reshape(-1, 4)
        return Sight(
            self.perception.encode_inputs(ci),
            np.array(pans, np.float32),
            np.array(tilts, np.float32),
            boxes,
            _box_array(framing[0] if framing else None),
        )

    def _frames(
        self,
        video: Path,
        fps: float,
        limit: int | None,
        detector: _Remembering,
        pans: list[float],
        tilts: list[float],
        framing: list[Box | None],
    ) -> Iterator[npt.NDArray[np.uint8]]:
        """The eye's images, one per clip frame; the neck steered between them."""
        mujoco.mj_resetData(self.head.model, self.head.data)  # the solver's warm start too
        self.tracker.reset()
        self.view.invalidate()
        for i, frame in enumerate(iter_frames(video, max_frames=limit)):
            if i == 0:
                framing.append(self._detector.detect(frame))
                self.scene.screen.frame_on(frame.shape, framing[0])
            self.scene.show(frame, i / fps)
            if i == 0:
                mujoco.mj_forward(self.head.model, self.head.data)
            else:
                self.tracker.steer(detector.last)
                self.tracker.advance(1.0 / fps)  # its first step places the stand-in too
            image = self.view.frame()
            pose = self.head.neck
            pans.append(pose.pan)
            tilts.append(pose.tilt)
            yield image
