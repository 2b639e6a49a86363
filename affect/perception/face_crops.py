"""Face front-end: find the face in each frame, crop it to 64x64 RGB, average 12 frames.

The paper feeds the vision channel the mean of every 12 face images (0.48 s of NICO's 25 fps
camera), the faces found by dlib's pre-trained frontal (HOG) detector. Here:

* ``dlib`` (default): HOG detection. The full frame is searched on a copy downscaled so that
  the smallest face asked for (``min_face`` pixels) still fills dlib's 80-pixel window; once a
  face is found, the next frame is searched first in a small region around it, rescaled to
  about that size (dlib still runs on every frame, on far fewer pixels). Boxes are mapped back
  to the original frame.
* ``haar``: OpenCV's bundled frontal-face cascade, same downscaling, no tracking.
* ``none``: the clip is already framed on the face; the whole frame is the crop.

Frames are grouped by index (frames ``12k .. 12k+11`` form window ``k``) so that windows stay
aligned with the audio; a window with fewer than ``min_faces_per_window`` faces is dropped
and counted, frames without a face are skipped and counted.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Literal, Protocol

import cv2
import numpy as np
import numpy.typing as npt

from affect.errors import InvalidInput

__all__ = [
    "Box",
    "Detector",
    "FaceConfig",
    "FaceDetector",
    "FaceWindows",
    "NoFaceError",
    "crop_face",
    "face_windows",
]

DetectorName = Literal["dlib", "haar", "none"]
_DLIB_WINDOW = 80  # dlib's HOG detector scans an 80x80 window: smaller faces are never found


class NoFaceError(InvalidInput):
    """A clip or image has no usable face (or too few frames for one window)."""


@dataclass(frozen=True)
class FaceConfig:
    """Settings of the face front-end."""

    detector: DetectorName = "dlib"
    """Face detector: ``dlib`` (HOG), ``haar`` (OpenCV cascade) or ``none`` (framed clips)."""
    min_face: int = 100
    """Smallest face side, in pixels of the original frame, that detection must find."""
    track: bool = True
    """Search near the previous frame's face first (dlib only); full frame when that fails."""
    crop_size: int = 64
    """Side of the square RGB face crop fed to the network."""
    frames_per_mean: int = 12
    """Frames averaged into one vision input (12 at 25 fps = 0.48 s)."""
    min_faces_per_window: int = 6
    """A window with fewer detected faces than this is dropped (and counted)."""
    smoothing: float = 0.6
    """Weight of the previous frame's box when smoothing boxes over time (0: none). The
    detector's box jitters by several pixels from frame to frame; unsmoothed, the 12-frame
    mean of the crops is a blur of misaligned faces."""

    def __post_init__(self) -> None:
        if self.detector not in ("dlib", "haar", "none"):
            raise ValueError(f"unknown face detector {self.detector!r}; use dlib, haar or none")
        if not 1 <= self.min_faces_per_window <= self.frames_per_mean:
            raise ValueError("min_faces_per_window must be in 1..frames_per_mean")
        if not 0.0 <= self.smoothing < 1.0:
            raise ValueError(f"smoothing must be in [0, 1), got {self.smoothing}")


@dataclass(frozen=True)
class Box:
    """A face box in frame pixels: left/top inclusive, right/bottom exclusive."""

    left: int
    top: int
    right: int
    bottom: int

    @property
    def size(self) -> int:
        """The larger side."""
        return max(self.right - self.left, self.bottom - self.top)

    def scaled(self, s: float, dx: float = 0.0, dy: float = 0.0) -> Box:
        """The box multiplied by ``s`` then shifted by (dx, dy)."""
        return Box(
            round(self.left * s + dx),
            round(self.top * s + dy),
            round(self.right * s + dx),
            round(self.bottom * s + dy),
        )


class Detector(Protocol):
    """What :func:`face_windows` asks of a detector (a :class:`FaceDetector`, or one that
    remembers its answers)."""

    def detect(self, frame: npt.NDArray[np.uint8], previous: Box | None = None) -> Box | None:
        """The face in an RGB frame, tracked from ``previous``; None: no face."""
        ...


