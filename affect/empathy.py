"""The whole chain for one user: clip -> perception -> affective memory and mood -> expression.

:class:`EmpathyChain` holds what every user shares (the perception network, the Perception GWR,
the expression actor) and :meth:`EmpathyChain.respond` takes one dialogue's clip to the robot's
16 expression parameters through the user's own :class:`~affect.intrinsic.IntrinsicEmotions`.
It needs no simulator: on a real NICO the code goes to the face's LED driver; in nicosim the
story replay (:mod:`nicosim.replay.session`) times each stage of the same three calls.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from affect.expression.ddpg import DDPG
from affect.intrinsic import AffectState, IntrinsicConfig, IntrinsicEmotions, PerceptionMemory
from affect.perception.encoder import Encoding, Perception

__all__ = ["EmpathyChain", "Response"]


@dataclass(frozen=True)
class Response:
    """The robot's answer to one dialogue."""

    encoding: Encoding
    """What perception saw: 300-d features and emotion estimates per 0.5 s window."""
    state: AffectState
    """The user's memory affect vector and the robot's mood after the dialogue."""
    code: npt.NDArray[np.float32]
    """The face: 16 wavelet parameters in [-1, 1]."""


class EmpathyChain:
    """Perception, intrinsic emotions and expression, wired for any number of users.

    Args:
        perception: the trained MCCNN with its front-end.
        perception_gwr: the trained Perception GWR (shared by all users).
        actor: the expression generator (its actor turns a mood into a face).
        config: each user's memory and mood settings.
    """

    def __init__(
        self,
        perception: Perception,
        perception_gwr: PerceptionMemory,
        actor: DDPG,
        config: IntrinsicConfig | None = None,
    ) -> None:
        self.perception = perception
        self.perception_gwr = perception_gwr
        self.actor = actor
        self.config = config or IntrinsicConfig()

    def new_user(self, seed: int | np.random.Generator = 0) -> IntrinsicEmotions:
        """A user the robot has not met: an empty affective memory and mood."""
        return IntrinsicEmotions(self.perception_gwr, self.config, seed=seed)

    def perceive(
        self, video: str | os.PathLike[str], audio: str | os.PathLike[str] | None = None
    ) -> Encoding:
        """Perception of one clip (raises MediaError or NoFaceError for a bad one)."""
        return self.perception.encode(video, audio)

    def feel(self, user: IntrinsicEmotions, encoding: Encoding) -> AffectState:
        """Update the user's memory and the robot's mood toward them with one dialogue."""
        return user.interact(encoding.features)

    def express(self, mood: npt.ArrayLike, explore: bool = False) -> npt.NDArray[np.float32]:
        """The face for a mood (with the actor's exploration noise when ``explore``)."""
        return self.actor.act(mood, explore=explore)

    def respond(
        self,
        user: IntrinsicEmotions,
        video: str | os.PathLike[str],
        audio: str | os.PathLike[str] | None = None,
        explore: bool = False,
    ) -> Response:
        """One dialogue end to end: perceive, feel, express."""
        encoding = self.perceive(video, audio)
        state = self.feel(user, encoding)
        return Response(encoding, state, self.express(state.mood, explore))
