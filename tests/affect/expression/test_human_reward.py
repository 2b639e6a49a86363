"""The terminal human reward: face saved and shown, mood shown, yes/no/skip, re-ask, EOF."""

from __future__ import annotations

import io
from collections.abc import Callable, Iterable
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from affect.expression.human import HumanReward
from affect.expression.layout import preset
from affect.expression.mood_vectors import one_hot
from affect.expression.rewards import RatingStopped, RewardSource, RewardSourceError

pytestmark = pytest.mark.render


@pytest.fixture(scope="module")
def render_fn() -> Iterable[Callable[[np.ndarray], np.ndarray]]:
    from nicosim.head import NicoHead

    with NicoHead() as head:

        def render(code: np.ndarray) -> np.ndarray:
            head.set_expression(code)
            return head.render("front", 160, 120)

        yield render


def _answers(*lines: str) -> Callable[[str], str]:
    feed = iter(lines)

    def read(prompt: str) -> str:
        try:
            return next(feed)
        except StopIteration:
            raise EOFError from None

    return read


def test_yes_no_skip_and_reasking(tmp_path: Path, render_fn: Callable) -> None:
    out = io.StringIO()
    human = HumanReward(
        render_fn, tmp_path / "faces", input_fn=_answers("Y", "maybe", " no ", "s"), stream=out
    )
    assert isinstance(human, RewardSource)
    assert human.rate(one_hot(1), preset("happiness")) == 1.0
    assert human.rate(one_hot(0), preset("happiness")) == 0.0
    assert human.rate(one_hot(2), preset("sadness")) is None
    text = out.getvalue()
    assert "robot's mood: happiness 1.00" in text and "robot's mood: anger 1.00" in text
    assert "please answer yes, no or skip (y/n/s), not 'maybe'" in text
    assert [r.answer for r in human.ratings] == ["yes", "no", "skip"]
    first = human.ratings[0].image
    assert str(first) in text and first.is_file()
    image = iio.imread(first)
    assert image.shape == (120, 160, 3)
    np.testing.assert_array_equal(image, render_fn(preset("happiness")))


def test_end_of_input_stops_and_keeps_answers(tmp_path: Path, render_fn: Callable) -> None:
    out = io.StringIO()
    human = HumanReward(render_fn, tmp_path, input_fn=_answers("yes", "what?"), stream=out)
    human.rate(one_hot(1), preset("happiness"))
    with pytest.raises(RatingStopped):
        human.rate(one_hot(3), preset("surprise"))
    assert [r.answer for r in human.ratings] == ["yes"]
    assert "end of input: stopping" in out.getvalue()
    # A later session in the same folder numbers its faces on, keeping the earlier images.
    later = HumanReward(render_fn, tmp_path, input_fn=_answers("n"), stream=io.StringIO())
    later.rate(one_hot(0), preset("anger"))
    assert later.ratings[0].image.name == "face_0003.png"
    assert len(list(tmp_path.glob("face_*.png"))) == 3


def test_bad_input_is_refused_before_asking(tmp_path: Path, render_fn: Callable) -> None:
    human = HumanReward(render_fn, tmp_path, input_fn=_answers("y"), stream=io.StringIO())
    with pytest.raises(ValueError, match="sum to 1"):
        human.rate(np.full(5, 0.5), preset("neutral"))
    with pytest.raises(ValueError, match="outside"):
        human.rate(one_hot(0), np.full(16, 2.0))
    broken = HumanReward(lambda c: np.zeros((4, 4)), tmp_path, input_fn=_answers("y"))
    with pytest.raises(RewardSourceError, match="HxWx3 uint8"):
        broken.rate(one_hot(0), preset("anger"))
    assert human.ratings == [] and broken.ratings == []
