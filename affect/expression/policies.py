"""The actor and critic networks of the expression DDPG (paper section II-C, Fig. 5).

Actor: the 5-d mood feeds three separate dense layers of 50 units (left brow, right brow,
mouth), each to its own tanh output layer (4, 4 and 8 parameters), concatenated into the
16-parameter code. Critic: the mood and the code each through a dense layer of 50 units,
concatenated, a dense layer of 10, one Q output. The algorithm that trains them (targets,
optimiser, updates, checkpoints) is :mod:`affect.expression.ddpg`; the split follows
stable-baselines3's ``policies`` / algorithm modules.

Hidden units default to SiLU and output layers start near zero; :mod:`affect.expression.ddpg`
documents why (measured choices the paper leaves open).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Final, cast

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from affect.emotions import NUM_EMOTIONS
from affect.expression.layout import CODE_SIZE, PARAMS, wavelet_slice

__all__ = ["ACTIVATIONS", "BRANCHES", "Actor", "Critic"]

BRANCHES: Final[tuple[tuple[str, tuple[str, ...]], ...]] = (
    ("left_brow", ("left_brow",)),
    ("right_brow", ("right_brow",)),
    ("mouth", ("upper_lip", "lower_lip")),
)
"""The actor's branches and the wavelets each one outputs (the paper's three output layers)."""


ACTIVATIONS: Final[dict[str, Callable[[torch.Tensor], torch.Tensor]]] = {
    "silu": F.silu,
    "elu": F.elu,
    "tanh": torch.tanh,
    "relu": F.relu,
}
"""Hidden activations; the paper names none (see ``DDPGConfig.activation``)."""


def _small_init(layer: nn.Linear, bound: float = 3e-3) -> nn.Linear:
    # As in the DDPG paper (Lillicrap et al. 2016): output layers start near zero, so the
    # tanh starts in its linear range and the first Q estimates are unbiased.
    nn.init.uniform_(layer.weight, -bound, bound)
    nn.init.uniform_(layer.bias, -bound, bound)
    return layer


class Actor(nn.Module):
    """mood -> three separate Dense(units) branches -> tanh outputs -> the 16-parameter code.

    Each branch (left brow, right brow, mouth) has its own hidden layer and output layer. For
    speed the three are evaluated as one matrix product each: the hidden weights stacked, the
    output weights as a block-diagonal matrix, which keeps the branches exactly separate.
    """

    _perm: torch.Tensor

    def __init__(
        self, units: int = 50, state_dim: int = NUM_EMOTIONS, activation: str = "silu"
    ) -> None:
        super().__init__()
        self.act = ACTIVATIONS[activation]
        self.hidden = nn.ModuleDict()
        self.out = nn.ModuleDict()
        order: list[int] = []
        for name, wavelets in BRANCHES:
            self.hidden[name] = nn.Linear(state_dim, units)
            self.out[name] = _small_init(nn.Linear(units, len(wavelets) * len(PARAMS)))
            for w in wavelets:
                order.extend(range(CODE_SIZE)[wavelet_slice(w)])
        if sorted(order) != list(range(CODE_SIZE)):
            raise AssertionError("actor branches must cover the code exactly once")
        # Branch outputs, concatenated, hold code entries `order`; this permutation undoes it.
        self.register_buffer("_perm", torch.tensor(np.argsort(order)), persistent=False)
        self._identity = order == list(range(CODE_SIZE))

    def preactivations(self, mood: torch.Tensor) -> torch.Tensor:
        """The output layers' values before the tanh, in code order, for a (B, 5) batch."""
        hidden, out = self.layers()
        w1 = torch.cat([layer.weight for layer in hidden])
        h = self.act(F.linear(mood, w1, torch.cat([layer.bias for layer in hidden])))
        w2 = torch.block_diag(*[layer.weight for layer in out])
        z = F.linear(h, w2, torch.cat([layer.bias for layer in out]))
        return z if self._identity else z.index_select(-1, self._perm)

    def layers(self) -> tuple[list[nn.Linear], list[nn.Linear]]:
        """The branches' hidden and output layers, in :data:`BRANCHES` order."""
        hidden = [cast(nn.Linear, m) for m in self.hidden.values()]
        return hidden, [cast(nn.Linear, m) for m in self.out.values()]

    @property
    def identity_order(self) -> bool:
        """Whether the branches' outputs, concatenated, are already in code order."""
        return self._identity

    @property
    def code_order(self) -> torch.Tensor:
        """Indices that put the concatenated branch outputs in code order."""
        return self._perm

    def forward(self, mood: torch.Tensor) -> torch.Tensor:
        """Codes in [-1, 1] for a (B, 5) batch of moods."""
        return torch.tanh(self.preactivations(mood))


class Critic(nn.Module):
    """(mood, code) -> Q: Dense(units) on each, concatenated, Dense(joint), one output."""

    def __init__(
        self,
        units: int = 50,
        joint_units: int = 10,
        state_dim: int = NUM_EMOTIONS,
        activation: str = "silu",
    ) -> None:
        super().__init__()
        self.act = ACTIVATIONS[activation]
        self.mood = nn.Linear(state_dim, units)
        self.action = nn.Linear(CODE_SIZE, units)
        self.joint = nn.Linear(2 * units, joint_units)
        self.q = _small_init(nn.Linear(joint_units, 1))

    def mood_features(self, mood: torch.Tensor) -> torch.Tensor:
        """The mood branch's output (shared by the two passes of an update)."""
        return self.act(self.mood(mood))

    def q_from_features(
        self, mood_features: torch.Tensor, action: torch.Tensor, frozen: bool = False
    ) -> torch.Tensor:
        """Q-values from the mood features; with ``frozen`` no gradient reaches the weights.

        The frozen pass lets the actor's loss share one backward pass with the critic's: the
        gradient flows through the critic into the action but leaves the critic untouched.
        """

        def lin(layer: nn.Linear, x: torch.Tensor) -> torch.Tensor:
            if frozen:
                return F.linear(x, layer.weight.detach(), layer.bias.detach())
            return F.linear(x, layer.weight, layer.bias)

        h = torch.cat([mood_features, self.act(lin(self.action, action))], dim=-1)
        return lin(self.q, self.act(lin(self.joint, h))).squeeze(-1)

    def forward(self, mood: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Q-values, shape (B,)."""
        return self.q_from_features(self.mood_features(mood), action)
