"""What every clip data set reader returns: labelled clips and an account of what was left out."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from affect.emotions import Emotion

__all__ = ["ClipItem", "DatasetIndex"]


@dataclass(frozen=True)
class ClipItem:
    """One labelled clip."""

    video: Path
    """The video file (its own audio track is used unless ``audio`` is given)."""
    audio: Path | None
    """A separate audio file, or None."""
    emotion: Emotion
    """The acted emotion."""
    actor: str
    """Actor or speaker id (train/validation splits are by actor)."""

    @property
    def name(self) -> str:
        """The video's file name, for messages."""
        return self.video.name


@dataclass
class DatasetIndex:
    """The usable clips of a data set folder and a count of everything else."""

    name: str
    """Data set name."""
    root: Path
    """Its folder."""
    items: list[ClipItem] = field(default_factory=list)
    """Usable audio-visual clips, sorted by path."""
    skipped: Counter[str] = field(default_factory=Counter)
    """Files left out, by reason (another emotion, audio-only, unparsable name, ...)."""
    unparsed: list[Path] = field(default_factory=list)
    """Files whose names do not follow the data set's convention."""

    @property
    def actors(self) -> list[str]:
        """Actor ids, sorted."""
        return sorted({i.actor for i in self.items})

    def without_actors(self, actors: Iterable[str]) -> DatasetIndex:
        """This index less the clips of ``actors`` (counted as skipped, "excluded actor").

        Raises:
            ValueError: an actor the data set does not have (the message lists its actors).
        """
        drop = set(actors)
        unknown = sorted(drop - set(self.actors))
        if unknown:
            raise ValueError(
                f"{self.root}: no actor {', '.join(unknown)} in {self.name} "
                f"(its actors: {', '.join(self.actors)})"
            )
        kept = [i for i in self.items if i.actor not in drop]
        skipped = Counter(self.skipped)
        if len(kept) < len(self.items):
            skipped["excluded actor"] += len(self.items) - len(kept)
        return DatasetIndex(self.name, self.root, kept, skipped, list(self.unparsed))

    def summary(self) -> str:
        """One line: clips, actors and what was skipped."""
        skip = ", ".join(f"{n} {why}" for why, n in sorted(self.skipped.items()))
        return (
            f"{self.name} at {self.root}: {len(self.items)} clips of {len(self.actors)} "
            f"actors" + (f"; skipped {skip}" if skip else "")
        )
