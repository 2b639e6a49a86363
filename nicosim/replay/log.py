"""The replay's record of one dialogue, and the names of every file a replay writes.

A participant's ``log.jsonl`` holds one :class:`DialogueRow` per dialogue, as a JSON object per
line, in the order the dialogues were told; the evaluation story's rows carry a
:class:`Baseline` too (the pre-trained actor's face for the same mood). The session fills a row
in two steps: :mod:`nicosim.replay.session` writes what the chain did (perception, memory and
mood, the face), :mod:`nicosim.replay.rating` adds the ratings and the learning's timing. The
summary, the page, the figures, the panels and the video read rows through these types.

The format is unchanged since the first replay (``log.jsonl`` and the rows inside
``state/progress.json``), so folders written before still load for ``--resume``.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Final, Literal, Required, TypedDict

import numpy as np
import numpy.typing as npt

from affect.io import SaveFileError, atomic_write

__all__ = [
    "APPROPRIATENESS_PNG",
    "BLIND_DIR",
    "EYES_MP4",
    "FACES_DIR",
    "INDEX_HTML",
    "INDEX_MD",
    "LOG_JSONL",
    "MOOD_GRID_PNG",
    "MOOD_PNG",
    "PHASES",
    "PROGRESS_JSON",
    "RATINGS_JSON",
    "SETTINGS_JSON",
    "SIGHTS_DIR",
    "STATE_DIR",
    "SUMMARY_JSON",
    "VIDEO_MP4",
    "Baseline",
    "DialogueRow",
    "Phase",
    "code_of",
    "dumps",
    "face_path",
    "mood_of",
    "read_log",
    "write_log",
]

Phase = Literal["training", "evaluation"]
PHASES: Final[tuple[Phase, Phase]] = ("training", "evaluation")

# Across participants, in OUT/.
INDEX_MD: Final = "index.md"
INDEX_HTML: Final = "index.html"
"""The summary page a researcher opens first (``index.md`` is the same in Markdown)."""
SUMMARY_JSON: Final = "summary.json"
SETTINGS_JSON: Final = "settings.json"
"""The options the replay was started with, which ``--resume`` continues with."""
APPROPRIATENESS_PNG: Final = "appropriateness.png"
MOOD_GRID_PNG: Final = "moods.png"
# Per participant, in OUT/<pid>/.
LOG_JSONL: Final = "log.jsonl"
MOOD_PNG: Final = "mood.png"
VIDEO_MP4: Final = "story.mp4"
EYES_MP4: Final = "eyes.mp4"
"""What the left eye saw (``--sensing eyes``)."""
SIGHTS_DIR: Final = "sights"
"""The eye's frame-by-frame record of each dialogue (``--sensing eyes``)."""
FACES_DIR: Final = "faces"
BLIND_DIR: Final = "blind"
"""Copies of the evaluation faces a person rates, named without the actor."""
RATINGS_JSON: Final = "ratings.json"
"""The journal of a person's ratings (see :mod:`nicosim.replay.rating`)."""
STATE_DIR: Final = "state"
PROGRESS_JSON: Final = "progress.json"
"""In ``state/``: what is done, and the log rows so far (see :mod:`nicosim.replay.state`)."""


class Baseline(TypedDict, total=False):
    """The pre-trained actor's face for an evaluation dialogue's mood, and its ratings."""

    code: Required[list[float]]
    """The 16 wavelet parameters."""
    face: Required[str]
    """Its image, relative to the participant's folder."""
    shown: str
    """The emotion the face shows (the oracle's reading of the parameters)."""
    participant_rating: bool | None
    """The participant's rating (None: skipped)."""
    participant_answer: str | None
    """A person's answer as typed (y, n, s), else None."""
    annotator_mean: float
    """Fraction of annotators who rated it appropriate."""


class EyesRow(TypedDict):
    """What NICO's eye saw of a dialogue's clip (``--sensing eyes``)."""

    frames: int
    faces_found: int
    pan_deg: list[float]
    tilt_deg: list[float]
    final: list[float]
    sight: str


