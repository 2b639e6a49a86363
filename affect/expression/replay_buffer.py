"""A fixed-capacity replay buffer of (mood, expression, reward) interactions.

Every expression is a terminal state (the paper's discount is 0), so a transition needs no next
state: the buffer stores the mood, the code shown and the reward it earned, plus a ``done`` flag
and the next mood for tasks with longer episodes. It is a ring: once full, the oldest
interaction is overwritten. Saved files are ``.npz`` (format ``affect.expression.replay_buffer``,
version 1), written atomically and read without pickle, so a person's ratings survive any crash.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from affect.emotions import NUM_EMOTIONS
from affect.expression.layout import CODE_SIZE
from affect.io import SaveFileError, load_npz, save_npz
from affect.types import FloatArray

__all__ = ["BUFFER_FORMAT", "BUFFER_VERSION", "Batch", "ReplayBuffer"]

BUFFER_FORMAT: Final = "nicosim.replay_buffer"
BUFFER_VERSION: Final = 1


@dataclass(frozen=True)
class Batch:
    """A sample of transitions as float32 arrays (rewards and dones of shape (B,))."""

    moods: FloatArray
    actions: FloatArray
    rewards: FloatArray
    next_moods: FloatArray
    dones: FloatArray


class ReplayBuffer:
    """Ring buffer of interactions.

    Args:
        capacity: the most interactions kept.
        state_dim: length of a mood (5).
        action_dim: length of an expression code (16).
    """

    def __init__(
        self, capacity: int, state_dim: int = NUM_EMOTIONS, action_dim: int = CODE_SIZE
    ) -> None:
        if capacity <= 0:
            raise ValueError(f"replay buffer capacity must be positive, got {capacity}")
        self.capacity = int(capacity)
        self.moods = np.zeros((capacity, state_dim), dtype=np.float32)
        self.actions = np.zeros((capacity, action_dim), dtype=np.float32)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.next_moods = np.zeros((capacity, state_dim), dtype=np.float32)
        self.dones = np.ones(capacity, dtype=np.float32)
        self.pos = 0
        self.size = 0
        self.total_added = 0

    def __len__(self) -> int:
        return self.size

    def add(
        self,
        mood: npt.ArrayLike,
        action: npt.ArrayLike,
        reward: float,
        next_mood: npt.ArrayLike | None = None,
        done: bool = True,
    ) -> None:
        """Store one interaction (``next_mood`` defaults to ``mood``, ``done`` to True).

        Raises:
            ValueError: wrong shapes or non-finite values; nothing is stored then.
        """
        m = np.asarray(mood, dtype=np.float32)
        a = np.asarray(action, dtype=np.float32)
        n = m if next_mood is None else np.asarray(next_mood, dtype=np.float32)
        r = float(reward)
        if m.shape != self.moods.shape[1:] or n.shape != m.shape:
            raise ValueError(f"mood must have shape {self.moods.shape[1:]}, got {m.shape}")
        if a.shape != self.actions.shape[1:]:
            raise ValueError(f"action must have shape {self.actions.shape[1:]}, got {a.shape}")
        if not (np.isfinite(m).all() and np.isfinite(a).all() and np.isfinite(n).all()):
            raise ValueError("mood and action must be finite")
        if not np.isfinite(r):
            raise ValueError(f"reward must be finite, got {r!r} (a skipped rating is not stored)")
        i = self.pos
        self.moods[i], self.actions[i], self.rewards[i] = m, a, r
        self.next_moods[i], self.dones[i] = n, float(done)
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)
        self.total_added += 1

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """Draw ``batch_size`` stored interactions uniformly, with replacement."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        return Batch(
            self.moods[idx],
            self.actions[idx],
            self.rewards[idx],
            self.next_moods[idx],
            self.dones[idx],
        )

    def _ordered(self) -> np.ndarray:
        """Indices of the stored interactions, oldest first."""
        if self.size < self.capacity:
            return np.arange(self.size)
        return (np.arange(self.capacity) + self.pos) % self.capacity

    def save(self, path: str | os.PathLike[str]) -> None:
        """Atomically write the stored interactions (oldest first) to ``path`` (.npz)."""
        idx = self._ordered()
        save_npz(
            path,
            BUFFER_FORMAT,
            BUFFER_VERSION,
            {
                "capacity": np.int64(self.capacity),
                "total_added": np.int64(self.total_added),
                "moods": self.moods[idx],
                "actions": self.actions[idx],
                "rewards": self.rewards[idx],
                "next_moods": self.next_moods[idx],
                "dones": self.dones[idx],
            },
        )

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ReplayBuffer:
        """Read a buffer written by :meth:`save`.

        Raises:
            SaveFileError: missing, truncated, foreign or inconsistent file (named).
        """
        data = load_npz(path, BUFFER_FORMAT, BUFFER_VERSION)
        keys = ("capacity", "total_added", "moods", "actions", "rewards", "next_moods", "dones")
        missing = [k for k in keys if k not in data]
        if missing:
            raise SaveFileError(f"{path}: replay buffer lacks {', '.join(missing)}")
        n = len(data["rewards"])
        capacity = int(data["capacity"])
        shapes_ok = (
            capacity > 0
            and n <= capacity
            and data["moods"].ndim == 2
            and data["actions"].ndim == 2
            and data["next_moods"].shape == data["moods"].shape
            and all(len(data[k]) == n for k in keys[2:])
        )
        finite = all(np.isfinite(data[k]).all() for k in keys[2:])
        if not (shapes_ok and finite):
            raise SaveFileError(f"{path}: replay buffer arrays are inconsistent or non-finite")
        buf = cls(capacity, data["moods"].shape[1], data["actions"].shape[1])
        for k in keys[2:]:
            getattr(buf, k)[:n] = data[k]
        buf.size, buf.pos = n, n % capacity
        buf.total_added = int(data["total_added"])
        return buf
