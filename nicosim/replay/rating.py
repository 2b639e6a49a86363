"""Rating one response: the participant (a script or a person), the annotators, the baseline.

The participant's rating of NICO's face is the reward of a training dialogue. In the evaluation
story the pre-trained actor's face for the same mood (the ``baseline``) is rated too, by the
same participant and the same annotators, so "before" and "after" differ only in the actor.

A person rates the two evaluation faces blind: as face 1 and face 2 of the dialogue, shown from
copies under ``blind/`` whose names do not say which actor made them, in an order drawn per
dialogue (keyed by seed, participant and step, so a resumed session asks in the same order).
Every answer is journaled the moment it is given (``ratings.json``; key ``"<step>"`` for NICO's
face, ``"<step>-baseline"`` for the baseline's) and never asked again; a rater with a
``kept()`` method (the browser's page) is told then, so the person hears that their answer was
received only once it is on disk.
"""

from __future__ import annotations

import shutil
import time
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from affect.expression.appropriateness import AppropriatenessOracle
from affect.expression.ddpg import DDPG
from affect.expression.replay_buffer import ReplayBuffer
from nicosim.replay.log import BLIND_DIR, DialogueRow, code_of
from nicosim.replay.raters import PERSONS, AnnotatorPanel, Rating
from nicosim.replay.state import ParticipantState
from nicosim.replay.story import Story
from nicosim.replay.users import SyntheticUser

__all__ = ["Learner", "RatingSession", "rate_and_learn"]


@dataclass(frozen=True)
class Learner:
    """How the agent learns online from the participant's ratings."""

    updates_per_dialogue: int = 50
    """Gradient updates after each rated training dialogue."""
    batch_size: int = 32
    """Minibatch size (drawn with replacement from the participant's buffer)."""
    buffer_size: int = 1000
    """Capacity of the participant's online buffer."""


class RatingSession(Protocol):
    """What rating needs of a participant's session (:class:`~nicosim.replay.session.Session`
    has it all)."""

    user: SyntheticUser
    stories: tuple[Story, Story]
    participant: Any
    """A rater with ``name`` and ``rate(intended, code, **context) -> Rating``."""
    oracle: AppropriatenessOracle
    annotators: AnnotatorPanel
    learner: Learner
    folder: Path
    state: ParticipantState


def _ask(
    s: RatingSession,
    journal: dict[str, Any],
    key: str,
    row: DialogueRow,
    code: np.ndarray,
    face: Path,
    header: str,
) -> Rating:
    """The participant's rating of one face (a person's answer from the journal if given)."""
    if key in journal:  # a person's answer given before an interruption
        return Rating(**journal[key])
    context = {"mood": row["mood"], "text": row["text"], "face": face, "header": header}
    context |= {"step": row["step"], "phase": row["phase"], "index": row["index"]}
    rating = s.participant.rate(row["portrayed"], code, **context)
    if s.participant.name in PERSONS:
        s.state.journal(key, rating.__dict__)
        kept = getattr(s.participant, "kept", None)
        if kept is not None:
            kept()
    return rating


def _participant_ratings(
    s: RatingSession, row: DialogueRow, journal: dict[str, Any]
) -> tuple[Rating, Rating | None]:
    """The participant's ratings of NICO's face and, in the evaluation story, the baseline's."""
    step, code = row["step"], code_of(row)
    header = f"{s.user.pid}, {row['phase']} story, dialogue {row['index'] + 1}"
    train, ev = (len(story) for story in s.stories)
    total = train + 2 * ev  # a person rates both faces of an evaluation dialogue

    def left(k: int) -> str:
        done = row["index"] if row["phase"] != "evaluation" else train + 2 * row["index"] + k
        return f" ({total - done} of {total} faces left, this one included)"

    if row["phase"] != "evaluation":
        path = s.folder / row["face"]
        return _ask(s, journal, str(step), row, code, path, header + left(0)), None
    baseline = row["baseline"]
    assert baseline is not None  # every evaluation row that was not skipped has one
    base = code_of(baseline)
    faces = [
        (str(step), code, s.folder / row["face"]),
        (f"{step}-baseline", base, s.folder / baseline["face"]),
    ]
    blind = s.participant.name in PERSONS
    order = np.random.default_rng([s.user.seed, zlib.crc32(s.user.pid.encode()), step])
    if blind and order.random() < 0.5:
        faces.reverse()
    got: dict[str, Rating] = {}
    for k, (key, face_code, path) in enumerate(faces):
        shown = path
        if blind:  # a copy whose name does not say which actor made the face
            shown = s.folder / BLIND_DIR / f"{step + 1:02d}-face{k + 1}.png"
            shown.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, shown)
        title = f"{header}, face {k + 1} of 2{left(k)}" if blind else header
        got[key] = _ask(s, journal, key, row, face_code, shown, title)
    return got[str(step)], got[f"{step}-baseline"]


def rate_and_learn(
    s: RatingSession,
    row: DialogueRow,
    agent: DDPG,
    buffer: ReplayBuffer,
    journal: dict[str, Any],
    *,
    learn: bool = True,
) -> None:
    """Rate the face (participant, annotators; the baseline too), then learn from the rating
    (unless ``learn`` is False: a condition without online learning)."""
    t = time.perf_counter()
    code = code_of(row)
    shown = s.oracle.judge(row["portrayed"], code)[2]
    rating, base_rating = _participant_ratings(s, row, journal)
    panel = s.annotators.rate(
        s.oracle, row["expressed"], shown, s.user.pid, row["phase"], row["index"]
    )
    row["shown"] = shown
    row["reward"] = rating.reward if row["phase"] == "training" else None
    row["participant_rating"] = rating.appropriate
    row["participant_answer"] = rating.answer
    row["annotator_ratings"] = panel
    row["annotator_mean"] = float(np.mean(panel))
    baseline = row.get("baseline")
    if base_rating is not None and baseline is not None:
        base_shown = s.oracle.judge(row["portrayed"], code_of(baseline))[2]
        votes = s.annotators.rate(
            s.oracle, row["expressed"], base_shown, s.user.pid, "baseline", row["index"]
        )
        baseline["shown"] = base_shown
        baseline["participant_rating"] = base_rating.appropriate
        baseline["participant_answer"] = base_rating.answer
        baseline["annotator_mean"] = float(np.mean(votes))
    else:
        row["baseline"] = None
    row["seconds"]["reward"] = time.perf_counter() - t
    t = time.perf_counter()
    if learn and row["phase"] == "training" and rating.reward is not None:
        buffer.add(row["mood"], code, rating.reward)
        for _ in range(s.learner.updates_per_dialogue):
            agent.update(buffer.sample(s.learner.batch_size, agent.sample_rng))
    row["seconds"]["learn"] = time.perf_counter() - t