class FaceDetector:
    """One detector (dlib, haar or none) with downscaling and region tracking."""

    def __init__(self, config: FaceConfig | None = None) -> None:
        self.config = config or FaceConfig()
        self._impl: Any = None
        if self.config.detector == "dlib":
            import dlib  # the dlib-bin wheel; imported lazily: it is only needed here

            self._impl = dlib.get_frontal_face_detector()
        elif self.config.detector == "haar":
            path = cv2.data.haarcascades + "haarcascade_frontalface_default.xml"  # type: ignore[attr-defined]
            self._impl = cv2.CascadeClassifier(path)
            if self._impl.empty():
                raise RuntimeError(f"OpenCV's Haar cascade is missing ({path}); need opencv<5")

    def _scale(self) -> float:
        return min(1.0, _DLIB_WINDOW / self.config.min_face)

    def _raw(self, img: npt.NDArray[np.uint8]) -> list[Box]:
        if self.config.detector == "dlib":
            return [Box(r.left(), r.top(), r.right(), r.bottom()) for r in self._impl(img, 0)]
        gray = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
        found = self._impl.detectMultiScale(gray, scaleFactor=1.1, minNeighbors=5, minSize=(40, 40))
        return [Box(int(x), int(y), int(x + w), int(y + h)) for x, y, w, h in found]

    def detect_all(self, frame: npt.NDArray[np.uint8]) -> list[Box]:
        """Every face in an RGB frame (whole-frame search), in original-frame pixels."""
        if self.config.detector == "none":
            h, w = frame.shape[:2]
            return [Box(0, 0, w, h)]
        s = self._scale()
        img = frame
        if s < 1.0:
            img = np.asarray(cv2.resize(frame, None, fx=s, fy=s, interpolation=cv2.INTER_AREA))
        return [b.scaled(1.0 / s) for b in self._raw(np.ascontiguousarray(img))]

    def detect(self, frame: npt.NDArray[np.uint8], previous: Box | None = None) -> Box | None:
        """The largest face in an RGB frame, searched near ``previous`` first when tracking."""
        if previous is not None and self.config.track and self.config.detector == "dlib":
            box = self._detect_near(frame, previous)
            if box is not None:
                return box
        boxes = self.detect_all(frame)
        return max(boxes, key=lambda b: b.size) if boxes else None

    def _detect_near(self, frame: npt.NDArray[np.uint8], prev: Box) -> Box | None:
        h, w = frame.shape[:2]
        pad = 0.3 * prev.size  # the head moves a few pixels between frames
        x0, y0 = max(0, int(prev.left - pad)), max(0, int(prev.top - pad))
        x1, y1 = min(w, int(prev.right + pad)), min(h, int(prev.bottom + pad))
        if x1 - x0 < 16 or y1 - y0 < 16:
            return None
        # Rescale the region so the face is a little above dlib's 80-pixel window.
        s = min(1.0, 1.15 * _DLIB_WINDOW / max(prev.size, 1))
        roi = frame[y0:y1, x0:x1]
        if s < 1.0:
            roi = np.asarray(cv2.resize(roi, None, fx=s, fy=s, interpolation=cv2.INTER_AREA))
        boxes = self._raw(np.ascontiguousarray(roi))
        if not boxes:
            return None
        return max(boxes, key=lambda b: b.size).scaled(1.0 / s, x0, y0)


def _blend(box: Box, prev: Box, w: float) -> Box:
    """Exponential smoothing of a box towards the previous one."""
    return Box(
        *(
            round((1 - w) * a + w * b)
            for a, b in zip(
                (box.left, box.top, box.right, box.bottom),
                (prev.left, prev.top, prev.right, prev.bottom),
                strict=True,
            )
        )
    )


def crop_face(frame: npt.NDArray[np.uint8], box: Box, size: int = 64) -> npt.NDArray[np.uint8]:
    """The square around ``box`` (clamped to the frame), resized to ``size`` x ``size`` RGB."""
    h, w = frame.shape[:2]
    side = box.size
    cx, cy = (box.left + box.right) / 2, (box.top + box.bottom) / 2
    x0 = int(np.clip(round(cx - side / 2), 0, max(0, w - 1)))
    y0 = int(np.clip(round(cy - side / 2), 0, max(0, h - 1)))
    x1, y1 = min(w, x0 + side), min(h, y0 + side)
    patch = frame[y0:y1, x0:x1]
    if patch.size == 0:
        raise NoFaceError(f"face box {box} lies outside the {w}x{h} frame")
    return np.asarray(cv2.resize(patch, (size, size), interpolation=cv2.INTER_AREA), np.uint8)


@dataclass(frozen=True)
class FaceWindows:
    """The vision inputs of one clip."""

    means: npt.NDArray[np.float32]
    """Mean face crops, (windows, 3, crop, crop) RGB in [0, 1]."""
    window_index: npt.NDArray[np.int64]
    """Index k of each kept window (frames 12k .. 12k+11)."""
    n_frames: int
    """Frames read."""
    frames_without_face: int
    """Frames in which no face was found (skipped)."""
    windows_dropped: int
    """Complete windows dropped for having too few faces."""


def face_windows(
    frames: Iterable[npt.NDArray[np.uint8]],
    config: FaceConfig | None = None,
    source: str = "clip",
    detector: Detector | None = None,
) -> FaceWindows:
    """Detect, crop and average the faces of a frame sequence (a trailing partial window is
    ignored, as the camera stream would not have finished it).

    Raises:
        NoFaceError: fewer frames than one window, or no window with enough faces; the message
            names ``source`` and the counts.
    """
    cfg = config or FaceConfig()
    det: Detector = detector or FaceDetector(cfg)
    n = cfg.frames_per_mean
    means: list[np.ndarray] = []
    kept: list[int] = []
    acc = np.zeros((cfg.crop_size, cfg.crop_size, 3), np.float32)
    count = missing = dropped = 0
    prev: Box | None = None
    index = -1
    for index, frame in enumerate(frames):
        if frame.ndim != 3 or frame.shape[2] != 3:
            raise NoFaceError(f"{source}: frame {index} is not an RGB image ({frame.shape})")
        box = det.detect(frame, prev)
        if box is None:
            missing += 1
        else:
            if prev is not None and cfg.smoothing > 0:
                box = _blend(box, prev, cfg.smoothing)
            acc += crop_face(frame, box, cfg.crop_size)
            count += 1
        prev = box
        if (index + 1) % n == 0:
            if count >= cfg.min_faces_per_window:
                means.append((acc / (255.0 * count)).transpose(2, 0, 1))
                kept.append(index // n)
            else:
                dropped += 1
            acc[:] = 0.0
            count = 0
    n_frames = index + 1
    if n_frames < n:
        raise NoFaceError(f"{source}: {n_frames} frame(s); one face window needs {n} frames")
    if not means:
        raise NoFaceError(
            f"{source}: no face found by the {cfg.detector} detector "
            f"({missing} of {n_frames} frames without a face)"
        )
    return FaceWindows(
        np.stack(means).astype(np.float32), np.asarray(kept, np.int64), n_frames, missing, dropped
    )
