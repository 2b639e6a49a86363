"""The mood's documented rate of forgetting (docs/affect.md, "The reading, and its choices" 1):
it ages once per dialogue, and at a dialogue's end a node that won in none of the last three
dialogues goes. So an emotion the user showed at dialogue k is held after dialogues k, k + 1
and k + 2 and gone after k + 3, exactly, whether the mood is built alone or by the user's
IntrinsicConfig.

The number three is written here, not read from ``MOOD_RETENTION``: these tests pin what the
docs promise, so a retention changed in the code alone fails them.
"""

from __future__ import annotations

import numpy as np
import pytest

from affect.emotions import Emotion
from affect.gwr import GWRConfig
from affect.intrinsic import IntrinsicConfig, Mood, default_mood_config

DOCUMENTED_RETENTION = 3
"""docs/affect.md: "a node that won in none of the last three dialogues goes"."""

DIM = 12
HAPPY, SAD = int(Emotion.HAPPINESS), int(Emotion.SADNESS)


def _windows(emotion: int, rng: np.random.Generator) -> np.ndarray:
    """A dialogue's 12 winners' prototypes: a tight cluster per emotion, far from the other's
    (non-negative, inside the unit ball, as perception prototypes are)."""
    centre = 0.6 * np.eye(DIM)[{HAPPY: 0, SAD: 1}[emotion]]
    return np.clip(centre + 0.05 * rng.standard_normal((12, DIM)), 0.0, None)


def _happy_held(story: list[int], config: GWRConfig | None = None, seed: int = 0) -> list[bool]:
    """After each dialogue of ``story`` (the emotion each shows), whether the mood still holds
    a happy node (and so a happy share)."""
    rng = np.random.default_rng(seed)
    mood = Mood(DIM, config, seed=seed)
    held = []
    for emotion in story:
        vector = mood.update(_windows(emotion, rng), [emotion] * 12)
        nodes = bool((mood.gwr.node_labels() == HAPPY).any())
        assert nodes == (vector[HAPPY] > 0), (nodes, vector)
        held.append(nodes)
    return held


@pytest.mark.parametrize("k", [0, 2, 4])
@pytest.mark.parametrize("seed", [0, 1])
def test_an_emotion_shown_once_is_gone_exactly_three_dialogues_later(k: int, seed: int) -> None:
    """Happiness at dialogue k only, sadness before and after: held after k, k + 1, k + 2,
    gone from k + 3 on (with the mood's default network)."""
    story = [SAD] * k + [HAPPY] + [SAD] * 6
    held = _happy_held(story, seed=seed)
    last = k + DOCUMENTED_RETENTION - 1  # the last dialogue after which it is still held
    assert held == [k <= d <= last for d in range(len(story))], held


def test_the_users_intrinsic_config_forgets_at_the_same_rate() -> None:
    """The mood every user gets (IntrinsicConfig's) forgets at the documented rate."""
    held = _happy_held([HAPPY] + [SAD] * 6, IntrinsicConfig().mood)
    assert held == [True] * DOCUMENTED_RETENTION + [False] * 4, held


def test_a_node_that_wins_again_is_kept_three_dialogues_from_its_last_win() -> None:
    """Happiness again at dialogue 2 refreshes it: it is gone three dialogues after that
    (after dialogue 5), not after the first showing's third (dialogue 3)."""
    held = _happy_held([HAPPY, SAD, HAPPY] + [SAD] * 6)
    assert held == [True] * 5 + [False] * 4, held


@pytest.mark.parametrize("retention", [1, 2, 5])
def test_the_retention_sets_the_rate(retention: int) -> None:
    """``default_mood_config(retention)``: gone exactly ``retention`` dialogues later."""
    held = _happy_held([HAPPY] + [SAD] * 7, default_mood_config(retention))
    assert held == [True] * retention + [False] * (8 - retention), held
