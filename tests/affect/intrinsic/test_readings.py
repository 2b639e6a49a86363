"""The modulation's documented readings (docs/affect.md; affect.intrinsic.mood): "dominated"
at a lead of at least the margin, and what each reading gives the mood: ``none`` each winner
once, ``literal`` only the copies of this dialogue's winners of the dominant valence,
``history`` those and the recalled previous behaviour (issue 33, item 12: mutations of the mood
that the other tests let through)."""

from __future__ import annotations

import numpy as np
import pytest

from affect.emotions import NUM_EMOTIONS, Emotion
from affect.intrinsic import (
    IntrinsicConfig,
    IntrinsicEmotions,
    PerceptionConfig,
    PerceptionMemory,
    dominant_valence,
)

DIM = 40
HAPPY, ANGER, SURPRISE = int(Emotion.HAPPINESS), int(Emotion.ANGER), int(Emotion.SURPRISE)


def _shares(**share: float) -> list[float]:
    v = [0.0] * NUM_EMOTIONS
    for name, s in share.items():
        v[int(Emotion[name.upper()])] = s
    return v


def test_a_lead_of_exactly_the_margin_dominates() -> None:
    """docs/affect.md: one valence's share leads the other's "by at least" the margin."""
    assert dominant_valence(_shares(happiness=0.5, anger=0.25, surprise=0.25), 0.25) == 1
    assert dominant_valence(_shares(sadness=0.5, happiness=0.25, neutral=0.25), 0.25) == -1
    assert dominant_valence(_shares(happiness=0.5, anger=0.25, surprise=0.25), 0.375) == 0


def _windows(emotion: int, n: int, rng: np.random.Generator) -> np.ndarray:
    centre = np.zeros(DIM)
    centre[emotion * 8 : emotion * 8 + 8] = 1.0
    return np.maximum(centre + 0.3 * rng.standard_normal((n, DIM)), 0.0)


@pytest.fixture(scope="module")
def perception() -> PerceptionMemory:
    rng = np.random.default_rng(0)
    x = np.concatenate([_windows(e, 60, rng) for e in range(NUM_EMOTIONS)])
    y = np.repeat(np.arange(NUM_EMOTIONS), 60)
    return PerceptionMemory(DIM, PerceptionConfig(epochs=10), seed=0).fit(x, y)


@pytest.mark.parametrize("modulation", ["none", "literal", "history"])
def test_each_reading_gives_the_mood_what_the_docs_say(
    perception: PerceptionMemory, modulation: str
) -> None:
    """After five happy dialogues (a positive memory), a happy dialogue's mood input."""
    cfg = IntrinsicConfig(modulation=modulation)  # type: ignore[arg-type]
    me = IntrinsicEmotions(perception, cfg, seed=0)
    rng = np.random.default_rng(1)
    for _ in range(5):
        me.interact(_windows(HAPPY, 12, rng))
    features = _windows(HAPPY, 12, rng)
    winners, labels = perception.winners(features).flat()
    assert (labels == HAPPY).all()
    x, lab, valence = me.mood_input(features)
    copies = cfg.copies
    if modulation == "none":
        assert valence == 0
        np.testing.assert_array_equal(x, winners)  # each winner once
    else:
        assert valence == 1
        np.testing.assert_array_equal(x[: len(winners) * copies], np.repeat(winners, copies, 0))
        recalled = x[len(winners) * copies :]
        if modulation == "literal":
            assert len(recalled) == 0  # only this dialogue's winners
        else:
            assert len(recalled) > 0 and len(recalled) % copies == 0
            distinct = len(np.unique(perception.winners(features).nodes))
            assert len(recalled) // copies <= distinct  # never more than the present
    assert (lab == HAPPY).all() and len(lab) == len(x)
