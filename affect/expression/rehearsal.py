"""Rehearsal: online learning from a few ratings that keeps what pre-training taught the critic.

NICO's actor and critic are pre-trained on the scripted reward (thousands of moods and faces);
online, a participant rates about twenty faces. Trained on an online buffer of those ratings
alone, the critic is refitted to a handful of points and forgets the rest: over the study's
participants, the correlation of its Q-values with the scripted reward on the pre-trained
actor's neighbourhood fell from 0.75 to 0.20 after the training story, and the actor, following
it, moved every mood's face (not just the rated ones) and lost appropriateness
(``benchmarks/bench_learner.py``). That is catastrophic forgetting, and the standard remedy is
rehearsal: keep replaying the old experience beside the new.

The pre-training's buffer is not kept in the checkpoint, so the rehearsal is made afresh, the
same way pre-training made its experience: moods like the mood GWR makes
(:func:`affect.expression.moods.plausible_moods`), the pre-trained actor's face for each plus
its exploration noise (the config's final ``noise_sigma``), clipped, each scored by the scripted
reward. Each online minibatch then takes a fixed share from the participant's ratings and the
rest from the rehearsal (the symmetric sampling of Ball et al., 2023, "Efficient Online
Reinforcement Learning with Offline Data", with half and half), so the ratings are heard however
few they are, and the critic still knows faces it was never shown online.

The rehearsal is a function of the pre-trained checkpoint and a seed, so a resumed session
rebuilds the same one and stores nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from affect.expression.ddpg import DDPG
from affect.expression.layout import CODE_SIZE
from affect.expression.moods import plausible_moods
from affect.expression.replay_buffer import Batch, ReplayBuffer
from affect.expression.rewards import SymmetryReward

__all__ = ["Rehearsal", "mixed_batch"]

_FIELDS = ("moods", "actions", "rewards", "next_moods", "dones")


@dataclass(frozen=True)
class Rehearsal:
    """The pre-training's kind of experience, replayed during online learning.

    Attributes:
        buffer: the transitions (mood, face, scripted reward), terminal like every expression.
    """

    buffer: ReplayBuffer

    @classmethod
    def of(cls, pretrained: DDPG, size: int, rng: np.random.Generator) -> Rehearsal:
        """``size`` transitions of the ``pretrained`` agent (use the pre-trained checkpoint
        itself, not an agent that has since learnt online), drawn from ``rng``.

        Raises:
            ValueError: ``size`` < 1.
        """
        if size < 1:
            raise ValueError(f"rehearsal size = {size!r}: expected at least 1")
        moods = plausible_moods(size, rng).astype(np.float32)
        sigma = pretrained.config.noise_sigma_final
        noise = sigma * rng.standard_normal((size, CODE_SIZE))
        faces = np.clip(pretrained.act_batch(moods) + noise, -1.0, 1.0).astype(np.float32)
        rewards = SymmetryReward().batch(moods, faces)
        buffer = ReplayBuffer(size)
        for mood, face, reward in zip(moods, faces, rewards, strict=True):
            buffer.add(mood, face, float(reward))
        return cls(buffer)


def mixed_batch(
    rated: ReplayBuffer,
    rehearsal: Rehearsal | None,
    batch_size: int,
    rated_fraction: float,
    rng: np.random.Generator,
) -> Batch:
    """A minibatch of ``round(batch_size * rated_fraction)`` ratings and the rest rehearsal
    (all ratings without a rehearsal), each part drawn uniformly with replacement.

    Raises:
        ValueError: an empty ``rated`` buffer, or a fraction outside [0, 1].
    """
    if not 0.0 <= rated_fraction <= 1.0:
        raise ValueError(f"rated_fraction = {rated_fraction!r}: expected a value in [0, 1]")
    if rehearsal is None:
        return rated.sample(batch_size, rng)
    k = round(batch_size * rated_fraction)
    if len(rated) == 0:
        raise ValueError("cannot sample from an empty replay buffer")
    parts = [rated.sample(k, rng), rehearsal.buffer.sample(batch_size - k, rng)]
    return Batch(*(np.concatenate([getattr(p, f) for p in parts]) for f in _FIELDS))