class DialogueRow(TypedDict, total=False):
    """One dialogue of one participant (a line of ``log.jsonl``).

    The keys up to ``error`` are always there; a skipped dialogue (``status`` "skipped",
    ``error`` the reason) keeps the last face and mood and has no ratings.
    """

    participant: Required[str]
    phase: Required[Phase]
    index: Required[int]
    """Position in its story (0-based)."""
    step: Required[int]
    """Position in the whole replay (0-based, both stories)."""
    text: Required[str]
    portrayed: Required[str]
    """The emotion the story asks for."""
    expressed: Required[str]
    """The emotion the participant's clip shows (their expressivity profile)."""
    clip: Required[str]
    audio: Required[str | None]
    """A separate audio file of the clip, else None (the clip's own track)."""
    duration_s: Required[float]
    status: Required[Literal["ok", "skipped"]]
    error: Required[str | None]
    windows: int
    """0.48 s perception windows of the clip."""
    perceived: list[str]
    """The perception's emotion per window."""
    memory: list[float]
    """The participant's affective memory (5 fractions, emotion order)."""
    mood: list[float]
    """NICO's mood toward the participant (5 fractions)."""
    valence: int
    """The memory's dominant valence (-1, 0, 1) that modulated the mood."""
    code: list[float]
    """NICO's face: the 16 wavelet parameters."""
    face: str
    """Its image, relative to the participant's folder."""
    seconds: dict[str, float]
    """Processing time per stage (perception, affect, actor, render, reward, learn)."""
    face_latency_s: float | None
    """From the clip's last window to the new face (affect, actor, render)."""
    baseline: Baseline | None
    """The evaluation story's pre-trained face (None in the training story and when skipped)."""
    shown: str
    """The emotion NICO's face shows."""
    reward: float | None
    """The training reward (the participant's rating; None in evaluation or when skipped)."""
    participant_rating: bool | None
    participant_answer: str | None
    annotator_ratings: list[bool] | None
    annotator_mean: float | None
    eyes: EyesRow
    """What NICO's eye saw (``--sensing eyes`` only)."""


def face_path(step: int, phase: Phase, index: int, pretrained: bool = False) -> Path:
    """A face image's path relative to the participant's folder."""
    suffix = "-pretrained" if pretrained else ""
    return Path(FACES_DIR) / f"{step + 1:02d}-{phase}-{index + 1:02d}{suffix}.png"


def code_of(row: DialogueRow | Baseline) -> npt.NDArray[np.float32]:
    """The row's 16 wavelet parameters as the float32 array the head and the actor take."""
    return np.asarray(row["code"], np.float32)


def mood_of(row: DialogueRow) -> npt.NDArray[np.float64]:
    """The row's mood as an array (emotion order)."""
    return np.asarray(row["mood"], np.float64)


def dumps(rows: Iterable[DialogueRow]) -> str:
    """The rows as JSON lines (the text of ``log.jsonl``)."""
    return "".join(json.dumps(r) + "\n" for r in rows)


def write_log(path: Path, rows: Sequence[DialogueRow]) -> None:
    """Replace ``path`` with the rows, atomically."""
    with atomic_write(path, "w") as fh:
        fh.write(dumps(rows))


def read_log(path: Path) -> list[DialogueRow]:
    """The rows of a ``log.jsonl``.

    Raises:
        SaveFileError: missing file, a line that is not a JSON object with a participant,
            phase and step (the message names the file and the line).
    """
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise SaveFileError(f"{path}: cannot read the replay log ({exc.strerror})") from None
    rows: list[DialogueRow] = []
    for n, line in enumerate(lines, 1):
        try:
            row = json.loads(line)
        except json.JSONDecodeError as exc:
            raise SaveFileError(f"{path}, line {n}: not JSON ({exc.msg})") from None
        if not isinstance(row, dict) or not {"participant", "phase", "step"} <= row.keys():
            raise SaveFileError(f"{path}, line {n}: not a dialogue row of a replay log")
        rows.append(row)  # type: ignore[arg-type]  # checked above for the keys that matter
    return rows
