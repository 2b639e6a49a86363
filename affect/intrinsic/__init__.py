"""The robot's intrinsic emotions (paper, section II-B): affective memory, mood and modulation.

Data flow for one interaction (the 0.5 s windows of a 5-6 s dialogue):

1. :class:`PerceptionMemory` (the Perception GWR, trained once on 300-d MCCNN features) gives the
   two best-matching units of each window: their prototypes and their emotion labels.
2. The user's :class:`AffectiveMemory` trains on those prototypes (50 epochs, maximum age 30).
   Its *memory affect vector* is the fraction of its nodes per emotion.
3. :func:`modulate` reads the memory affect vector: if the memory is dominated by one valence,
   every winner of that valence is given ``copies`` times. The :class:`Mood` trains on the result
   (50 epochs, maximum age 20); its *mood affect vector* is the robot's intrinsic state.

The parts live in their own modules and are re-exported here: the perception in
:mod:`affect.intrinsic.perception`, the memory, the mood and the modulation in
:mod:`affect.intrinsic.mood`, the per-user state with its save/load in :mod:`affect.intrinsic.user`.
"""

from __future__ import annotations

from affect.intrinsic.mood import (
    MOOD_RETENTION,
    AffectiveMemory,
    Mood,
    default_memory_config,
    default_mood_config,
    dominant_valence,
    modulate,
    recall,
)
from affect.intrinsic.perception import PerceptionConfig, PerceptionMemory, Winners, emotion_labels
from affect.intrinsic.user import (
    MODULATIONS,
    AffectState,
    IntrinsicConfig,
    IntrinsicEmotions,
    Modulation,
)

__all__ = [
    "MODULATIONS",
    "MOOD_RETENTION",
    "AffectState",
    "AffectiveMemory",
    "IntrinsicConfig",
    "IntrinsicEmotions",
    "Modulation",
    "Mood",
    "PerceptionConfig",
    "PerceptionMemory",
    "Winners",
    "default_memory_config",
    "default_mood_config",
    "dominant_valence",
    "emotion_labels",
    "modulate",
    "recall",
]
