"""The record of one dialogue, built from its stages.

Each stage of a dialogue (:mod:`nicosim.replay.session`) produces a small frozen record: the
:class:`Take` (who told what, and the clip), the :class:`Perceived` clip, the :class:`Felt`
memory and mood, NICO's :class:`Face`, its :class:`Ratings` and, in the evaluation story, the
pre-trained actor's :class:`Baseline`. A :class:`DialogueRecord` is their composition; a
dialogue whose clip could not be used is a :class:`SkippedDialogue`. Both give the row of
``log.jsonl`` with one :meth:`~DialogueRecord.to_json`, in the key order the logs have always
had (:class:`~nicosim.replay.log.DialogueRow`), so the logs of every version compare line by
line.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Literal

from nicosim.replay.log import Baseline as BaselineRow
from nicosim.replay.log import DialogueRow, Phase

__all__ = [
    "Baseline",
    "DialogueRecord",
    "Face",
    "Felt",
    "Perceived",
    "Ratings",
    "Seen",
    "SkippedDialogue",
    "Take",
]


@dataclass(frozen=True)
class Take:
    """The dialogue told and the participant's clip of it."""

    participant: str
    phase: Phase
    index: int
    step: int
    text: str
    portrayed: str
    expressed: str
    clip: str
    audio: str | None
    duration_s: float

    def to_json(self) -> dict[str, object]:
        return asdict(self)  # the fields, in the logs' key order


@dataclass(frozen=True)
class Perceived:
    """What the perception made of the clip."""

    windows: int
    perceived: tuple[str, ...]
    """The emotion of each window."""

    def to_json(self) -> dict[str, object]:
        return {"windows": self.windows, "perceived": list(self.perceived)}


@dataclass(frozen=True)
class Seen:
    """What NICO's eye saw of the clip (``--sensing eyes``)."""

    frames: int
    faces_found: int
    """Frames in which the detector found the face."""
    pan_deg: tuple[float, ...]
    """The neck's mean pan in each 12-frame window (degrees, positive to the robot's left)."""
    tilt_deg: tuple[float, ...]
    """The neck's mean tilt in each window (degrees, positive down)."""
    final: tuple[float, float]
    """Pan and tilt at the clip's last frame (degrees): the pose NICO's face is shown in."""
    sight: str
    """The frame-by-frame neck angles and face boxes, relative to the participant's folder."""

    def to_json(self) -> dict[str, object]:
        return {"eyes": asdict(self) | {"final": list(self.final)}}


@dataclass(frozen=True)
class Felt:
    """The participant's affective memory and NICO's mood toward them, after the dialogue."""

    memory: tuple[float, ...]
    mood: tuple[float, ...]
    valence: int

    def to_json(self) -> dict[str, object]:
        return {"memory": list(self.memory), "mood": list(self.mood), "valence": self.valence}


@dataclass(frozen=True)
class Face:
    """NICO's face: its 16 wavelet parameters and its image (relative to the participant's
    folder)."""

    code: tuple[float, ...]
    face: str


@dataclass(frozen=True)
class Ratings:
    """What the participant and the annotators made of NICO's face."""

    shown: str
    """The emotion the face shows (the oracle's reading)."""
    reward: float | None
    """The training reward (None in the evaluation story, or when the rating was skipped)."""
    participant_rating: bool | None
    participant_answer: str | None
    annotator_ratings: tuple[bool, ...]
    annotator_mean: float

    def to_json(self) -> dict[str, object]:
        return {
            "shown": self.shown,
            "reward": self.reward,
            "participant_rating": self.participant_rating,
            "participant_answer": self.participant_answer,
            "annotator_ratings": list(self.annotator_ratings),
            "annotator_mean": self.annotator_mean,
        }


@dataclass(frozen=True)
class Baseline:
    """The pre-trained actor's face for the same mood (evaluation story), and its ratings."""

    face: Face
    shown: str
    participant_rating: bool | None
    participant_answer: str | None
    annotator_mean: float

    def to_json(self) -> BaselineRow:
        return {
            "code": list(self.face.code),
            "face": self.face.face,
            "shown": self.shown,
            "participant_rating": self.participant_rating,
            "participant_answer": self.participant_answer,
            "annotator_mean": self.annotator_mean,
        }


@dataclass(frozen=True)
class DialogueRecord:
    """A dialogue through every stage: the row of ``log.jsonl``."""

    take: Take
    perceived: Perceived
    felt: Felt
    face: Face
    ratings: Ratings
    baseline: Baseline | None
    seconds: dict[str, float] = field(default_factory=dict)
    """Processing time per stage (perception, affect, actor, render, reward, learn)."""
    seen: Seen | None = None
    """What the eye saw (``--sensing eyes``; the key is absent from ``direct`` rows)."""

    @property
    def face_latency_s(self) -> float:
        """From the clip's last window to the new face (affect, actor, render)."""
        s = self.seconds
        return s["affect"] + s["actor"] + s["render"]

    def to_json(self) -> DialogueRow:
        head = self.take.to_json() | {"status": "ok", "error": None}
        face = {"code": list(self.face.code), "face": self.face.face}
        timing = {"seconds": dict(self.seconds), "face_latency_s": self.face_latency_s}
        base = {"baseline": None if self.baseline is None else self.baseline.to_json()}
        rated = self.ratings.to_json()
        # The key order of the first logs: the baseline's face came before the ratings.
        tail = base | rated if self.take.phase == "evaluation" else rated | base
        row = head | self.perceived.to_json() | self.felt.to_json() | face | timing | tail
        if self.seen is not None:
            row |= self.seen.to_json()
        return row  # type: ignore[return-value]  # the keys of DialogueRow, built above


@dataclass(frozen=True)
class SkippedDialogue:
    """A dialogue whose clip was missing or unusable: it keeps the last face and mood, and has
    no ratings."""

    take: Take
    reason: str
    felt: Felt
    """The last dialogue's (zero before the first)."""
    face: Face
    """The last face shown (the neutral face, without an image, before the first)."""
    shown: str
    """The emotion that face shows."""
    status: Literal["skipped"] = "skipped"

    def to_json(self) -> DialogueRow:
        row = self.take.to_json() | {"status": self.status, "error": self.reason}
        row |= Perceived(0, ()).to_json() | self.felt.to_json()
        row |= {"code": list(self.face.code), "shown": self.shown, "face": self.face.face}
        row |= dict.fromkeys(("reward", "participant_rating", "annotator_ratings"), None)
        row |= {"annotator_mean": None, "baseline": None, "seconds": {}, "face_latency_s": None}
        return row  # type: ignore[return-value]  # the keys of DialogueRow, built above
