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
from pathlib import Path
from typing import Literal, Protocol, TextIO

import numpy as np

from affect.emotions import EMOTIONS
from affect.expression.appropriateness import AppropriatenessOracle
from affect.expression.human import Rating, TerminalRater
from affect.expression.mood_vectors import describe_mood
from nicosim.errors import InvalidInput
from nicosim.replay.record import Take

__all__ = [
    "Annotators",
    "BlindPosition",
    "HumanParticipant",
    "Rater",
    "Rating",
    "RatingRequest",
    "ScriptedParticipant",
]

BlindPosition = Literal["first", "second"]
"""Which face of an evaluation dialogue's blind pair a person is shown (NICO's and the
baseline's, in an order drawn per dialogue: :mod:`nicosim.replay.rating`)."""


@dataclass(frozen=True)
class RatingRequest:
    """What a rater is shown of one face, and where it stands in the replay."""

    take: Take
    """The dialogue told (its phase, index, step, text and portrayed emotion) and its clip."""
    mood: tuple[float, ...]
    """NICO's mood toward the participant, which the face answers."""
    code: tuple[float, ...]
    """The face's 16 parameters (as the log keeps them)."""
    image: Path
    """The face's rendered image (a blind copy for a blind pair)."""
    header: str
    """Who, which story and dialogue, and how many faces are left (for a person)."""
    blind: BlindPosition | None = None
    """Its place in a blind pair, or None: not blind (every face of a script, and a
    training dialogue's)."""

    @property
    def intended(self) -> str:
        """The emotion the participant meant to portray (the story's), which they judge by."""
        return self.take.portrayed

    def face(self) -> np.ndarray:
        """The face's code as the actor gave it (float32)."""
        return np.asarray(self.code, np.float32)


class Rater(Protocol):
    """Who rates NICO's faces for the participant: their script, a person at the terminal
    (:class:`HumanParticipant`), or a person in the browser
    (:class:`nicosim.web.participant_page.WebParticipant`)."""

    @property
    def name(self) -> str:
        """What rates: ``scripted``, ``human`` (the terminal) or ``web`` (the browser)."""
        ...

    @property
    def is_person(self) -> bool:
        """A person: their answers are journaled the moment they are given, and they rate
        the two evaluation faces blind."""
        ...

    def rate(self, request: RatingRequest) -> Rating:
        """The rating of the request's face after its dialogue."""
        ...

    def kept(self) -> None:
        """Told once a person's answer is journaled (a page then says it was received)."""
        ...


@dataclass(frozen=True)
class Annotators:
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
            raise InvalidInput(
                f"annotators: n = {self.n}, accuracy = {self.accuracy}, lapse = {self.lapse}: "
                "expected n >= 1, 0 <= accuracy's low <= its high <= 1 and 0 <= lapse <= 1"
            )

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
    is_person = False

    def __init__(self, oracle: AppropriatenessOracle) -> None:
        self.oracle = oracle

    def rate(self, request: RatingRequest) -> Rating:
        """Their rating of the face as a response to the dialogue's intended emotion."""
        ok, score, _ = self.oracle.judge(request.intended, request.face())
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
    is_person = True

    def __init__(
        self, input_fn: Callable[[str], str] = input, stream: TextIO | None = None
    ) -> None:
        super().__init__(input_fn, stream, introduction=_INTRODUCTION)

    def rate(self, request: RatingRequest) -> Rating:
        """Show the dialogue, the face's file and the mood; ask until yes, no or skip.

        Raises:
            RatingStopped: at the end of input (every answer given before is kept).
        """
        mood = np.asarray(request.mood, dtype=np.float32)
        shown = (
            f'\n{request.header}\n  "{request.take.text}" '
            f"(portrays {request.intended})\n  NICO's face: {request.image}\n"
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
