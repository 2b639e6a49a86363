"""A person's reward, asked in the terminal: the paper's online training with users (III-B).

For every expression the rater sees the rendered face (saved as a PNG, its path printed, since
the simulation is headless), the robot's mood, and answers whether the expression is
appropriate: yes (the maximum reward), no (no reward) or skip (not rated, not stored). Invalid
answers are asked again. At the end of input (Ctrl-D, or a closed pipe) the session stops
cleanly with :class:`~affect.expression.rewards.RatingStopped`; every answer already given is
kept in :attr:`HumanReward.ratings` (and, in the training loop, in the replay buffer on disk).

The face is drawn by an injected ``render_fn(code) -> HxWx3 uint8 image``, so this module runs
with the simulator (``nicosim``) or with a real robot's camera alike.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, TextIO

import imageio.v3 as iio
import numpy as np
import numpy.typing as npt

from affect.expression.layout import validate_code
from affect.expression.mood_vectors import describe_mood, validate_mood
from affect.expression.rewards import RatingStopped, RewardSourceError
from affect.io import atomic_write
from affect.types import FloatArray

__all__ = ["ANSWERS", "HumanReward", "Rating", "TerminalRater", "ask_answer"]

ANSWERS: Final[dict[str, str]] = {
    "y": "yes",
    "yes": "yes",
    "n": "no",
    "no": "no",
    "s": "skip",
    "skip": "skip",
}
"""Accepted answers (any case, surrounding blanks ignored) and what they mean."""


@dataclass(frozen=True)
class Rating:
    """A rating of one face: by a person (at the terminal, in the browser) or by a script.

    The replay journals :meth:`to_json` (the answer, not the face it was about); a terminal
    session (:class:`HumanReward`) keeps the mood, the face and its image beside it.
    """

    appropriate: bool | None
    """Their yes/no (None: skipped)."""
    reward: float | None
    """The learner's reward (None: not stored)."""
    answer: str
    """``yes``, ``no``, ``skip``, or ``scripted``."""
    mood: FloatArray | None = None
    """The mood the face answered (a terminal session's)."""
    code: FloatArray | None = None
    """The face's 16 parameters (a terminal session's)."""
    image: Path | None = None
    """The face's image (a terminal session's)."""

    @classmethod
    def of_answer(
        cls,
        answer: str,
        rewards: dict[str, float],
        *,
        mood: FloatArray | None = None,
        code: FloatArray | None = None,
        image: Path | None = None,
    ) -> Rating:
        """The rating of a person's ``answer`` (yes, no or skip) with ``rewards`` by answer
        (``mood``, ``code``, ``image``: the face it was about, kept by a terminal session)."""
        reward = rewards.get(answer)
        appropriate = None if reward is None else answer == "yes"
        return cls(appropriate, reward, answer, mood, code, image)

    def to_json(self) -> dict[str, Any]:
        """The answer, as journaled (``ratings.json``)."""
        return {"appropriate": self.appropriate, "reward": self.reward, "answer": self.answer}

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> Rating:
        """The rating of :meth:`to_json`'s document."""
        return cls(doc["appropriate"], doc["reward"], doc["answer"])


class TerminalRater:
    """A person at the terminal: shown what to rate, asked yes, no or skip until they answer.

    The one terminal rater: :class:`HumanReward` (the expression training's reward source)
    and the replay's participant (:class:`nicosim.replay.raters.HumanParticipant`) are it,
    with what each shows.

    Args:
        input_fn: reads one answer given a prompt; raises ``EOFError`` at the end of input.
        stream: where the context is printed (default: stdout).
        rewards: the reward of each answer (a skip has none).
        introduction: printed before the first question (None: nothing).
    """

    def __init__(
        self,
        input_fn: Callable[[str], str] = input,
        stream: TextIO | None = None,
        rewards: dict[str, float] | None = None,
        introduction: str | None = None,
    ) -> None:
        self.input_fn = input_fn
        self.stream = stream
        self.rewards = dict(rewards) if rewards is not None else {"yes": 1.0, "no": 0.0}
        self._introduction = introduction

    def _print(self, text: str) -> None:
        print(text, file=self.stream or sys.stdout, flush=True)

    def ask_rating(
        self,
        context: str,
        question: str,
        *,
        mood: FloatArray | None = None,
        code: FloatArray | None = None,
        image: Path | None = None,
    ) -> Rating:
        """Print ``context``, ask ``question`` until the answer is yes, no or skip (``mood``,
        ``code``, ``image``: the face asked about, kept in the rating).

        Raises:
            RatingStopped: at the end of input (every answer given before is kept).
        """
        if self._introduction is not None:
            self._print(self._introduction)
            self._introduction = None
        self._print(context)
        answer = ask_answer(self.input_fn, self._print, question)
        return Rating.of_answer(answer, self.rewards, mood=mood, code=code, image=image)


