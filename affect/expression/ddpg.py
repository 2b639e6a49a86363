"""DDPG for expression generation, as the paper specifies (section II-C, Fig. 5).

The algorithm: agent, update, save/load. Its config is in :mod:`affect.expression.ddpg_config`
and the actor and critic networks in :mod:`affect.expression.policies` (both re-exported here,
as stable-baselines3 splits them), the losses' gradients in :mod:`affect.expression.losses` and
the optimiser step in :mod:`affect.expression.fused_adam` (both written for speed on these tiny
networks). Target networks track both by soft updates. Every expression is a terminal state,
so the discount is 0 and the critic's target is the reward itself; the target networks are
still kept and updated, as in the paper, and enter the target whenever ``gamma > 0``.

Choices the paper leaves open, made and measured here (1000 episodes, normalised score on
held-out moods, see ``benchmarks/bench_expression.py``): hidden units are SiLU, because a ReLU
critic couples mood and action only at its kinks, and with the paper's 10-unit joint layer it
could not represent where the best face lies for a given mood (score about 0.5 with ReLU, about
0.9 with SiLU); output layers start near zero (as in Lillicrap et al.) and a small penalty on
the actor's pre-tanh values keeps the tanh out of saturation, where a wrong early step would
otherwise freeze a parameter at -1 or 1; exploration noise decays from 0.3 to 0.2 and stays
there, so the critic keeps seeing the neighbourhood of the actor's faces.

Seeded and deterministic on CPU: weights are initialised from the config's seed (without
touching torch's global generator) and exploration and minibatches draw from numpy
generators spawned from it. Checkpoints hold the weights, the optimisers, the counters and the
random states, so a resumed run continues exactly as an uninterrupted one.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import os
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt
import torch

from affect.expression.ddpg_config import DDPGConfig
from affect.expression.fused_adam import FusedAdamStep
from affect.expression.layout import CODE_SIZE
from affect.expression.losses import losses_and_grads
from affect.expression.noise import make_noise
from affect.expression.policies import BRANCHES, Actor, Critic
from affect.expression.replay_buffer import Batch, ReplayBuffer
from affect.io import SaveFileError, atomic_write, load_torch, same_format
from affect.types import FloatArray

__all__ = [
    "BRANCHES",
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_VERSION",
    "DDPG",
    "Actor",
    "Critic",
    "DDPGConfig",
]

CHECKPOINT_FORMAT: Final = "nicosim.ddpg"
CHECKPOINT_VERSION: Final = 1


class DDPG:
    """The agent: actor, critic, their targets and optimisers, exploration noise.

    Args:
        config: hyper-parameters; defaults to :class:`DDPGConfig`'s.
    """

    def __init__(self, config: DDPGConfig | None = None) -> None:
        self.config = c = config or DDPGConfig()
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(c.seed)
            self.actor = Actor(c.branch_units, activation=c.activation)
            self.critic = Critic(c.critic_units, c.critic_joint_units, activation=c.activation)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        for p in (*self.actor_target.parameters(), *self.critic_target.parameters()):
            p.requires_grad_(False)
        # One optimiser, two learning rates: both networks step together (fused Adam is one
        # kernel for all tensors, far cheaper than a Python loop over these small layers).
        self.optimizer = torch.optim.Adam(
            [
                {"params": list(self.actor.parameters()), "lr": c.actor_lr},
                {"params": list(self.critic.parameters()), "lr": c.critic_lr},
            ],
            fused=True,
        )
        self._adam_step = FusedAdamStep(self.optimizer)
        noise_seq, sample_seq = np.random.SeedSequence(c.seed).spawn(2)
        self.noise = make_noise(
            c.noise,
            CODE_SIZE,
            c.noise_sigma,
            np.random.default_rng(noise_seq),
            c.noise_sigma_final,
            c.noise_decay_episodes,
        )
        self.sample_rng = np.random.default_rng(sample_seq)
        self.episodes = 0
        self.updates = 0
        self._online: list[torch.Tensor] = [*self.actor.parameters(), *self.critic.parameters()]
        self._target: list[torch.Tensor] = [
            *self.actor_target.parameters(),
            *self.critic_target.parameters(),
        ]

    # -- acting ---------------------------------------------------------------------------
    @torch.no_grad()
    def act_batch(self, moods: npt.ArrayLike) -> FloatArray:
        """The actor's codes for a (N, 5) batch of moods, without noise."""
        x = torch.as_tensor(np.asarray(moods, dtype=np.float32))
        return self.actor(x).numpy()

    def act(self, mood: npt.ArrayLike, explore: bool = False) -> FloatArray:
        """The code for one mood; with ``explore``, plus exploration noise, clipped to [-1, 1]."""
        code = self.act_batch(np.asarray(mood, dtype=np.float32)[None])[0]
        if explore:
            code = np.clip(code + self.noise(), -1.0, 1.0).astype(np.float32)
        return code

    @torch.no_grad()
    def q_values(self, moods: npt.ArrayLike, codes: npt.ArrayLike) -> FloatArray:
        """The critic's Q-values for N (mood, code) pairs."""
        m = torch.as_tensor(np.asarray(moods, dtype=np.float32))
        return self.critic(m, torch.as_tensor(np.asarray(codes, dtype=np.float32))).numpy()

    # -- learning -------------------------------------------------------------------------
    def update(self, batch: Batch) -> tuple[float, float]:
        """One gradient step of critic and actor, then a soft update of the targets.

        As the paper describes it: the gradients of both networks are computed (the actor's
        through the critic as it is before this step), both are updated, then the targets.

        Returns:
            (critic loss, actor loss) before the step.
        """
        m = torch.from_numpy(batch.moods)
        a = torch.from_numpy(batch.actions)
        target = torch.from_numpy(batch.rewards)
        if self.config.gamma > 0:  # with gamma = 0 every expression is terminal: target = r
            with torch.no_grad():
                nxt = torch.from_numpy(batch.next_moods)
                q_next = self.critic_target(nxt, self.actor_target(nxt))
                target = target + self.config.gamma * (1 - torch.from_numpy(batch.dones)) * q_next
        # Critic loss: mean (Q(m, a) - target)^2. Actor loss: -Q(m, actor(m)) through the
        # critic as it is (no gradient reaches the critic), plus the pre-tanh penalty that keeps
        # the tanh out of saturation. The two share no parameters; their gradients are written
        # out in `losses` (an autograd graph costs more than these tiny networks' arithmetic)
        # and every parameter's .grad is overwritten, so no zero_grad is needed.
        c = self.config
        critic_loss, actor_loss = losses_and_grads(
            self.actor, self.critic, c.activation, m, a, target, c.preactivation_l2
        )
        self._adam_step.step()  # optimizer.step(), minus its per-step Python bookkeeping

        with torch.no_grad():
            torch._foreach_lerp_(self._target, self._online, self.config.tau)
        self.updates += 1
        return float(critic_loss), float(actor_loss)

    def end_episode(self, buffer: ReplayBuffer) -> tuple[float, float] | None:
        """Count one episode and run the configured updates on ``buffer``.

        Returns:
            The mean (critic, actor) losses of the updates, or None before ``learning_starts``.
        """
        self.episodes += 1
        self.noise.reset()
        if len(buffer) < max(1, self.config.learning_starts) or not self.config.updates_per_episode:
            return None
        losses = [
            self.update(buffer.sample(self.config.batch_size, self.sample_rng))
            for _ in range(self.config.updates_per_episode)
        ]
        return float(np.mean([x[0] for x in losses])), float(np.mean([x[1] for x in losses]))

    # -- persistence ----------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        """Everything a checkpoint holds (tensors and plain types only)."""
        rng = {"noise": self.noise.get_state(), "sample": self.sample_rng.bit_generator.state}
        return {
            "format": CHECKPOINT_FORMAT,
            "version": CHECKPOINT_VERSION,
            "config": self.config.to_dict(),
            "actor": self.actor.state_dict(),
            "critic": self.critic.state_dict(),
            "actor_target": self.actor_target.state_dict(),
            "critic_target": self.critic_target.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "episodes": self.episodes,
            "updates": self.updates,
            "rng": json.dumps(rng),
        }

    def save(self, path: str | os.PathLike[str]) -> None:
        """Atomically write a checkpoint to ``path``."""
        with atomic_write(path) as fh:
            torch.save(self.state_dict(), fh)

    @classmethod
    def load(cls, path: str | os.PathLike[str], config: DDPGConfig | None = None) -> DDPG:
        """Read a checkpoint written by :meth:`save`.

        Args:
            path: the checkpoint.
            config: when given, the config the caller expects; a checkpoint trained with
                another one is refused, naming the fields that differ.

        Raises:
            SaveFileError: missing, truncated or foreign file, another version or config.
        """
        p = Path(path)
        if not p.is_file():
            raise SaveFileError(f"{p}: no such checkpoint")
        state = load_torch(
            p, "DDPG checkpoint", "the agent.pt that `nicosim train expression` writes"
        )
        if not isinstance(state, dict) or not same_format(state.get("format"), CHECKPOINT_FORMAT):
            raise SaveFileError(f"{p}: not a DDPG checkpoint (format {CHECKPOINT_FORMAT!r})")
        if state.get("version") != CHECKPOINT_VERSION:
            raise SaveFileError(
                f"{p}: DDPG checkpoint version {state.get('version')}, "
                f"this code reads version {CHECKPOINT_VERSION}"
            )
        try:
            saved = DDPGConfig.from_dict(dict(state["config"]), where=str(p))
        except (KeyError, TypeError, ValueError) as exc:
            raise SaveFileError(f"{p}: bad DDPG config in checkpoint ({exc})") from exc
        if config is not None and config != saved:
            diff = [
                f"{f.name}={getattr(saved, f.name)!r} (expected {getattr(config, f.name)!r})"
                for f in dataclasses.fields(DDPGConfig)
                if getattr(saved, f.name) != getattr(config, f.name)
            ]
            raise SaveFileError(f"{p}: checkpoint has another config: {', '.join(diff)}")
        agent = cls(saved)
        try:
            for name in ("actor", "critic", "actor_target", "critic_target"):
                getattr(agent, name).load_state_dict(state[name])
            agent.optimizer.load_state_dict(state["optimizer"])
            rng = json.loads(state["rng"])
            agent.noise.set_state(rng["noise"])
            agent.sample_rng.bit_generator.state = rng["sample"]
            agent.episodes, agent.updates = int(state["episodes"]), int(state["updates"])
        except (KeyError, RuntimeError, TypeError, ValueError) as exc:
            raise SaveFileError(f"{p}: DDPG checkpoint is incomplete or corrupt ({exc})") from exc
        return agent
