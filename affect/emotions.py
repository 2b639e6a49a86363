"""The five emotions of the model, their fixed order and their valence.

Every affect vector, label array and classifier output in the project uses this order.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np
import numpy.typing as npt

__all__ = [
    "EMOTIONS",
    "NUM_EMOTIONS",
    "VALENCE",
    "Emotion",
    "emotion_index",
    "parse_emotion",
]


class Emotion(IntEnum):
    """An emotion; its integer value is its index in every affect vector."""

    ANGER = 0
    HAPPINESS = 1
    SADNESS = 2
    SURPRISE = 3
    NEUTRAL = 4

    @property
    def label(self) -> str:
        """Lower-case name, as used in files and on the command line."""
        return self.name.lower()


EMOTIONS: tuple[str, ...] = tuple(e.label for e in Emotion)
"""Emotion names in affect-vector order: anger, happiness, sadness, surprise, neutral."""

NUM_EMOTIONS = len(EMOTIONS)

VALENCE: npt.NDArray[np.int8] = np.array([-1, 1, -1, 0, 0], dtype=np.int8)
"""Valence per emotion: anger and sadness negative, happiness positive.

Surprise and neutral count as neither: surprise can be pleasant or not (its sign comes from
context the perception does not see), and neutral is the absence of a valenced display.
"""


def parse_emotion(name: str | int | Emotion) -> Emotion:
    """Return the :class:`Emotion` for a name (any case), an index or an Emotion.

    Raises:
        ValueError: for an unknown name or index; the message lists the valid names.
    """
    if isinstance(name, Emotion):
        return name
    if isinstance(name, int | np.integer):
        if 0 <= int(name) < NUM_EMOTIONS:
            return Emotion(int(name))
        raise ValueError(f"emotion index {name} out of range 0..{NUM_EMOTIONS - 1}")
    key = str(name).strip().lower()
    if key in EMOTIONS:
        return Emotion(EMOTIONS.index(key))
    raise ValueError(f"unknown emotion {name!r}; valid emotions: {', '.join(EMOTIONS)}")


def emotion_index(name: str | int | Emotion) -> int:
    """Index of an emotion in affect vectors (see :func:`parse_emotion`)."""
    return int(parse_emotion(name))
