"""Who rates NICO's responses: the participant (scripted or a person) and the annotators.

As in the paper's user study (section III-B): the *participant* rates each face by the emotion
they intended to portray (the story's), and their rating is the learner's reward; ten
independent *annotators* see only the recorded interaction, so they judge by the emotion the
participant actually expressed, each with their own noise: an annotator reads the participant's
emotion correctly with their own probability (drawn once per annotator from ``accuracy``) and
otherwise takes it for another one, and lapses (answers at random) with probability ``lapse``.
Every draw is keyed by (seed, participant, phase, dialogue, annotator), so ratings are the same
in every run and after a resume.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, TextIO

import numpy as np

from affect.emotions import EMOTIONS
from affect.expression.appropriateness import AppropriatenessOracle
from affect.expression.human import Rating, TerminalRater
from affect.expression.moods import describe_mood

__all__ = [
    "PERSONS",
    "AnnotatorPanel",
    "HumanParticipant",
    "Rater",
    "Rating",
    "ScriptedParticipant",
]

PERSONS = ("human", "web")
"""Names of the raters that are people (at the terminal, in the browser): their answers are
journaled, and they rate the two evaluation faces blind."""


class Rater(Protocol):
    """Who rates NICO's faces for the participant: their script, a person at the terminal
    (:class:`HumanParticipant`), or a person in the browser
    (:class:`nicosim.web.participant.WebParticipant`)."""

    @property
    def name(self) -> str:
        """``scripted``, or one of :data:`PERSONS`."""
        ...

    def rate(self, intended: str, code: np.ndarray, **context: Any) -> Rating:
        """The rating of face ``code`` after a dialogue portraying ``intended``; ``context``:
        the dialogue's ``mood``, ``text``, ``face`` (its image), ``header``, ``step``,
        ``phase`` and ``index``."""
        ...

    def kept(self) -> None:
        """Told once a person's answer is journaled (a page then says it was received)."""
        ...


@dataclass(frozen=True)
class AnnotatorPanel:
    """Independent raters who see only what the participant expressed."""

    n: int = 10
    """Number of annotators (the paper: 10)."""
    accuracy: tuple[float, float] = (0.75, 0.95)
    """Range of the annotators' chances of reading the participant's emotion right."""
    lapse: float = 0.05
    """Chance of an answer at random."""
    seed: int = 0
    """Seeds the annotators and their draws."""

    def __post_init__(self) -> None:
        lo, hi = self.accuracy
        if not (self.n >= 1 and 0.0 <= lo <= hi <= 1.0 and 0.0 <= self.lapse <= 1.0):
            raise ValueError(f"bad annotator panel: n={self.n} {self.accuracy} {self.lapse}")

    def accuracies(self) -> np.ndarray:
        """Each annotator's chance of reading the participant's emotion right."""
        lo, hi = self.accuracy
        return np.random.default_rng([self.seed, 7]).uniform(lo, hi, self.n)

    def rate(
        self,
        oracle: AppropriatenessOracle,
        expressed: str,
        shown: str,
        pid: str,
        phase: str,
        index: int,
    ) -> list[bool]:
        """Each annotator's verdict on showing ``shown`` after a clip expressing ``expressed``."""
        key = zlib.crc32(f"{pid}/{phase}".encode())
        out = []
        for i, acc in enumerate(self.accuracies()):
            rng = np.random.default_rng([self.seed, key, index, i])
            seen = expressed
            if rng.random() >= acc:
                others = [e for e in EMOTIONS if e != expressed]
                seen = others[int(rng.integers(len(others)))]
            verdict = oracle.appropriate(seen, shown)
            if rng.random() < self.lapse:
                verdict = bool(rng.random() < 0.5)
            out.append(verdict)
        return out


class ScriptedParticipant:
    """The participant as an oracle: judges by their intended emotion; graded reward."""

    name = "scripted"

    def __init__(self, oracle: AppropriatenessOracle) -> None:
        self.oracle = oracle

    def rate(self, intended: str, code: np.ndarray, **context: object) -> Rating:
        """Their rating of ``code`` as a response to a dialogue portraying ``intended``."""
        ok, score, _ = self.oracle.judge(intended, code)
        return Rating(ok, score, "scripted")

    def kept(self) -> None:
        """Nothing is journaled for a script."""


class HumanParticipant(TerminalRater):
    """A person at the terminal rates each response: yes (reward 1), no (0) or skip.

    Args:
        input_fn: reads one answer given a prompt; raises ``EOFError`` at the end of input.
        stream: where the context is printed (default: stdout).
    """

    name = "human"

    def __init__(
        self, input_fn: Callable[[str], str] = input, stream: TextIO | None = None
    ) -> None:
        super().__init__(input_fn, stream, introduction=_INTRODUCTION)

    def rate(self, intended: str, code: np.ndarray, **context: object) -> Rating:
        """Show the dialogue, the face's file and the mood; ask until yes, no or skip.

        Raises:
            RatingStopped: at the end of input (every answer given before is kept).
        """
        mood = np.asarray(context.get("mood"), dtype=np.float32)
        shown = (
            f'\n{context.get("header", "")}\n  "{context.get("text", "")}" '
            f"(portrays {intended})\n  NICO's face: {context.get('face', '?')}\n"
            f"  NICO's mood: {describe_mood(mood)}"
        )
        return self.ask_rating(shown, "Was NICO's expression appropriate? [y/n/s] ")

    def kept(self) -> None:
        """The answer is on disk: nothing to tell at the terminal."""


_INTRODUCTION = (
    "Rate each of NICO's faces as a response to what was said: y (yes) = appropriate, NICO "
    "learns from it as reward 1; n (no) = not appropriate, reward 0; s (skip) = no rating, "
    "nothing is learnt. Every answer is saved at once; end the input (Ctrl-D) to stop, and "
    "--resume to go on later."
)
