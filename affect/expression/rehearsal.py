"""Rehearsal: online learning from a few ratings that keeps what pre-training taught the critic.

NICO's actor and critic are pre-trained on the scripted reward (a thousand episodes of moods and
faces); online, a participant rates about twenty faces. Trained on an online buffer of those
ratings alone, the critic is refitted to a handful of points and forgets the rest: over the
20-participant study's moods, the correlation of its Q-values with the scripted reward on noisy
pre-trained faces fell from 0.75 to 0.22 after the training story, and the actor, following
it, moved every mood's face (not only the rated ones) and lost appropriateness
(``benchmarks/bench_learner.py``). That is catastrophic forgetting, and the standard remedy is
rehearsal: keep replaying the old experience beside the new.

The old experience is the pre-training's own: the replay buffer that ``nicosim train
expression`` saves beside the checkpoint (:data:`PRETRAINING_BUFFER`: its last interactions,
each a mood, the exploring actor's face and the scripted reward). Each online minibatch takes a
fixed share from the participant's ratings and the rest from it (the symmetric sampling of
Ball et al., 2023, "Efficient Online Reinforcement Learning with Offline Data", half and half),
so the ratings are heard however few they are, and the critic still knows the faces it was
never shown online. The pre-training buffer is only read, so a resumed session sees the same.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Final

import numpy as np

from affect.expression.replay_buffer import Batch, ReplayBuffer
from affect.io import SaveFileError

__all__ = ["PRETRAINING_BUFFER", "mixed_batch", "pretraining_experience"]

PRETRAINING_BUFFER: Final = "replay_buffer.npz"
"""The file beside a DDPG checkpoint that holds the replay buffer it was trained from."""

_FIELDS = ("moods", "actions", "rewards", "next_moods", "dones")


def pretraining_experience(checkpoint: str | os.PathLike[str]) -> ReplayBuffer:
    """The replay buffer the agent of ``checkpoint`` was pre-trained from (beside it).

    Raises:
        SaveFileError: no such buffer (naming it and what writes it), or a bad one.
    """
    path = Path(checkpoint).parent / PRETRAINING_BUFFER
    if not path.is_file():
        raise SaveFileError(
            f"{path}: no pre-training buffer beside {Path(checkpoint).name} (`nicosim train "
            "expression` writes one); rehearsal needs it, or learn from the ratings alone"
        )
    buffer = ReplayBuffer.load(path)
    if len(buffer) == 0:
        raise SaveFileError(f"{path}: the pre-training buffer is empty")
    return buffer


def mixed_batch(
    rated: ReplayBuffer,
    rehearsal: ReplayBuffer | None,
    batch_size: int,
    rated_fraction: float,
    rng: np.random.Generator,
) -> Batch:
    """A minibatch of ``round(batch_size * rated_fraction)`` ratings and the rest from the
    ``rehearsal`` (all ratings without one), each part drawn uniformly with replacement.

    Raises:
        ValueError: an empty ``rated`` buffer, or a fraction outside [0, 1].
    """
    if not 0.0 <= rated_fraction <= 1.0:
        raise ValueError(f"rated_fraction = {rated_fraction!r}: expected a value in [0, 1]")
    if len(rated) == 0:
        raise ValueError("cannot sample from an empty replay buffer")
    if rehearsal is None:
        return rated.sample(batch_size, rng)
    k = round(batch_size * rated_fraction)
    parts = [rated.sample(k, rng), rehearsal.sample(batch_size - k, rng)]
    return Batch(*(np.concatenate([getattr(p, f) for p in parts]) for f in _FIELDS))
