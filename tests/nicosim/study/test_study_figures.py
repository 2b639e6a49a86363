"""The study's figures read as whole numbers where they count (issue 33, item 10)."""

from __future__ import annotations

from typing import Any

import pytest

from nicosim.replay.output.figures import _pyplot
from nicosim.study.report import learning_figure


def _stats(dialogues: int) -> dict[str, Any]:
    point = {"mean": 0.5, "ci95": [0.25, 0.75]}
    curve = [dict(point, mean=k / dialogues) for k in range(dialogues)]
    return {"conditions": {c: {"learning_curve": curve} for c in ("full", "mimicry")}}


@pytest.mark.parametrize("dialogues", [2, 3, 7, 10, 24])
def test_learning_ticks_are_whole_dialogue_numbers(dialogues: int) -> None:
    fig = learning_figure(_stats(dialogues))
    ax = fig.axes[0]
    lo, hi = ax.get_xlim()
    ticks = [t for t in ax.get_xticks() if lo <= t <= hi]
    assert len(ticks) >= 2
    assert all(float(t).is_integer() for t in ticks), ticks  # never 2.5 or 7.5
    _pyplot().close(fig)
