"""Where a participant's clips come from: a :class:`Recordings` source.

:class:`SyntheticRecordings` renders each clip with the procedural actors of
:mod:`affect.data.synthetic` (unseen actors: numbers above the perception's training actors)
and keeps it as an MP4 in a cache folder, like a recorded session; :class:`DatasetRecordings`
takes the actor's clips of that emotion from a data set (RAVDESS, a CSV manifest), in turn;
:meth:`DatasetRecordings.check` refuses, before the run, a participant without a clip of an
emotion the stories need. A clip that is listed but unreadable is the replay's business (it is
reported and the dialogue skipped), not this module's. A clip is a :class:`Recording`: a
video, and a separate audio file where the data set keeps the sound apart (SAVEE, RAVDESS
video-only takes).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Protocol

import numpy as np

from affect.data.base import DatasetIndex
from affect.data.manifest import actor_lines
from affect.data.synthetic import SyntheticConfig, render_clip
from affect.media import write_mp4
from nicosim.cache.models import ModelsConfig
from nicosim.participants.profile import SyntheticUser
from nicosim.participants.story import Dialogue, Story

__all__ = [
    "DatasetRecordings",
    "Recording",
    "Recordings",
    "SyntheticRecordings",
    "synthetic_recordings",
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

    def check(self, users: Sequence[SyntheticUser], stories: Sequence[Story]) -> None:
        """Refuse participants who lack a clip of an emotion the stories need: each emotion the
        stories portray, and each that a participant shows instead (their profile's misses).

        Raises:
            ValueError: naming the first such participant, its actor and the emotion, the
                dialogue that needs it, the data set (a manifest: the lines of the actor's
                clips), and how many more are missing.
        """
        phases = ("training", "evaluation")
        missing: list[tuple[SyntheticUser, str, str]] = []
        for user in users:
            needs: dict[str, str] = {}  # emotion -> the first dialogue that needs it
            for phase, story in zip(phases, stories, strict=True):
                for i, d in enumerate(story.dialogues):
                    shown = user.expressed(phase, i, d)
                    why = f"the {phase} story's dialogue {i + 1}"
                    if shown != d.emotion:
                        why += f" (where {user.pid} shows {shown} for {d.emotion})"
                    needs.setdefault(shown, why)
            for phase, story in zip(phases, stories, strict=True):
                for i, d in enumerate(story.dialogues):
                    needs.setdefault(d.emotion, f"the {phase} story's dialogue {i + 1}")
            missing += [
                (user, e, why) for e, why in needs.items() if (user.actor, e) not in self._by
            ]
        if not missing:
            return
        user, emotion, why = missing[0]
        root = self.index.root
        where = f"{root}: participant {user.pid} (actor {user.actor})"
        if self.index.name == "manifest":
            lines = actor_lines(root, user.actor)
            listed = ", ".join(map(str, lines[:8])) + (", ..." if len(lines) > 8 else "")
            where += f", whose clips are on line{'s' * (len(lines) != 1)} {listed},"
        more = ""
        if len(missing) > 1:
            rest = sorted({f"{u.pid} {e}" for u, e, _ in missing[1:]})
            more = f"; {len(missing) - 1} more missing: " + ", ".join(rest[:6])
            more += ", ..." if len(rest) > 6 else ""
        raise ValueError(
            f"{where} has no {emotion} clip, which {why} needs: add one for actor "
            f"{user.actor}{more}"
        )


def synthetic_recordings(cache: Path, models: ModelsConfig) -> SyntheticRecordings:
    """The synthetic participants' recordings (the perception's population) in the models
    cache: ``participants-<key>/``, keyed by the seed, the difficulty, the actors' drawing and
    the cache version."""
    key = models.key("seed", "difficulty")
    return SyntheticRecordings(
        cache / f"participants-{key}",
        SyntheticConfig(seed=models.seed, difficulty=models.difficulty),
    )