class HumanReward(TerminalRater):
    """Reward source that asks a person in the terminal.

    Args:
        render_fn: draws a code as an RGB image (H x W x 3, uint8).
        out_dir: folder for the face images (created if missing).
        input_fn: reads one answer given a prompt (default: :func:`input`); it raises
            ``EOFError`` at the end of input.
        stream: where the face path, the mood and messages are printed (default: stdout).
        yes_reward: reward of a "yes" (the paper gives the maximum).
        no_reward: reward of a "no" (the paper gives none).
    """

    name = "human"

    def __init__(
        self,
        render_fn: Callable[[FloatArray], np.ndarray],
        out_dir: str | Path,
        *,
        input_fn: Callable[[str], str] = input,
        stream: TextIO | None = None,
        yes_reward: float = 1.0,
        no_reward: float = 0.0,
    ) -> None:
        if not (0.0 <= no_reward <= 1.0 and 0.0 <= yes_reward <= 1.0):
            raise ValueError("human rewards must be in [0, 1]")
        super().__init__(input_fn, stream, {"yes": float(yes_reward), "no": float(no_reward)})
        self.render_fn = render_fn
        self.out_dir = Path(out_dir)
        self.ratings: list[Rating] = []
        # Continue the numbering of an earlier session's images instead of overwriting them.
        taken = [int(f.stem[5:]) for f in self.out_dir.glob("face_*.png") if f.stem[5:].isdigit()]
        self._next = max(taken, default=0) + 1

    def _save_face(self, code: FloatArray) -> Path:
        try:
            image = np.asarray(self.render_fn(code))
        except Exception as exc:
            raise RewardSourceError(f"cannot render the face to rate: {exc}") from exc
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise RewardSourceError(
                f"render_fn must return an HxWx3 uint8 image, got {image.dtype} {image.shape}"
            )
        self.out_dir.mkdir(parents=True, exist_ok=True)
        path = self.out_dir / f"face_{self._next:04d}.png"
        self._next += 1
        png = iio.imwrite("<bytes>", image, extension=".png")
        with atomic_write(path) as fh:
            fh.write(png)
        return path

    def rate(self, mood: npt.ArrayLike, code: npt.ArrayLike) -> float | None:
        """Show the face and the mood, ask, and return the reward (None for skip)."""
        m = validate_mood(mood)
        c = validate_code(code)
        image = self._save_face(c)
        context = f"\nface {len(self.ratings) + 1} of this session: {image}\n"
        context += f"robot's mood: {describe_mood(m)}"
        question = "Is this expression appropriate for the mood? [y/n/s] "
        rating = self.ask_rating(context, question, mood=m, code=c, image=image)
        self.ratings.append(rating)
        return rating.reward


def ask_answer(
    input_fn: Callable[[str], str], print_fn: Callable[[str], None], question: str
) -> str:
    """Ask ``question`` until the answer is yes, no or skip (see :data:`ANSWERS`).

    Raises:
        RatingStopped: at the end of input (``input_fn`` raised ``EOFError``).
    """
    while True:
        try:
            raw = input_fn(question)
        except EOFError:
            print_fn("\nend of input: stopping; every answer given so far is kept")
            raise RatingStopped("the rater closed the input") from None
        answer = ANSWERS.get(raw.strip().lower())
        if answer is not None:
            return answer
        print_fn(f"please answer yes, no or skip (y/n/s), not {raw.strip()!r}")
