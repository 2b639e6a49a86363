"""Which robot expressions are empathic responses to a user's emotion: the scripted oracle.

In the paper's user study (section III-B) the participants rewarded NICO when its face was an
appropriate response to the affective context of their dialogue, and gave no reward otherwise.
The oracle scripts that judgement in two steps:

1. **Reading the face.** The emotion a face shows is read from its 16 parameters with the
   symmetry reward's per-emotion configurations (:mod:`affect.expression.rewards`): the score of
   the code against each pure emotion's face. ``shown`` is the best-scoring emotion; a softmax
   of the scores (``temperature``) gives graded shares, so a half-smiling face is partly happy.
2. **Judging it.** :data:`DEFAULT_TABLE` says how appropriate each robot expression is as a
   response to each portrayed emotion, in [0, 1]. It encodes empathy, not mimicry: a sad or
   happy user is met with a sad or happy face, but an angry user with concern (sadness) or
   calm (neutral); answering anger with anger escalates. A face is *appropriate* when its
   shown emotion's entry is at least ``threshold``; the graded *score*, the learner's reward,
   is the share-weighted mean of the row, which rises smoothly as a face moves toward an
   appropriate one (a yes/no reward would give the critic nothing to follow from 21 ratings).

================ ======= ========= ======= ======== =======
portrayed \\ face anger   happiness sadness surprise neutral
================ ======= ========= ======= ======== =======
anger            0       0         1       0.25     0.6
happiness        0       1         0       0.5      0.25
sadness          0       0         1       0        0.5
surprise         0       0.5       0       1        0.25
neutral          0       0.5       0       0.25     1
================ ======= ========= ======= ======== =======

The table is configurable (:meth:`AppropriatenessOracle.from_json`): a JSON object of rows
``{"anger": {"sadness": 1.0, ...}, ...}``; missing entries are 0.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from affect.emotions import EMOTIONS, NUM_EMOTIONS, emotion_index
from affect.expression.layout import validate_code
from affect.expression.rewards import SymmetryReward

__all__ = ["DEFAULT_TABLE", "AppropriatenessOracle", "FaceReading", "read_face"]

DEFAULT_TABLE: Final[dict[str, dict[str, float]]] = {
    "anger": {"sadness": 1.0, "neutral": 0.6, "surprise": 0.25},
    "happiness": {"happiness": 1.0, "surprise": 0.5, "neutral": 0.25},
    "sadness": {"sadness": 1.0, "neutral": 0.5},
    "surprise": {"surprise": 1.0, "happiness": 0.5, "neutral": 0.25},
    "neutral": {"neutral": 1.0, "happiness": 0.5, "surprise": 0.25},
}
"""Appropriateness of each robot expression (inner key) for each portrayed emotion (outer)."""

_PURE: Final = np.eye(NUM_EMOTIONS, dtype=np.float32)
_SYMMETRY: Final = SymmetryReward()


@dataclass(frozen=True)
class FaceReading:
    """What a face shows."""

    scores: npt.NDArray[np.float32]
    """Likeness of the face to each pure emotion's face, in [0, 1], EMOTIONS order."""
    shares: npt.NDArray[np.float64]
    """Softmax of the scores: the graded emotion content of the face (sums to 1)."""

    @property
    def shown(self) -> str:
        """The emotion the face reads as."""
        return EMOTIONS[int(np.argmax(self.scores))]


def read_face(code: npt.ArrayLike, temperature: float = 0.1) -> FaceReading:
    """Read which emotion a 16-parameter code shows (see the module docstring)."""
    c = validate_code(code)
    scores = _SYMMETRY.batch(_PURE, np.broadcast_to(c, (NUM_EMOTIONS, c.size)))
    z = (scores - scores.max()) / temperature
    shares = np.exp(z.astype(np.float64))
    return FaceReading(scores.astype(np.float32), shares / shares.sum())


