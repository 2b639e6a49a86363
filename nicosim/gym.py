"""Gymnasium adapter of the NICO head tasks, registered as ``nicosim/Express-v0``.

```python
import gymnasium as gym
import nicosim.gym  # registers the environments

env = gym.make("nicosim/Express-v0", render_mode="rgb_array")
obs, info = env.reset(seed=0)  # obs: the mood, 5 float32 fractions
obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
```

Each episode is one expression: ``terminated`` is True after the first step. ``reset(seed=)``
re-seeds the task's random state, so equal seeds give equal moods. ``render()`` returns the
front-camera image of the face. Keyword arguments of ``gym.make`` other than ``render_mode``,
``render_width`` and ``render_height`` go to :class:`nicosim.tasks.nico_head.ExpressTask`.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from affect.emotions import NUM_EMOTIONS
from affect.expression.layout import CODE_SIZE
from nicosim import tasks
from nicosim.errors import InvalidInput

__all__ = ["ENV_ID", "ExpressEnv"]

ENV_ID = "nicosim/Express-v0"


class ExpressEnv(gymnasium.Env[npt.NDArray[np.float32], npt.NDArray[np.float32]]):
    """The ``nico_head/express`` dm_control task as a Gymnasium environment.

    Args:
        render_mode: None or ``"rgb_array"`` (the front camera).
        render_width: width of rendered frames.
        render_height: height of rendered frames.
        **task_kwargs: keyword arguments of the task (moods, reward, clip_actions, ...).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}  # noqa: RUF012 - Gymnasium's

    def __init__(
        self,
        render_mode: str | None = None,
        render_width: int = 320,
        render_height: int = 240,
        **task_kwargs: Any,
    ) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise InvalidInput(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.render_size = (render_width, render_height)
        task_kwargs.setdefault("random", 0)
        self._env = tasks.load("nico_head", "express", task_kwargs=task_kwargs)
        self.observation_space = spaces.Box(0.0, 1.0, (NUM_EMOTIONS,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (CODE_SIZE,), np.float32)
        self._mood: npt.NDArray[np.float32] | None = None

    @property
    def dm_env(self) -> Any:
        """The wrapped ``dm_control.rl.control.Environment``."""
        return self._env

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[npt.NDArray[np.float32], dict[str, Any]]:
        """Start an episode: draw a mood (re-seeding the task when ``seed`` is given)."""
        super().reset(seed=seed)
        if seed is not None:
            self._env.task.random.seed(seed)
        ts = self._env.reset()
        self._mood = ts.observation["mood"].astype(np.float32)
        return self._mood.copy(), {}

    def step(
        self, action: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Show the expression; the episode ends (terminated) with its reward."""
        if self._mood is None:
            raise RuntimeError("call reset() before step()")
        ts = self._env.step(np.asarray(action, dtype=np.float32))
        mood = ts.observation["mood"].astype(np.float32)
        info = {"expression": self._env.physics.expression()}
        return mood, float(ts.reward), True, False, info

    def render(self) -> npt.NDArray[np.uint8] | None:
        """The front-camera image of the face (``render_mode="rgb_array"``), else None."""
        if self.render_mode != "rgb_array":
            return None
        width, height = self.render_size
        return self._env.physics.face_pixels("front", width, height)

    def close(self) -> None:
        """Free the renderer."""
        self._env.physics.close_head()


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="nicosim.gym:ExpressEnv")
