"""The population a study's participants are drawn from.

``paper``: the replay's own participants
(:func:`~nicosim.participants.profile.default_participants`, the six profiles of
:data:`~nicosim.participants.profile.DEFAULT_PROFILES`, cycled). ``drawn``: each participant's
:class:`~nicosim.participants.profile.ExpressivityProfile` is drawn, independently, from

* fidelity ~ Beta(a, b) (default a = 6, b = 1.5: mean 0.8, a tenth of people below 0.6),
  clipped to [``min_fidelity``, 1];
* substitutions: with probability ``substitution_probability`` (default 0.5) one intended
  emotion comes out, when missed, as one other emotion (both uniform); otherwise a miss shows
  any other emotion;
* intensity: strong (2) with probability ``strong_probability`` (default 0.3), else normal (1).

Participant ``k`` (``P<k>``) draws from a generator keyed by (population seed, k), so adding
participants never changes the earlier ones. Their faces and voices are synthetic actors
17, 18, ... (one each): the perception trains on actors 1..16, so it never saw them; the same
actor per participant id as ``nicosim replay``, so their recordings are shared.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from affect.emotions import EMOTIONS
from nicosim.participants.profile import (
    FIRST_SYNTHETIC_ACTOR,
    ExpressivityProfile,
    SyntheticUser,
    default_participants,
)

__all__ = ["PopulationConfig", "draw_participants"]


@dataclass(frozen=True)
class PopulationConfig:
    """Where a study's participants come from (see the module docstring)."""

    kind: Literal["drawn", "paper"] = "drawn"
    """``drawn`` from the distributions below, or ``paper``: the replay's six profiles."""
    seed: int = 0
    """Seeds the draws of the profiles (not the runs)."""
    fidelity_beta: tuple[float, float] = (6.0, 1.5)
    """Beta(a, b) of the fidelity."""
    min_fidelity: float = 0.3
    """Fidelity is clipped below at this."""
    substitution_probability: float = 0.5
    """Chance that a participant has one systematic substitution."""
    strong_probability: float = 0.3
    """Chance that a participant's expressions are strong (intensity 2)."""

    def __post_init__(self) -> None:
        if self.kind not in ("drawn", "paper"):
            raise ValueError(f"population.kind = {self.kind!r}: expected 'drawn' or 'paper'")
        a, b = self.fidelity_beta
        if not (a > 0 and b > 0):
            raise ValueError(
                f"population.fidelity_beta = {self.fidelity_beta!r}: expected a, b > 0"
            )
        for name in ("min_fidelity", "substitution_probability", "strong_probability"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"population.{name} = {v!r}: expected a probability 0..1")


def _profile(cfg: PopulationConfig, k: int) -> ExpressivityProfile:
    rng = np.random.default_rng([cfg.seed, k])
    fidelity = float(max(cfg.min_fidelity, rng.beta(*cfg.fidelity_beta)))
    substitutes: dict[str, str] = {}
    if rng.random() < cfg.substitution_probability:
        intended = EMOTIONS[int(rng.integers(len(EMOTIONS)))]
        others = [e for e in EMOTIONS if e != intended]
        substitutes[intended] = others[int(rng.integers(len(others)))]
    intensity = 2 if rng.random() < cfg.strong_probability else 1
    sub = ", ".join(f"{a} as {b}" for a, b in substitutes.items())
    text = (
        f"fidelity {fidelity:.2f}" + (f", {sub}" if sub else "") + (", strong" * (intensity == 2))
    )
    return ExpressivityProfile(round(fidelity, 4), substitutes, intensity, text)


def draw_participants(cfg: PopulationConfig, n: int, seed: int) -> list[SyntheticUser]:
    """``n`` participants of the population, their expressivity draws seeded by ``seed`` (the
    run's seed: the same people under every condition, new draws per seed)."""
    if cfg.kind == "paper":
        return default_participants(n, seed)
    if not 1 <= n <= 99:
        raise ValueError(f"participants = {n}: expected 1..99")
    return [
        SyntheticUser(f"P{k + 1}", str(FIRST_SYNTHETIC_ACTOR + k), _profile(cfg, k), seed)
        for k in range(n)
    ]
