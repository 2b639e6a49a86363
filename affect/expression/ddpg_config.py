"""The DDPG agent's hyper-parameters (:class:`DDPGConfig`), checked when it is made.

The architecture fields follow the paper (section II-C, Fig. 5); the others are the choices
documented in :mod:`affect.expression.ddpg` and measured in ``benchmarks/bench_expression.py``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from affect.expression.policies import ACTIVATIONS

__all__ = ["DDPGConfig"]


@dataclass(frozen=True)
class DDPGConfig:
    """Hyper-parameters of the agent; the architecture fields follow the paper."""

    branch_units: int = 50
    """Units of each of the actor's three dense layers (paper: 50)."""
    critic_units: int = 50
    """Units of the critic's mood and action dense layers (paper: 50 each)."""
    critic_joint_units: int = 10
    """Units of the critic's dense layer after the concatenation (paper: 10)."""
    activation: str = "silu"
    """Hidden activation of both networks: ``"silu"``, ``"elu"``, ``"tanh"`` or ``"relu"``."""
    gamma: float = 0.0
    """Discount; 0 because every expression is a terminal state (paper)."""
    tau: float = 0.05
    """Soft-update rate of the target networks."""
    actor_lr: float = 2.5e-4
    """Adam learning rate of the actor."""
    critic_lr: float = 1.5e-3
    """Adam learning rate of the critic."""
    preactivation_l2: float = 1e-3
    """Weight of the actor's penalty on its squared pre-tanh outputs (0: none)."""
    batch_size: int = 128
    """Minibatch size of one gradient update."""
    buffer_size: int = 100_000
    """Capacity of the replay buffer."""
    noise: str = "gaussian"
    """Exploration noise, ``"gaussian"`` or ``"ou"`` (Ornstein-Uhlenbeck)."""
    noise_sigma: float = 0.3
    """Initial scale of the exploration noise."""
    noise_sigma_final: float = 0.2
    """Scale of the exploration noise after ``noise_decay_episodes`` episodes."""
    noise_decay_episodes: int = 800
    """Episodes over which the noise scale decays linearly (0: constant)."""
    updates_per_episode: int = 8
    """Gradient updates after each episode (both networks and the targets)."""
    learning_starts: int = 32
    """Episodes stored before the first gradient update."""
    seed: int = 0
    """Seed of the weights, the exploration noise and the minibatches."""

    def __post_init__(self) -> None:
        positive = (
            "branch_units",
            "critic_units",
            "critic_joint_units",
            "batch_size",
            "buffer_size",
        )
        for name in positive:
            if int(getattr(self, name)) <= 0:
                raise ValueError(f"DDPGConfig.{name} must be positive, got {getattr(self, name)}")
        if not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"DDPGConfig.gamma must be in [0, 1), got {self.gamma}")
        if not 0.0 < self.tau <= 1.0:
            raise ValueError(f"DDPGConfig.tau must be in (0, 1], got {self.tau}")
        if self.activation not in ACTIVATIONS:
            raise ValueError(
                f"DDPGConfig.activation must be one of {', '.join(ACTIVATIONS)}, "
                f"got {self.activation!r}"
            )
        if self.noise not in ("gaussian", "ou"):
            raise ValueError(f"DDPGConfig.noise must be 'gaussian' or 'ou', got {self.noise!r}")
        if min(self.updates_per_episode, self.learning_starts, self.noise_decay_episodes) < 0:
            raise ValueError("DDPGConfig counts (updates, learning starts, decay) must be >= 0")

    def to_dict(self) -> dict[str, Any]:
        """The config as plain JSON types."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any], *, where: str = "config") -> DDPGConfig:
        """Build a config from :meth:`to_dict`'s output, naming unknown fields."""
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"{where}: unknown DDPG config fields {', '.join(unknown)}")
        return cls(**d)
