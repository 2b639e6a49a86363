"""Rating one response: the participant (a script or a person), the annotators, the baseline.

The participant's rating of NICO's face is the reward of a training dialogue. In the evaluation
story the pre-trained actor's face for the same mood (the ``baseline``) is rated too, by the
same participant and the same annotators, so "before" and "after" differ only in the actor.

Each face is asked as one :class:`~nicosim.replay.raters.RatingRequest`. A person (a rater
whose ``is_person`` is true) rates the two evaluation faces blind: as face 1 and face 2 of the
dialogue (the request's ``blind`` position ``first`` and ``second``), shown from copies under
``blind/`` whose names do not say which actor made them, in an order drawn per dialogue (keyed
by seed, participant and step, so a resumed session asks in the same order). A person's every
answer is journaled the moment it is given (``ratings.json``; key ``"<step>"`` for NICO's face,
``"<step>-baseline"`` for the baseline's) and never asked again; the rater's ``kept()`` is
called then, so the browser's page tells the person that their answer was received only once
it is on disk.
"""

from __future__ import annotations

import shutil
import zlib
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from affect.expression.appropriateness import AppropriatenessOracle
from affect.expression.ddpg import DDPG
from affect.expression.rehearsal import mixed_batch
from affect.expression.replay_buffer import ReplayBuffer
from nicosim.participants.profile import SyntheticUser
from nicosim.participants.story import Story
from nicosim.replay.config import Learner
from nicosim.replay.log import BLIND_DIR
from nicosim.replay.raters import Annotators, BlindPosition, Rater, Rating, RatingRequest
from nicosim.replay.record import Baseline, Face, Felt, Ratings, Take
from nicosim.replay.state import ParticipantState

__all__ = ["Learner", "RatingSession", "learn", "rate"]


class RatingSession(Protocol):
    """What rating needs of a participant's session (:class:`~nicosim.replay.session.Session`
    has it all)."""

    user: SyntheticUser
    stories: tuple[Story, Story]
    participant: Rater
    oracle: AppropriatenessOracle
    annotators: Annotators
    learner: Learner
    folder: Path
    state: ParticipantState


def _ask(s: RatingSession, journal: dict[str, Any], key: str, request: RatingRequest) -> Rating:
    """The participant's rating of one face (a person's answer from the journal if given)."""
    if key in journal:  # a person's answer given before an interruption
        return Rating.from_json(journal[key])
    rating = s.participant.rate(request)
    if s.participant.is_person:
        s.state.journal(key, rating.to_json())
        s.participant.kept()
    return rating


def _participant_ratings(
    s: RatingSession,
    take: Take,
    felt: Felt,
    face: Face,
    base: Face | None,
    journal: dict[str, Any],
) -> tuple[Rating, Rating | None]:
    """The participant's ratings of NICO's face and, in the evaluation story, the baseline's."""
    step = take.step
    header = f"{s.user.pid}, {take.phase} story, dialogue {take.index + 1}"
    train, ev = (len(story) for story in s.stories)
    total = train + 2 * ev  # a person rates both faces of an evaluation dialogue

    def left(k: int) -> str:
        done = take.index if take.phase != "evaluation" else train + 2 * take.index + k
        return f" ({total - done} of {total} faces left, this one included)"

    if take.phase != "evaluation":
        request = RatingRequest(take, felt.mood, face.code, s.folder / face.face, header + left(0))
        return _ask(s, journal, str(step), request), None
    assert base is not None  # every evaluation dialogue that was not skipped has one
    faces = [(str(step), face), (f"{step}-baseline", base)]
    blind = s.participant.is_person
    order = np.random.default_rng([s.user.seed, zlib.crc32(s.user.pid.encode()), step])
    if blind and order.random() < 0.5:
        faces.reverse()
    positions: tuple[BlindPosition, BlindPosition] = ("first", "second")
    got: dict[str, Rating] = {}
    for k, (key, rated) in enumerate(faces):
        shown = s.folder / rated.face
        if blind:  # a copy whose name does not say which actor made the face
            shown = s.folder / BLIND_DIR / f"{step + 1:02d}-face{k + 1}.png"
            shown.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(s.folder / rated.face, shown)
        title = f"{header}, face {k + 1} of 2{left(k)}" if blind else header
        position = positions[k] if blind else None
        request = RatingRequest(take, felt.mood, rated.code, shown, title, position)
        got[key] = _ask(s, journal, key, request)
    return got[str(step)], got[f"{step}-baseline"]


def rate(
    s: RatingSession,
    take: Take,
    felt: Felt,
    face: Face,
    base: Face | None,
    journal: dict[str, Any],
) -> tuple[Ratings, Baseline | None]:
    """The participant's and the annotators' ratings of NICO's face and of the baseline's
    (``base``, in the evaluation story)."""
    shown = s.oracle.judge(take.portrayed, np.asarray(face.code, np.float32))[2]
    rating, base_rating = _participant_ratings(s, take, felt, face, base, journal)
    where = (s.user.pid, take.phase, take.index)
    votes = s.annotators.rate(s.oracle, take.expressed, shown, *where)
    ratings = Ratings(
        shown,
        rating.reward if take.phase == "training" else None,
        rating.appropriate,
        rating.answer,
        tuple(votes),
        float(np.mean(votes)),
    )
    if base_rating is None or base is None:
        return ratings, None
    base_shown = s.oracle.judge(take.portrayed, np.asarray(base.code, np.float32))[2]
    base_votes = s.annotators.rate(
        s.oracle, take.expressed, base_shown, s.user.pid, "baseline", take.index
    )
    baseline = Baseline(
        base, base_shown, base_rating.appropriate, base_rating.answer, float(np.mean(base_votes))
    )
    return ratings, baseline


def learn(
    agent: DDPG,
    buffer: ReplayBuffer,
    learner: Learner,
    felt: Felt,
    face: Face,
    reward: float,
    rehearsal: ReplayBuffer | None = None,
) -> None:
    """One rated training dialogue into the participant's buffer, then the online updates,
    each on a minibatch of the ratings and the ``rehearsal`` (:func:`mixed_batch`)."""
    buffer.add(list(felt.mood), np.asarray(face.code, np.float32), reward)
    for _ in range(learner.updates_per_dialogue):
        batch = mixed_batch(
            buffer, rehearsal, learner.batch_size, learner.rated_fraction, agent.sample_rng
        )
        agent.update(batch)
