"""Exploration noise for the DDPG actor (the split of stable-baselines3's ``common/noise.py``).

Each expression is its own one-step episode, so temporally correlated noise has nothing to
correlate with: Gaussian noise is the default. Ornstein-Uhlenbeck noise (the DDPG paper's) is
kept for tasks with longer episodes. Both draw from a ``numpy.random.Generator`` and can decay
their scale linearly, which lets early episodes explore widely and later ones refine.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from affect.types import FloatArray

__all__ = ["ActionNoise", "GaussianNoise", "OrnsteinUhlenbeckNoise", "make_noise"]


class ActionNoise(Protocol):
    """Additive exploration noise: ``noise()`` draws one vector; ``reset()`` starts an episode."""

    def __call__(self) -> FloatArray:
        """Draw the noise for one action."""
        ...

    def reset(self) -> None:
        """Forget any state carried between steps (called at every episode start)."""
        ...

    def get_state(self) -> dict[str, Any]:
        """Everything needed to continue the same noise sequence (JSON-serialisable)."""
        ...

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state`."""
        ...


class _Decaying:
    """Scale ``sigma`` decaying linearly to ``sigma_final`` over ``decay_steps`` draws."""

    def __init__(
        self,
        size: int,
        sigma: float,
        rng: np.random.Generator,
        sigma_final: float | None = None,
        decay_steps: int = 0,
    ) -> None:
        if size <= 0 or not sigma >= 0 or decay_steps < 0:
            raise ValueError(f"bad noise settings: size={size} sigma={sigma} decay={decay_steps}")
        self.size = size
        self.sigma0 = float(sigma)
        self.sigma1 = float(sigma if sigma_final is None else sigma_final)
        self.decay_steps = int(decay_steps)
        self.rng = rng
        self.draws = 0

    @property
    def sigma(self) -> float:
        """The current scale."""
        if self.decay_steps == 0:  # no decay: sigma_final is not used
            return self.sigma0
        frac = min(1.0, self.draws / self.decay_steps)
        return self.sigma0 + frac * (self.sigma1 - self.sigma0)

    def get_state(self) -> dict[str, Any]:
        return {"draws": self.draws, "rng": self.rng.bit_generator.state}

    def set_state(self, state: dict[str, Any]) -> None:
        self.draws = int(state["draws"])
        self.rng.bit_generator.state = state["rng"]


class GaussianNoise(_Decaying):
    """Independent normal noise N(0, sigma^2) on every action dimension."""

    def __call__(self) -> FloatArray:
        out = self.rng.normal(0.0, self.sigma, self.size).astype(np.float32)
        self.draws += 1
        return out

    def reset(self) -> None:
        """Gaussian noise has no state between steps."""


class OrnsteinUhlenbeckNoise(_Decaying):
    """Ornstein-Uhlenbeck process x += theta (mu - x) dt + sigma sqrt(dt) N(0, 1)."""

    def __init__(
        self,
        size: int,
        sigma: float,
        rng: np.random.Generator,
        sigma_final: float | None = None,
        decay_steps: int = 0,
        theta: float = 0.15,
        dt: float = 1e-2,
    ) -> None:
        super().__init__(size, sigma, rng, sigma_final, decay_steps)
        self.theta = theta
        self.dt = dt
        self.x = np.zeros(size)

    def __call__(self) -> FloatArray:
        dw = self.rng.standard_normal(self.size) * np.sqrt(self.dt)
        self.x = self.x - self.theta * self.x * self.dt + self.sigma * dw
        self.draws += 1
        return self.x.astype(np.float32)

    def reset(self) -> None:
        """Restart the process at zero."""
        self.x = np.zeros(self.size)

    def get_state(self) -> dict[str, Any]:
        return {**super().get_state(), "x": self.x.tolist()}

    def set_state(self, state: dict[str, Any]) -> None:
        super().set_state(state)
        self.x = np.asarray(state["x"], dtype=np.float64)


def make_noise(
    kind: str,
    size: int,
    sigma: float,
    rng: np.random.Generator,
    sigma_final: float | None = None,
    decay_steps: int = 0,
) -> GaussianNoise | OrnsteinUhlenbeckNoise:
    """Build the noise named ``"gaussian"`` or ``"ou"``."""
    if kind == "gaussian":
        return GaussianNoise(size, sigma, rng, sigma_final, decay_steps)
    if kind == "ou":
        return OrnsteinUhlenbeckNoise(size, sigma, rng, sigma_final, decay_steps)
    raise ValueError(f"unknown noise kind {kind!r}; expected 'gaussian' or 'ou'")
