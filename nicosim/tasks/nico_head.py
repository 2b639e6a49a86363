"""The ``nico_head`` domain: expression learning on the simulated NICO head.

The state is the robot's mood (five affect fractions); the action is the 16-parameter wavelet
code, which lights the LED matrices; the reward says how well the face expresses the mood
(the scripted symmetry reward of :mod:`affect.expression.rewards` by default, or any reward
source: a callback or a person). Every expression is a terminal state: an episode is one step
and ends with discount 0, as in the paper.

Moods come from a mood source built when the task is: the paper's pre-training set of 1000 mood
vectors (from a file of moods saved by :func:`affect.expression.mood_vectors.save_moods`, e.g. by
the story replay, or else from the documented generator of plausible moods) mixed with 500
softmax-normal noise moods. Each episode draws one of them with the task's random state.
"""

from __future__ import annotations

import collections
import os
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from dm_control.rl import control
from dm_control.utils import containers
from dm_env import specs

from affect.emotions import NUM_EMOTIONS
from affect.expression.layout import CODE_SIZE, preset, validate_code
from affect.expression.mood_vectors import training_moods, validate_moods
from affect.expression.rewards import (
    CallbackReward,
    RatingStopped,
    RewardSource,
    RewardSourceError,
    ScriptedReward,
    check_reward,
)
from nicosim import paths
from nicosim.errors import InvalidInput
from nicosim.head import NicoHead
from nicosim.render import ensure_gl_backend

with warnings.catch_warnings():
    # Without MUJOCO_GL dm_control tries GLFW first when it is imported, which warns where
    # there is no display; nicosim chooses the back-end at the first render instead.
    warnings.filterwarnings("ignore", module="glfw")
    from dm_control import mujoco
    from dm_control.suite import base

__all__ = ["SUITE", "ExpressTask", "Physics", "express", "get_model_and_assets"]

SUITE = containers.TaggedTasks()

RewardSpec = str | RewardSource | Callable[[np.ndarray, np.ndarray], float | None]


def get_model_and_assets() -> tuple[str, dict[str, bytes]]:
    """The scene's MJCF text and its assets (as dm_control domains provide them)."""
    return paths.scene_xml().read_text(), {}


class Physics(mujoco.Physics):
    """Physics of the NICO head with accessors for the face and the mood it shows.

    The LEDs follow the code lazily: :meth:`set_expression` validates and stores the code, and
    the head rasterises it and rewrites the LED texture only when something looks at the face
    (:attr:`head`, :meth:`leds`, :meth:`face_pixels`, :meth:`render`). Without pixel
    observations nothing does, so a training step skips two rasterisations and texture writes
    (the reset's neutral face and the action's) that no one would see; whatever is observed is
    the same as with an eager update.
    """

    _head: NicoHead | None = None
    _mood: npt.NDArray[np.float32] | None = None
    _code: npt.NDArray[np.float32] | None = None
    _code_shown: bool = True

    @property
    def head(self) -> NicoHead:
        """The :class:`~nicosim.head.NicoHead` wrapping this physics, showing the current code.

        Made on first use; each access brings its LEDs up to date with :meth:`set_expression`.
        """
        if self._head is None:
            self._head = NicoHead(self)
        if not self._code_shown and self._code is not None:
            self._head.show_valid(self._code)
            self._code_shown = True
        return self._head

    def expression(self) -> npt.NDArray[np.float32]:
        """The 16-parameter code the LEDs show now (a copy)."""
        if self._code is None:
            return self.head.code
        return self._code.copy()

    def set_expression(self, code: npt.ArrayLike, clip: bool = False) -> None:
        """Show a code on the LEDs (validated; out-of-range values clipped if ``clip``).

        Raises:
            InvalidInput: wrong length, NaN, or (without ``clip``) values outside [-1, 1].
        """
        self.show_valid(validate_code(code, clip=clip))

    def show_valid(self, code: npt.NDArray[np.float32]) -> None:
        """:meth:`set_expression` for a code already validated (the task's action)."""
        self._code = code
        self._code_shown = False

    def leds(self) -> np.ndarray:
        """All LEDs as one flat boolean vector: left brow, right brow, mouth (row-major)."""
        face = self.head.leds
        return np.concatenate([face.left_brow.ravel(), face.right_brow.ravel(), face.mouth.ravel()])

    def render(self, *args: Any, **kwargs: Any) -> Any:
        """dm_control's render, with the LED texture showing the current code first."""
        if self._contexts is None:
            ensure_gl_backend()  # before dm_control makes its GL context
        if not self._code_shown:
            _ = self.head  # rasterises the pending code into the texture
        return super().render(*args, **kwargs)

    def close_head(self) -> None:
        """Free the head's renderers, if a head was ever made."""
        if self._head is not None:
            self._head.close()

    def mood(self) -> npt.NDArray[np.float32]:
        """The mood of the current episode (a copy); uniform before the first episode."""
        if self._mood is None:
            return np.full(NUM_EMOTIONS, 1.0 / NUM_EMOTIONS, dtype=np.float32)
        return self._mood.copy()

    def set_mood(self, mood: npt.ArrayLike) -> None:
        """Set the mood the face should express (validated affect vector)."""
        self._mood = validate_moods(np.asarray(mood)[None])[0]

    def face_pixels(self, camera: str = "front", width: int = 84, height: int = 84) -> np.ndarray:
        """An RGB image (height x width x 3, uint8) of the face from ``camera``."""
        return self.head.render(camera=camera, width=width, height=height)


