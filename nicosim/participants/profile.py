"""Participants of the simulated user study: who they are and how faithfully they act.

A :class:`SyntheticUser` tells a :class:`~nicosim.participants.story.Story` dialogue by dialogue.
The story says which emotion to portray; the participant's :class:`ExpressivityProfile` decides
which emotion their clip actually shows: the paper observed participants whose expressions conveyed
another emotion than the one they intended (section IV), and the annotators, who only see the
clip, judge by what was expressed. The draw is keyed by (seed, participant, phase, dialogue),
so it is the same in every run and after a resume.

Their clips come from :mod:`nicosim.participants.recordings`.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from typing import Final

import numpy as np

from affect.emotions import EMOTIONS
from nicosim.participants.story import Dialogue

__all__ = [
    "DEFAULT_PROFILES",
    "ExpressivityProfile",
    "SyntheticUser",
    "default_participants",
]


@dataclass(frozen=True)
class ExpressivityProfile:
    """How a participant acts the emotions a story asks for."""

    fidelity: float = 1.0
    """Probability that a dialogue's clip shows the intended emotion."""
    substitutes: dict[str, str] = field(default_factory=dict)
    """What they show instead of an intended emotion when they miss (default: any other)."""
    intensity: int = 1
    """Strength of their expressions: 1 normal, 2 strong (RAVDESS's intensities)."""
    description: str = ""
    """One line for the summary."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.fidelity <= 1.0:
            raise ValueError(f"fidelity = {self.fidelity!r}: expected a probability 0..1")
        if self.intensity not in (1, 2):
            raise ValueError(f"intensity = {self.intensity!r}: expected 1 or 2")
        for k, v in self.substitutes.items():
            if k not in EMOTIONS or v not in EMOTIONS or k == v:
                raise ValueError(f"substitutes {k!r} -> {v!r}: expected two different emotions")


DEFAULT_PROFILES: Final[tuple[ExpressivityProfile, ...]] = (
    ExpressivityProfile(1.0, intensity=2, description="expressive, always as intended"),
    ExpressivityProfile(0.9, description="faithful"),
    ExpressivityProfile(0.7, {"happiness": "surprise"}, description="joy comes out as surprise"),
    ExpressivityProfile(1.0, description="faithful, mild"),
    ExpressivityProfile(0.6, {"anger": "neutral"}, description="holds anger back"),
    ExpressivityProfile(0.7, {"sadness": "neutral"}, description="flat when sad"),
)
"""The six participants' profiles, as varied as the paper's participants seemed to be."""

FIRST_SYNTHETIC_ACTOR: Final = 17
"""Synthetic participants are actors 17, 18, ...: the perception trains on actors 1-16."""


@dataclass(frozen=True)
class SyntheticUser:
    """A participant: an id, the actor whose face and voice they have, and a profile."""

    pid: str
    """Participant id, e.g. ``P1`` (folder and video names)."""
    actor: str
    """Actor id: a synthetic actor number, or a data set's actor id."""
    profile: ExpressivityProfile = field(default_factory=ExpressivityProfile)
    """How faithfully they act."""
    seed: int = 0
    """Seeds the expressivity draws."""

    def expressed(self, phase: str, index: int, dialogue: Dialogue) -> str:
        """The emotion this participant's clip of a dialogue shows (deterministic)."""
        key = zlib.crc32(f"{self.pid}/{phase}".encode())
        rng = np.random.default_rng([self.seed, key, index])
        if rng.random() < self.profile.fidelity:
            return dialogue.emotion
        if dialogue.emotion in self.profile.substitutes:
            return self.profile.substitutes[dialogue.emotion]
        others = [e for e in EMOTIONS if e != dialogue.emotion]
        return others[int(rng.integers(len(others)))]


def default_participants(
    n: int = 6, seed: int = 0, actors: list[str] | None = None
) -> list[SyntheticUser]:
    """``n`` participants with :data:`DEFAULT_PROFILES` (cycled), on synthetic or given actors."""
    if not 1 <= n <= 99:
        raise ValueError(f"participants = {n}: expected 1..99")
    if actors is not None and len(actors) < n:
        raise ValueError(f"{n} participants asked for, but the data set has {len(actors)} actors")
    ids = actors[:n] if actors is not None else [str(FIRST_SYNTHETIC_ACTOR + k) for k in range(n)]
    return [
        SyntheticUser(f"P{k + 1}", ids[k], DEFAULT_PROFILES[k % len(DEFAULT_PROFILES)], seed)
        for k in range(n)
    ]
