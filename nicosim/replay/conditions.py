"""The experimental conditions a replay (or a study) runs NICO under.

``full`` is the paper's model and the replay's default; the others each take one mechanism
away, so a study can ask whether it matters (:mod:`nicosim.population`):

* ``full``: the mood modulated by the affective memory (the history reading,
  ``IntrinsicConfig(modulation="history")``: see :mod:`affect.intrinsic`), the actor learning
  online from the participant's ratings (exploration noise in the training story);
* ``literal``: as ``full``, with the paper's literal reading of the modulation (only this
  dialogue's winners of the memory's dominant valence are enforced: ``modulation="literal"``);
* ``no-memory``: the same, but the mood without the memory's modulation (each winner is given
  to the mood once, whatever valence dominates the memory: ``modulation="none"``);
* ``mimicry``: no memory or mood: NICO shows the preset face of the emotion it perceives most
  often in the current dialogue's windows (the behaviour the paper argues against); the row's
  ``mood`` is then the perceived distribution of that dialogue, its ``memory`` zero;
* ``pretrained``: memory and mood as ``full``, the pre-trained actor without online learning
  (nor exploration: its evaluation faces are the baseline's);
* ``random``: uniformly random faces (keyed by seed, participant and dialogue), a floor.

Every condition is rated in the same way (participant, annotators, the pre-trained actor's
baseline face for the same mood), so their appropriateness is comparable.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final, Literal, get_args

from affect.intrinsic import Modulation

__all__ = ["CONDITIONS", "Behaviour", "Condition", "behaviour", "check_condition"]

Condition = Literal["full", "no-memory", "literal", "mimicry", "pretrained", "random"]
CONDITIONS: Final[tuple[Condition, ...]] = get_args(Condition)


@dataclass(frozen=True)
class Behaviour:
    """What a condition switches on."""

    face: Literal["actor", "mimic", "random"]
    """Where the face comes from: the actor (from the mood), the perceived emotion, or chance."""
    modulation: Modulation
    """How the memory modulates the mood (:attr:`affect.intrinsic.IntrinsicConfig.modulation`)."""
    learns: bool
    """The actor learns online from the ratings (and explores in the training story)."""


_BEHAVIOURS: Final[dict[str, Behaviour]] = {
    "full": Behaviour("actor", "history", True),
    "no-memory": Behaviour("actor", "none", True),
    "literal": Behaviour("actor", "literal", True),
    "mimicry": Behaviour("mimic", "none", False),
    "pretrained": Behaviour("actor", "history", False),
    "random": Behaviour("random", "history", False),
}


def check_condition(name: str, where: str = "condition") -> Condition:
    """``name`` as a :data:`Condition`, or ValueError naming ``where`` and the choices."""
    if name not in CONDITIONS:
        raise ValueError(f"{where} = {name!r}: expected one of {', '.join(CONDITIONS)}")
    return name


def behaviour(name: str) -> Behaviour:
    """The behaviour of condition ``name`` (ValueError for an unknown one)."""
    return _BEHAVIOURS[check_condition(name)]
