"""Where the replay's thread and the page's server thread meet: the :class:`Desk`.

The replay runs in the main thread and asks for each rating; the page is served from a
background thread. The replay puts a :class:`Question` on the desk and waits; the page's
answer is handed to the replay, which journals it and only then calls :meth:`Desk.kept`,
which releases the page's request with ``stored``. So the page never hears "received" for an
answer that a kill could still lose. A live participant's desk (:class:`LiveDesk`) has one
more step per dialogue: the replay asks for the dialogue's recording and waits; the page's
upload, once checked and kept, is delivered to it.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from nicosim.web.take import MAX_BYTES, MIN_SECONDS

__all__ = ["ANSWER_WAIT_S", "UPLOAD_WAIT_S", "Desk", "LiveDesk", "Question"]

ANSWER_WAIT_S: Final = 60.0
"""How long a request waits for its answer to be journaled before it says "send again"."""
UPLOAD_WAIT_S: Final = 60.0
"""How long an upload's request waits for NICO's face before it says "look again"."""

Plan = list[tuple[str, int, str, str]]
"""(phase, index, text, emotion) of every dialogue, in order."""


@dataclass(frozen=True)
class Question:
    """One face to rate, as the page shows it."""

    id: str
    """The shown image's name (blind for the evaluation faces)."""
    header: str
    text: str
    emotion: str
    """The emotion the dialogue portrays."""
    face: Path
    video: Path


class Desk:
    """Where questions and answers meet (see the module docstring)."""

    def __init__(self, plan: Plan, total: int) -> None:
        self.plan = plan
        """(phase, index, text, emotion) of every dialogue, in order."""
        self.total = total
        self.done = 0
        self.next_step: int | None = None
        self.question: Question | None = None
        self.finished = False
        self.summary = False
        self._cond = threading.Condition()
        self._given: str | None = None
        self._kept: dict[str, str] = {}

    # -- the replay's side -----------------------------------------------------------------
    def ask(self, question: Question, done: int) -> str:
        """Show ``question`` and wait for the person's answer (Ctrl-C still interrupts)."""
        with self._cond:
            self.question, self._given, self.done = question, None, done
            self._cond.notify_all()
            while self._given is None:
                self._cond.wait(0.25)
            return self._given

    def kept(self, next_step: int | None) -> None:
        """The current answer is journaled: release the page's request."""
        with self._cond:
            if self.question is not None and self._given is not None:
                self._kept[self.question.id] = self._given
                self.done += 1
            self.question, self.next_step = None, next_step
            self._cond.notify_all()

    def finish(self, summary: bool) -> None:
        """The replay is over (``summary``: the summary page is written)."""
        with self._cond:
            self.question, self.finished, self.summary = None, True, summary
            self._cond.notify_all()

    # -- the server's side -----------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        """What the page shows now."""
        with self._cond:
            base = {"done": self.done, "total": self.total}
            if self.finished:
                return base | {"status": "done", "summary": self.summary}
            q = self.question
            if q is not None and self._given is None:
                shown = {"id": q.id, "header": q.header, "text": q.text, "emotion": q.emotion}
                return base | {"status": "question", "question": shown}
            upcoming = None
            if self.next_step is not None and self.next_step < len(self.plan):
                phase, index, text, emotion = self.plan[self.next_step]
                upcoming = {"phase": phase, "dialogue": index + 1, "text": text, "emotion": emotion}
            return base | {"status": "waiting", "next": upcoming}

    def current(self, qid: str) -> Question | None:
        """The open question if its id is ``qid``."""
        with self._cond:
            q = self.question
            return q if q is not None and q.id == qid and self._given is None else None

    def answer(self, qid: str, answer: str, timeout: float = ANSWER_WAIT_S) -> str:
        """Give the answer to question ``qid`` and wait until it is journaled.

        Returns:
            ``stored``, ``duplicate`` (that answer was kept before), ``conflict`` (another
            answer was kept, or ``qid`` is not the open question), ``timeout``.
        """
        with self._cond:
            if qid in self._kept:
                return "duplicate" if self._kept[qid] == answer else "conflict"
            q = self.question
            if q is None or q.id != qid or self._given is not None:
                return "conflict"
            self._given = answer
            self._cond.notify_all()
            ok = self._cond.wait_for(lambda: qid in self._kept, timeout)
            return "stored" if ok else "timeout"


class LiveDesk(Desk):
    """The desk with a recording step: the replay asks for a dialogue's recording and waits;
    the page's upload hands it over."""

    def __init__(self, plan: Plan, total: int) -> None:
        super().__init__(plan, total)
        self.recording: int | None = None
        """The step whose recording is asked for, or None."""
        self._delivered: dict[int, Path] = {}
        self._digests: dict[int, str] = {}

    # -- the replay's side -----------------------------------------------------------------
    def want(self, step: int) -> Path:
        """Ask the page for step ``step``'s recording; wait for it (Ctrl-C still interrupts)."""
        with self._cond:
            self.recording, self.question = step, None
            self._cond.notify_all()
            while step not in self._delivered:
                self._cond.wait(0.25)
            return self._delivered[step]

    # -- the server's side -----------------------------------------------------------------
    def open_step(self) -> int | None:
        """The step whose recording is asked for now."""
        with self._cond:
            return self.recording

    def deliver(self, step: int, path: Path, digest: str) -> None:
        """Hand the kept recording of ``step`` to the replay."""
        with self._cond:
            self._delivered[step], self._digests[step] = path, digest
            self.recording = None
            self._cond.notify_all()

    def delivered_digest(self, step: int) -> str | None:
        """The SHA-256 of the recording delivered for ``step`` (None: none was)."""
        with self._cond:
            return self._digests.get(step)

    def wait_for_face(self, step: int, timeout: float = UPLOAD_WAIT_S) -> bool:
        """Wait until the replay has moved past ``step``'s recording: a face to rate, the
        next recording (a dialogue it skipped), or the end."""

        def moved() -> bool:
            asked = self.recording is not None and self.recording != step
            return self.question is not None or self.finished or asked

        with self._cond:
            return self._cond.wait_for(moved, timeout)

    def snapshot(self) -> dict[str, Any]:
        """What the page shows now (``record``: the dialogue to tell, then upload)."""
        with self._cond:
            step = self.recording
            if step is None or self.finished or step >= len(self.plan):
                return super().snapshot()
            phase, index, text, emotion = self.plan[step]
            wanted = {"step": step, "phase": phase, "dialogue": index + 1, "text": text}
            wanted |= {"emotion": emotion, "min_seconds": MIN_SECONDS, "max_bytes": MAX_BYTES}
            return {"done": self.done, "total": self.total, "status": "record", "record": wanted}