def _table_array(table: dict[str, dict[str, float]], where: str) -> npt.NDArray[np.float64]:
    out = np.zeros((NUM_EMOTIONS, NUM_EMOTIONS))
    if not isinstance(table, dict):
        raise ValueError(f"{where}: expected an object of rows keyed by emotion")
    for row, entries in table.items():
        try:
            r = emotion_index(row)
        except ValueError:
            raise ValueError(f"{where}: unknown portrayed emotion {row!r}") from None
        if not isinstance(entries, dict):
            raise ValueError(f"{where}: row {row!r} must map robot expressions to numbers")
        for col, value in entries.items():
            try:
                c = emotion_index(col)
            except ValueError:
                raise ValueError(f"{where}: row {row!r}: unknown expression {col!r}") from None
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"{where}: [{row}][{col}] = {value!r}: expected a number")
            if not 0.0 <= float(value) <= 1.0:
                raise ValueError(f"{where}: [{row}][{col}] = {value!r}: expected 0..1")
            out[r, c] = float(value)
    return out


@dataclass(frozen=True)
class AppropriatenessOracle:
    """The scripted judge of a robot face as a response to a portrayed emotion."""

    table: dict[str, dict[str, float]] = field(
        default_factory=lambda: {k: dict(v) for k, v in DEFAULT_TABLE.items()}
    )
    """Appropriateness of each expression (inner) for each portrayed emotion (outer)."""
    threshold: float = 0.5
    """Entry at or above which a face counts as appropriate."""
    temperature: float = 0.1
    """Softmax temperature of the face reading's shares."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "_matrix", _table_array(self.table, "appropriateness table"))
        if not 0.0 < self.threshold <= 1.0:
            raise ValueError(f"threshold = {self.threshold!r}: expected (0, 1]")
        if not self.temperature > 0.0:
            raise ValueError(f"temperature = {self.temperature!r}: expected > 0")
        if not (self.matrix.max(axis=1) >= self.threshold).all():
            bad = EMOTIONS[int(np.argmin(self.matrix.max(axis=1)))]
            raise ValueError(f"appropriateness table: no appropriate expression for {bad!r}")

    @property
    def matrix(self) -> npt.NDArray[np.float64]:
        """The table as a 5x5 array (rows: portrayed emotion, columns: robot expression)."""
        return self._matrix  # type: ignore[attr-defined]

    def appropriate(self, portrayed: str | int, shown: str | int) -> bool:
        """Whether showing ``shown`` answers ``portrayed`` appropriately."""
        return bool(self.matrix[emotion_index(portrayed), emotion_index(shown)] >= self.threshold)

    def judge(self, portrayed: str | int, code: npt.ArrayLike) -> tuple[bool, float, str]:
        """(appropriate?, graded score in [0, 1], shown emotion) of a face for ``portrayed``."""
        reading = read_face(code, self.temperature)
        row = self.matrix[emotion_index(portrayed)]
        return (
            self.appropriate(portrayed, reading.shown),
            float(row @ reading.shares),
            reading.shown,
        )

    def to_json(self) -> dict[str, Any]:
        """Plain JSON of the configuration."""
        return {"table": self.table, "threshold": self.threshold, "temperature": self.temperature}

    @classmethod
    def from_json(cls, path: str | os.PathLike[str]) -> AppropriatenessOracle:
        """Read a table (an object of rows) or a full configuration from a JSON file.

        Raises:
            ValueError: unreadable file or bad entries, naming the file and the entry.
        """
        p = Path(path)
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"{p}: cannot read the appropriateness table ({exc})") from None
        if isinstance(data, dict) and "table" in data:
            extra = sorted(set(data) - {"table", "threshold", "temperature"})
            if extra:
                raise ValueError(f"{p}: unknown field(s) {', '.join(extra)}")
            try:
                return cls(
                    data["table"],
                    float(data.get("threshold", 0.5)),
                    float(data.get("temperature", 0.1)),
                )
            except (TypeError, ValueError) as exc:
                raise ValueError(f"{p}: {exc}") from None
        try:
            return cls(data)
        except ValueError as exc:
            raise ValueError(f"{p}: {exc}") from None
