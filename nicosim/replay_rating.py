"""Rating one response: the participant (a script or a person), the annotators, the baseline.

The participant's rating of NICO's face is the reward of a training dialogue. In the evaluation
story the pre-trained actor's face for the same mood (the ``baseline``) is rated too, by the
same participant and the same annotators, so "before" and "after" differ only in the actor.

A person rates the two evaluation faces blind: as face 1 and face 2 of the dialogue, shown from
copies under ``blind/`` whose names do not say which actor made them, in an order drawn per
dialogue (keyed by seed, participant and step, so a resumed session asks in the same order).
Every answer is journaled the moment it is given (``ratings.json``; key ``"<step>"`` for NICO's
face, ``"<step>-baseline"`` for the baseline's) and never asked again.
"""

from __future__ import annotations

import shutil
import time
import zlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from affect.expression.ddpg import DDPG
from affect.expression.replay_buffer import ReplayBuffer
from nicosim.raters import Rating

if TYPE_CHECKING:
    from nicosim.replay_session import Session

__all__ = ["rate_and_learn"]


def _ask(
    s: Session,
    journal: dict[str, Any],
    key: str,
    row: dict[str, Any],
    code: np.ndarray,
    face: Path,
    header: str,
) -> Rating:
    """The participant's rating of one face (a person's answer from the journal if given)."""
    if key in journal:  # a person's answer given before an interruption
        return Rating(**journal[key])
    context = {"mood": row["mood"], "text": row["text"], "face": face, "header": header}
    rating = s.participant.rate(row["portrayed"], code, **context)
    if s.participant.name == "human":
        s.state.journal(key, rating.__dict__)
    return rating


def _participant_ratings(
    s: Session, row: dict[str, Any], journal: dict[str, Any]
) -> tuple[Rating, Rating | None]:
    """The participant's ratings of NICO's face and, in the evaluation story, the baseline's."""
    step, code = row["step"], np.asarray(row["code"], np.float32)
    header = f"{s.user.pid}, {row['phase']} story, dialogue {row['index'] + 1}"
    if row["phase"] != "evaluation":
        return _ask(s, journal, str(step), row, code, s.folder / row["face"], header), None
    base = np.asarray(row["baseline"]["code"], np.float32)
    faces = [
        (str(step), code, s.folder / row["face"]),
        (f"{step}-baseline", base, s.folder / row["baseline"]["face"]),
    ]
    blind = s.participant.name == "human"
    order = np.random.default_rng([s.user.seed, zlib.crc32(s.user.pid.encode()), step])
    if blind and order.random() < 0.5:
        faces.reverse()
    got: dict[str, Rating] = {}
    for k, (key, face_code, path) in enumerate(faces):
        shown = path
        if blind:  # a copy whose name does not say which actor made the face
            shown = s.folder / "blind" / f"{step + 1:02d}-face{k + 1}.png"
            shown.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, shown)
        title = f"{header}, face {k + 1} of 2" if blind else header
        got[key] = _ask(s, journal, key, row, face_code, shown, title)
    return got[str(step)], got[f"{step}-baseline"]


def rate_and_learn(
    s: Session, row: dict[str, Any], agent: DDPG, buffer: ReplayBuffer, journal: dict[str, Any]
) -> None:
    """Rate the face (participant, annotators; the baseline too), then learn from the rating."""
    t = time.perf_counter()
    code = np.asarray(row["code"], np.float32)
    shown = s.oracle.judge(row["portrayed"], code)[2]
    rating, base_rating = _participant_ratings(s, row, journal)
    panel = s.annotators.rate(
        s.oracle, row["expressed"], shown, s.user.pid, row["phase"], row["index"]
    )
    row.update(
        shown=shown,
        reward=rating.reward if row["phase"] == "training" else None,
        participant_rating=rating.appropriate,
        participant_answer=rating.answer,
        annotator_ratings=panel,
        annotator_mean=float(np.mean(panel)),
    )
    if base_rating is not None:
        base = np.asarray(row["baseline"]["code"], np.float32)
        base_shown = s.oracle.judge(row["portrayed"], base)[2]
        votes = s.annotators.rate(
            s.oracle, row["expressed"], base_shown, s.user.pid, "baseline", row["index"]
        )
        row["baseline"].update(
            shown=base_shown,
            participant_rating=base_rating.appropriate,
            participant_answer=base_rating.answer,
            annotator_mean=float(np.mean(votes)),
        )
    else:
        row["baseline"] = None
    row["seconds"]["reward"] = time.perf_counter() - t
    t = time.perf_counter()
    if row["phase"] == "training" and rating.reward is not None:
        buffer.add(row["mood"], code, rating.reward)
        for _ in range(s.learner.updates_per_dialogue):
            agent.update(buffer.sample(s.learner.batch_size, agent.sample_rng))
    row["seconds"]["learn"] = time.perf_counter() - t