def _reward_source(reward: RewardSpec) -> RewardSource:
    if isinstance(reward, str):
        if reward == "scripted":
            return ScriptedReward()
        raise InvalidInput(
            f"unknown reward {reward!r}: use 'scripted', a RewardSource or a callable(mood, code)"
        )
    if isinstance(reward, RewardSource):
        return reward
    if callable(reward):
        return CallbackReward(reward, name=getattr(reward, "__name__", "callback"))
    raise InvalidInput(f"reward must be 'scripted', a RewardSource or a callable, got {reward!r}")


class ExpressTask(base.Task):
    """Express the mood: one step per episode, reward from a reward source.

    Args:
        moods: the data moods, as a file from :func:`~affect.expression.mood_vectors.save_moods`,
            an (N, 5) array, or None for the plausible-mood generator.
        n_data: data moods in the mood pool (paper: 1000).
        n_noise: softmax-normal noise moods added to the pool (paper: 500).
        reward: ``"scripted"``, a :class:`~affect.expression.rewards.RewardSource`, or a
            callable ``(mood, code) -> reward in [0, 1] | None``. A skipped rating (None) gives
            the step a NaN reward, which agents must not learn from.
        pixels: also observe the face as ``pixels`` (uint8 image from ``camera``).
        camera: camera of the pixel observation.
        width: width of the pixel observation.
        height: height of the pixel observation.
        clip_actions: clip codes outside [-1, 1]; by default they are rejected with an error.
        random: seed or ``numpy.random.RandomState`` of the mood pool and the episode draws.
    """

    def __init__(
        self,
        moods: str | os.PathLike[str] | npt.ArrayLike | None = None,
        n_data: int = 1000,
        n_noise: int = 500,
        reward: RewardSpec = "scripted",
        pixels: bool = False,
        camera: str = "front",
        width: int = 84,
        height: int = 84,
        clip_actions: bool = False,
        random: int | np.random.RandomState | None = None,
    ) -> None:
        super().__init__(random=random)
        rng = np.random.default_rng(self.random.randint(2**31 - 1))
        try:
            if moods is None or isinstance(moods, str | os.PathLike):
                path = None if moods is None else Path(moods)
                self.mood_pool = training_moods(rng, n_data=n_data, n_noise=n_noise, path=path)
            else:
                data = validate_moods(moods, what="task moods")
                pick = rng.choice(len(data), size=n_data, replace=len(data) < n_data)
                self.mood_pool = training_moods(rng, n_data=0, n_noise=n_noise)
                self.mood_pool = np.concatenate([data[pick], self.mood_pool])
                self.mood_pool = self.mood_pool[rng.permutation(len(self.mood_pool))]
        except ValueError as exc:  # SaveFileError is a ValueError too
            raise InvalidInput(str(exc)) from None
        self.reward_source = _reward_source(reward)
        self.pixels = pixels
        self.camera, self.width, self.height = camera, width, height
        self.clip_actions = clip_actions
        self._reward: float | None = None
        self._done = False

    def action_spec(self, physics: Physics) -> specs.BoundedArray:
        """16 wavelet parameters in [-1, 1] (the layout of :mod:`affect.expression.layout`)."""
        return specs.BoundedArray(
            (CODE_SIZE,),
            np.float32,
            minimum=np.full(CODE_SIZE, -1.0, np.float32),
            maximum=np.full(CODE_SIZE, 1.0, np.float32),
            name="expression",
        )

    def initialize_episode(self, physics: Physics) -> None:
        """Draw this episode's mood; the face starts neutral."""
        physics.set_mood(self.mood_pool[self.random.randint(len(self.mood_pool))])
        physics.set_expression(preset("neutral"))
        self._reward, self._done = None, False

    def before_step(self, action: npt.ArrayLike, physics: Physics) -> None:
        """Light the LEDs with the action (validated; see ``clip_actions``)."""
        try:
            code = validate_code(action, clip=self.clip_actions, what="action")
        except InvalidInput as exc:
            raise InvalidInput(f"{exc} (the action spec is 16 values in [-1, 1])") from None
        physics.show_valid(code)  # validated once, here

    def after_step(self, physics: Physics) -> None:
        """Ask the reward source about the face now shown; the episode is over."""
        mood, code = physics.mood(), physics.expression()
        try:
            value = self.reward_source.rate(mood, code)
        except (RatingStopped, RewardSourceError, KeyboardInterrupt):
            raise
        except Exception as exc:
            name = getattr(self.reward_source, "name", type(self.reward_source).__name__)
            raise RewardSourceError(
                f"reward source {name!r} failed: {type(exc).__name__}: {exc}"
            ) from exc
        value = check_reward(value, getattr(self.reward_source, "name", "reward"))
        self._reward = float("nan") if value is None else value
        self._done = True

    def get_observation(self, physics: Physics) -> collections.OrderedDict[str, np.ndarray]:
        """``mood`` (5 float32 fractions, a fresh array) and, with ``pixels``, the face image.

        The observation spec is derived from this, as dm_control does, so that
        ``flat_observation`` works; moods are in [0, 1] and sum to 1.
        """
        obs: collections.OrderedDict[str, np.ndarray] = collections.OrderedDict()
        obs["mood"] = physics.mood()
        if self.pixels:
            obs["pixels"] = physics.face_pixels(self.camera, self.width, self.height)
        return obs

    def get_reward(self, physics: Physics) -> float:
        """The reward of the last step (0 before any step)."""
        return 0.0 if self._reward is None else self._reward

    def get_termination(self, physics: Physics) -> float | None:
        """Discount 0 after the single step: every expression is a terminal state."""
        return 0.0 if self._done else None


@SUITE.add("benchmarking")
def express(
    time_limit: float = float("inf"),
    random: int | np.random.RandomState | None = None,
    environment_kwargs: dict[str, Any] | None = None,
    **task_kwargs: Any,
) -> control.Environment:
    """Express the mood with the face: the paper's expression-learning environment.

    Args:
        time_limit: dm_control's episode time limit (the task ends episodes itself).
        random: seed or RandomState of the task.
        environment_kwargs: keyword arguments of :class:`dm_control.rl.control.Environment`.
        **task_kwargs: keyword arguments of :class:`ExpressTask`.
    """
    physics = Physics.from_xml_path(str(paths.scene_xml()))
    task = ExpressTask(random=random, **task_kwargs)
    return control.Environment(physics, task, time_limit=time_limit, **(environment_kwargs or {}))
