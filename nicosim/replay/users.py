"""Participants of the simulated user study: who they are, how faithfully they act, their clips.

A :class:`SyntheticUser` tells a :class:`~nicosim.replay.story.Story` dialogue by dialogue.
The story says which emotion to portray; the participant's :class:`ExpressivityProfile` decides
which emotion their clip actually shows: the paper observed participants whose expressions conveyed
another emotion than the one they intended (section IV), and the annotators, who only see the
clip, judge by what was expressed. The draw is keyed by (seed, participant, phase, dialogue),
so it is the same in every run and after a resume.

Clips come from a :class:`Recordings` source: :class:`SyntheticRecordings` renders each clip
with the procedural actors of :mod:`affect.data.synthetic` (unseen actors: numbers above the
perception's training actors) and keeps it as an MP4 in a cache folder, like a recorded
session; :class:`DatasetRecordings` takes the actor's clips of that emotion from a data set
(RAVDESS), in turn. A missing or unreadable clip is the replay's business (it is reported and
the dialogue skipped), not this module's. A clip is a :class:`Recording`: a video, and a
separate audio file where the data set keeps the sound apart (SAVEE, RAVDESS video-only takes).
"""

from __future__ import annotations

import zlib
from collections import defaultdict
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Final, Protocol

import numpy as np

from affect.data.base import DatasetIndex
from affect.data.synthetic import SyntheticConfig, render_clip
from affect.emotions import EMOTIONS
from affect.media import write_mp4
from nicosim.replay.story import Dialogue

__all__ = [
    "DEFAULT_PROFILES",
    "DatasetRecordings",
    "ExpressivityProfile",
    "Recording",
    "Recordings",
    "SyntheticRecordings",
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


@dataclass(frozen=True)
class Recording:
    """One clip of a participant: the files the perception reads."""

    video: Path
    """The video (it may be missing or corrupt: the replay checks)."""
    audio: Path | None = None
    """A separate audio file, or None for the video's own sound track."""


class Recordings(Protocol):
    """Where a participant's clip of a dialogue comes from."""

    @property
    def source(self) -> str:
        """Where the clips are (a replay's run key includes it: resume never mixes sources)."""
        ...

    def clip(
        self, user: SyntheticUser, phase: str, index: int, dialogue: Dialogue, expressed: str
    ) -> Recording:
        """The clip's files (they may be missing or corrupt: the caller checks)."""
        ...


class SyntheticRecordings:
    """Clips rendered from the synthetic actors, cached as MP4 files under ``folder``.

    Args:
        folder: the cache of recordings (one subfolder per participant).
        config: the synthetic population (seed and difficulty as the perception's training).
    """

    def __init__(self, folder: Path, config: SyntheticConfig | None = None) -> None:
        self.folder = Path(folder)
        self.config = config or SyntheticConfig()

    @property
    def source(self) -> str:
        """The cache folder of the recordings."""
        return str(self.folder.resolve())

    def path(
        self, user: SyntheticUser, phase: str, index: int, expressed: str, duration_s: float
    ) -> Path:
        """Where a clip is kept: its name holds everything the clip depends on, the dialogue's
        length included (a story of other lengths must not reuse it)."""
        name = f"{phase}-{index + 1:02d}-{expressed}-i{user.profile.intensity}-{duration_s:g}s.mp4"
        return self.folder / user.pid / name

    def clip(
        self, user: SyntheticUser, phase: str, index: int, dialogue: Dialogue, expressed: str
    ) -> Recording:
        """The cached clip, rendered and written (atomically) on first use."""
        target = self.path(user, phase, index, expressed, dialogue.duration_s)
        if target.is_file():
            return Recording(target)
        import soxr

        cfg = replace(self.config, n_actors=1, duration_s=dialogue.duration_s)
        statement = 1 + index % 2
        repetition = (1 if phase == "training" else 51) + index  # a new take per dialogue
        frames, audio = render_clip(
            cfg, int(user.actor), expressed, user.profile.intensity, statement, repetition
        )
        target.parent.mkdir(parents=True, exist_ok=True)
        sr = cfg.sample_rate
        voice = soxr.resample(audio, 16000, sr).astype(np.float32)
        # Encoded as the perception's training clips are (ultrafast): x264's veryfast output
        # varied from run to run in a process that had encoded before, ultrafast's does not.
        write_mp4(target, frames, cfg.fps, voice, sr, preset="ultrafast")
        return Recording(target)


class DatasetRecordings:
    """A real data set's clips: each dialogue takes the actor's next clip of that emotion."""

    def __init__(self, index: DatasetIndex) -> None:
        self.index = index
        self._by: dict[tuple[str, str], list[Recording]] = defaultdict(list)
        for item in index.items:
            self._by[(item.actor, item.emotion.label)].append(Recording(item.video, item.audio))

    @property
    def source(self) -> str:
        """The data set and its folder."""
        return f"{self.index.name}:{self.index.root.resolve()}"

    def clip(
        self, user: SyntheticUser, phase: str, index: int, dialogue: Dialogue, expressed: str
    ) -> Recording:
        """The actor's clips of ``expressed`` in turn, each with its separate audio file where
        the data set has one (a missing emotion: a path that is not)."""
        clips = self._by.get((user.actor, expressed), [])
        if not clips:
            return Recording(self.index.root / f"<no {expressed} clip of actor {user.actor}>")
        offset = 0 if phase == "training" else 7  # another take for the evaluation story
        return clips[(index + offset) % len(clips)]
