"""The robot's intrinsic emotions (paper, section II-B): affective memory, mood and modulation.

Data flow for one interaction (the 0.5 s windows of a 5-6 s dialogue):

1. :class:`PerceptionMemory` (the Perception GWR, trained once on 300-d MCCNN features) gives the
   two best-matching units of each window: their prototypes and their emotion labels.
2. :func:`modulate` reads the user's memory as it was before this dialogue (by default its
   experience: how often the user showed each emotion). If one valence dominates it, that
   valence's winners are given ``copies`` times and (the ``history`` reading) the prototypes
   the memory recalls of it (:func:`recall`) join them. The :class:`Mood` trains on the
   result (50 epochs); it ages once per dialogue and keeps a node for :data:`MOOD_RETENTION`
   dialogues after it last won, so it evolves over the interaction. Its *mood affect vector*
   (the fraction of its nodes per emotion) is the robot's state.
3. The user's :class:`AffectiveMemory` trains on the winners (50 epochs, maximum age 30). Its
   *memory affect vector* is the fraction of its nodes per emotion.

The reading of the paper behind these steps is ``docs/affect.md``.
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
    DOMINANCES,
    MODULATIONS,
    AffectState,
    Dominance,
    IntrinsicConfig,
    IntrinsicEmotions,
    Modulation,
)

__all__ = [
    "DOMINANCES",
    "MODULATIONS",
    "MOOD_RETENTION",
    "AffectState",
    "AffectiveMemory",
    "Dominance",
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
