"""A participant's replay state on disk: resumable after every dialogue, never half-written.

After each completed dialogue the participant's learners go into a fresh ``step-NNNN/`` folder
(the affective memory and mood ``intrinsic.npz``, the agent ``agent.pt``, the online replay
buffer ``buffer.npz``, each written atomically); only then is ``progress.json`` replaced
(atomically) to point at it, with the log rows so far; older step folders are removed last. A
kill at any moment therefore leaves ``progress.json`` pointing at a complete folder: the one of
the last completed dialogue, or the one before.

A human rating is journaled in ``ratings.json`` the moment it is given, before anything is
learnt from it, and a resumed replay takes it from there instead of asking again.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from affect.expression.ddpg import DDPG
from affect.expression.replay_buffer import ReplayBuffer
from affect.intrinsic import IntrinsicEmotions, PerceptionMemory
from affect.io import SaveFileError, read_json, same_format, write_json
from nicosim.replay.log import PROGRESS_JSON, RATINGS_JSON, STATE_DIR, DialogueRow

__all__ = ["ParticipantState", "Snapshot"]

FORMAT: Final = "nicosim.replay_progress"
VERSION: Final = 1


@dataclass
class Snapshot:
    """What a resumed participant continues from."""

    done: int
    """Dialogues completed (training and evaluation together)."""
    rows: list[DialogueRow]
    """Their log rows."""
    intrinsic: IntrinsicEmotions
    agent: DDPG
    buffer: ReplayBuffer


class ParticipantState:
    """The state folder of one participant (``OUT/<pid>/state``)."""

    def __init__(self, folder: Path, run_key: str) -> None:
        self.folder = folder
        self.run_key = run_key
        self.progress = folder / PROGRESS_JSON
        self.ratings_file = folder.parent / RATINGS_JSON

    @classmethod
    def of(cls, participant_folder: Path, run_key: str) -> ParticipantState:
        """The state of the participant whose outputs are in ``participant_folder``."""
        return cls(participant_folder / STATE_DIR, run_key)

    def exists(self) -> bool:
        """Whether a previous replay left progress here."""
        return self.progress.is_file()

    def done(self) -> int:
        """Dialogues the saved state has completed (0 if there is none or it is unreadable)."""
        try:
            doc = read_json(self.progress)
            ours = isinstance(doc, dict) and same_format(doc.get("format"), FORMAT)
            return int(doc["done"]) if ours else 0
        except (SaveFileError, KeyError, TypeError, ValueError):
            return 0

    def save(
        self,
        done: int,
        rows: list[DialogueRow],
        intrinsic: IntrinsicEmotions,
        agent: DDPG,
        buffer: ReplayBuffer,
    ) -> None:
        """Write the state after ``done`` dialogues (see the module docstring for the order)."""
        step = self.folder / f"step-{done:04d}"
        if step.exists():  # left by an attempt killed before it was committed
            shutil.rmtree(step)
        step.mkdir(parents=True)
        intrinsic.save(step / "intrinsic.npz")
        agent.save(step / "agent.pt")
        buffer.save(step / "buffer.npz")
        doc = {"format": FORMAT, "version": VERSION, "key": self.run_key, "done": done}
        write_json(self.progress, {**doc, "step": step.name, "rows": rows})
        for old in self.folder.glob("step-*"):
            if old != step:
                shutil.rmtree(old, ignore_errors=True)

    def check(self) -> dict[str, Any]:
        """The progress document, if it is this run's (read before any work is started).

        Raises:
            SaveFileError: a foreign or corrupt progress file, or one of another run (other
                settings or models): the message says to start afresh.
        """
        try:
            doc = read_json(self.progress)
        except (OSError, ValueError) as exc:
            raise SaveFileError(f"{self.progress}: unreadable replay progress ({exc})") from None
        if not isinstance(doc, dict) or not same_format(doc.get("format"), FORMAT):
            raise SaveFileError(f"{self.progress}: not a replay progress file")
        if doc.get("version") != VERSION:
            raise SaveFileError(f"{self.progress}: version {doc.get('version')}, not {VERSION}")
        if doc.get("key") != self.run_key:
            raise SaveFileError(
                f"{self.progress}: made with other stories, settings or models than this "
                "command's (was a story or appropriateness file edited, or the cache "
                "changed?); resume it with the same ones, or use another --out folder"
            )
        return doc

    def load(self, perception: PerceptionMemory) -> Snapshot:
        """Read the last committed state.

        Raises:
            SaveFileError: see :meth:`check`; also an incomplete state.
        """
        doc = self.check()
        try:
            step = self.folder / str(doc["step"])
            done, rows = int(doc["done"]), list(doc["rows"])
        except (KeyError, TypeError, ValueError) as exc:
            raise SaveFileError(f"{self.progress}: incomplete ({exc!r})") from None
        if len(rows) != done:
            raise SaveFileError(f"{self.progress}: {len(rows)} log rows for {done} dialogues")
        return Snapshot(
            done,
            rows,
            IntrinsicEmotions.load(step / "intrinsic.npz", perception),
            DDPG.load(step / "agent.pt"),
            ReplayBuffer.load(step / "buffer.npz"),
        )

    # -- the human ratings journal --------------------------------------------------------
    def ratings(self) -> dict[str, dict[str, Any]]:
        """Journaled ratings by step (empty when none)."""
        if not self.ratings_file.is_file():
            return {}
        try:
            data = read_json(self.ratings_file)
        except (OSError, ValueError) as exc:
            raise SaveFileError(f"{self.ratings_file}: unreadable ratings ({exc})") from None
        if not isinstance(data, dict):
            raise SaveFileError(f"{self.ratings_file}: expected an object of ratings by step")
        return data

    def journal(self, key: str, rating: dict[str, Any]) -> None:
        """Keep one rating under ``key`` (atomically, with all earlier ones)."""
        data = self.ratings()
        data[key] = rating
        self.ratings_file.parent.mkdir(parents=True, exist_ok=True)
        write_json(self.ratings_file, data)
