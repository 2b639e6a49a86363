"""The experimental conditions a replay (or a study) runs NICO under, each a strategy.

``full`` is the paper's model and the replay's default; the others each take one mechanism
away, so a study can ask whether it matters (:mod:`nicosim.study`):

* ``full``: the mood modulated by the affective memory (the history reading,
  ``IntrinsicConfig(modulation="history")``: see :mod:`affect.intrinsic`), the actor learning
  online from the participant's ratings (exploration noise in the training story);
* ``literal``: as ``full``, with the paper's sentences read literally: the memory affect vector
  (its node fractions) says which valence dominates, and only this dialogue's winners of that
  valence are enforced (``modulation="literal", dominance="nodes"``);
* ``no-memory``: the same, but the mood without the memory's modulation (each winner is given
  to the mood once, whatever valence dominates the memory: ``modulation="none"``);
* ``mimicry``: no memory or mood: NICO shows the preset face of the emotion it perceives most
  often in the current dialogue's windows (the behaviour the paper argues against); the row's
  ``mood`` is then the perceived distribution of that dialogue, its ``memory`` zero;
* ``pretrained``: memory and mood as ``full``, the pre-trained actor without online learning
  (nor exploration: its evaluation faces are the baseline's);
* ``random``: uniformly random faces (keyed by seed, participant and dialogue), a floor.

A condition is a :class:`Behaviour`, chosen once per participant (:data:`BEHAVIOURS`, one line
each): where the face comes from (a :class:`FacePolicy`), whether the memory modulates the
mood, whether NICO feels at all, and whether the actor learns. :class:`FacePolicy` is public:
a researcher's own policy (a function of the mood or of the perception, or another learner) is
given to :func:`nicosim.replay.run_replay` as ``face=`` (see ``docs/python-api.md``).

Every condition is rated in the same way (participant, annotators, the pre-trained actor's
baseline face for the same mood), so their appropriateness is comparable.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Final, Literal, Protocol, get_args

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from affect.intrinsic import AffectState, Dominance, IntrinsicConfig, Modulation
    from affect.perception.encoder import Encoding

__all__ = [
    "BEHAVIOURS",
    "CONDITIONS",
    "ActorFace",
    "Behaviour",
    "Condition",
    "FaceInput",
    "FacePolicy",
    "MimicFace",
    "Policy",
    "RandomFace",
    "behaviour",
    "check_condition",
]

Condition = Literal["full", "no-memory", "literal", "mimicry", "pretrained", "random"]
CONDITIONS: Final[tuple[Condition, ...]] = get_args(Condition)

Code = npt.NDArray[np.float32]


class Policy(Protocol):
    """NICO's learning actor (:class:`affect.expression.ddpg.DDPG`): a mood to a face."""

    def act(self, mood: npt.ArrayLike, explore: bool = False) -> Code:
        """The face for ``mood`` (with exploration noise when ``explore``)."""
        ...


@dataclass(frozen=True)
class FaceInput:
    """What a face policy may use to choose NICO's face for one dialogue."""

    state: AffectState
    """The participant's memory and NICO's mood after the dialogue (a condition that does not
    feel: the dialogue's perceived distribution as the mood, the memory zero)."""
    encoding: Encoding
    """The perception of the participant's clip (features and emotions per window)."""
    actor: Policy
    """NICO's actor, learning online in a learning condition."""
    explore: bool
    """Whether to explore (the training story, in a learning condition)."""
    pid: str
    """The participant."""
    seed: int
    """The participant's seed."""
    step: int
    """The dialogue's position in the replay (0-based, both stories)."""


class FacePolicy(Protocol):
    """Where NICO's face comes from: 16 wavelet parameters in [-1, 1] for one dialogue.

    It must be the same in every run for the same input (draw from a generator keyed by the
    input's seed, participant and step), and picklable (a plain class at module level), so a
    replay's worker processes and its resume give the same faces.
    """

    @property
    def name(self) -> str:
        """A short name (it joins the replay's run key: a resume never mixes two policies)."""
        ...

    def face(self, x: FaceInput) -> Code:
        """NICO's face for the dialogue."""
        ...


@dataclass(frozen=True)
class ActorFace:
    """The paper's: the actor's face for the mood."""

    name: str = "actor"

    def face(self, x: FaceInput) -> Code:
        return x.actor.act(x.state.mood, explore=x.explore)


@dataclass(frozen=True)
class MimicFace:
    """The preset face of the mood's strongest emotion (with mimicry: the perceived one)."""

    name: str = "mimic"

    def face(self, x: FaceInput) -> Code:
        from affect.expression.layout import preset

        return preset(int(x.state.mood.argmax()))


@dataclass(frozen=True)
class RandomFace:
    """Uniformly random faces, keyed like the participant's draws: the same in every run."""

    name: str = "random"

    def face(self, x: FaceInput) -> Code:
        rng = np.random.default_rng([x.seed, zlib.crc32(x.pid.encode()), x.step])
        return rng.uniform(-1.0, 1.0, 16).astype(np.float32)


@dataclass(frozen=True)
class Behaviour:
    """What a condition switches on."""

    face: FacePolicy
    """Where the face comes from."""
    modulation: Modulation
    """How the memory modulates the mood (:attr:`affect.intrinsic.IntrinsicConfig.modulation`)."""
    learns: bool
    """The actor learns online from the ratings (and explores in the training story)."""
    feels: bool = True
    """NICO has a memory and a mood (False: the dialogue's perceived distribution instead)."""
    dominance: Dominance = "experience"
    """What says which valence dominates the memory
    (:attr:`affect.intrinsic.IntrinsicConfig.dominance`)."""

    def intrinsic(self) -> IntrinsicConfig | None:
        """The memory's and the mood's settings (None: the model's own).

        ``history`` with ``experience`` is the model's own; the others are other readings.
        """
        from affect.intrinsic import IntrinsicConfig

        if self.modulation == "history" and self.dominance == "experience":
            return None
        return IntrinsicConfig(modulation=self.modulation, dominance=self.dominance)


BEHAVIOURS: Final[dict[Condition, Behaviour]] = {
    "full": Behaviour(ActorFace(), modulation="history", learns=True),
    "no-memory": Behaviour(ActorFace(), modulation="none", learns=True),
    "literal": Behaviour(ActorFace(), modulation="literal", dominance="nodes", learns=True),
    "mimicry": Behaviour(MimicFace(), modulation="none", learns=False, feels=False),
    "pretrained": Behaviour(ActorFace(), modulation="history", learns=False),
    "random": Behaviour(RandomFace(), modulation="history", learns=False),
}
"""Each condition's behaviour: a new condition is a name in :data:`Condition` and a line here."""


def check_condition(name: str, where: str = "condition") -> Condition:
    """``name`` as a :data:`Condition`, or ValueError naming ``where`` and the choices."""
    if name not in CONDITIONS:
        raise ValueError(f"{where} = {name!r}: expected one of {', '.join(CONDITIONS)}")
    return name


def behaviour(name: str) -> Behaviour:
    """The behaviour of condition ``name`` (ValueError for an unknown one)."""
    return BEHAVIOURS[check_condition(name)]
