"""A trained perception network applied to clips: one 300-d feature and one emotion estimate
per 0.5 s window, the input of the Perception GWR."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import torch

from affect.emotions import EMOTIONS
from affect.perception.checkpoint import Checkpoint, load_checkpoint
from affect.perception.clip import ClipInputs, clip_inputs
from affect.perception.face_crops import FaceDetector

__all__ = ["Encoding", "Perception", "encode"]


@dataclass(frozen=True)
class Encoding:
    """What the network says about one clip."""

    features: npt.NDArray[np.float32]
    """(windows, 300) fused features."""
    probabilities: npt.NDArray[np.float32]
    """(windows, 5) emotion probabilities, in :data:`affect.emotions.EMOTIONS` order."""
    times: npt.NDArray[np.float64]
    """Start time of each window (s)."""
    inputs: ClipInputs
    """The front-end's output (face means, log-mels, skip counts)."""

    @property
    def emotions(self) -> list[str]:
        """The most probable emotion of each window."""
        return [EMOTIONS[i] for i in self.probabilities.argmax(axis=1)]


class Perception:
    """Front-end plus MCCNN, ready to encode clips."""

    def __init__(self, checkpoint: Checkpoint, detector: str | None = None) -> None:
        """Wrap a loaded checkpoint; ``detector`` overrides its face detector (e.g. ``none``
        for clips already framed on the face)."""
        self.checkpoint = checkpoint
        fc = checkpoint.face_config
        if detector is not None:
            fc = dataclasses.replace(fc, detector=detector)  # type: ignore[arg-type]
        self.face_config = fc
        self._detector = FaceDetector(fc)

    @classmethod
    def load(cls, path: str | os.PathLike[str], detector: str | None = None) -> Perception:
        """Load from a checkpoint file (see :func:`load_checkpoint` for the errors)."""
        return cls(load_checkpoint(path), detector)

    def encode(
        self, video: str | os.PathLike[str], audio: str | os.PathLike[str] | None = None
    ) -> Encoding:
        """Features and emotion probabilities of a clip (its audio track, or ``audio``).

        Raises:
            MediaError: unreadable clip or audio; NoFaceError: no face, or too short.
        """
        ci = clip_inputs(
            Path(video), audio, self.face_config, self.checkpoint.audio_config, self._detector
        )
        return self.encode_inputs(ci)

    def encode_inputs(self, ci: ClipInputs) -> Encoding:
        """Run the network on front-end output."""
        feats, probs = self.checkpoint.model.encode(
            torch.from_numpy(ci.faces), torch.from_numpy(ci.mels)
        )
        return Encoding(
            feats.numpy().astype(np.float32), probs.numpy().astype(np.float32), ci.times, ci
        )


def encode(
    clip: str | os.PathLike[str],
    checkpoint: str | os.PathLike[str],
    audio: str | os.PathLike[str] | None = None,
) -> Encoding:
    """One-call encoding of a clip with a checkpoint file."""
    return Perception.load(checkpoint).encode(clip, audio)
