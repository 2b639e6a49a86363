"""A story file's errors in words (issue 33, item 9): the emotions as a sentence lists them,
and a mistyped field reported as unknown, with the field it is near, not as a missing one."""

from __future__ import annotations

from typing import Any

import pytest

from nicosim.participants.story import StoryError, builtin_story, parse_story


def _story(**dialogue: Any) -> dict[str, Any]:
    return {"format": 1, "title": "T", "dialogue": [dialogue]}


def _said(data: dict[str, Any]) -> str:
    with pytest.raises(StoryError) as caught:
        parse_story(data, "s.toml")
    return str(caught.value)


def test_the_emotions_are_listed_in_words_not_as_a_tuple() -> None:
    said = _said(_story(text="Hi.", emotion="joy", duration=5.5))
    assert said == (
        "s.toml: dialogue 1, emotion 'joy' is unknown; expected one of anger, happiness, "
        "sadness, surprise or neutral"
    )
    assert "(" not in said and "'anger'" not in said


def test_a_near_emotion_is_named() -> None:
    said = _said(_story(text="Hi.", emotion="hapiness", duration=5.5))
    assert "emotion 'hapiness' is unknown (did you mean happiness?)" in said


def test_a_mistyped_field_is_unknown_with_a_suggestion_not_missing() -> None:
    said = _said(_story(text="Hi.", emotion="anger", duraton=5.5))
    assert said == "s.toml: dialogue 1: unknown field(s) duraton (did you mean duration?)"
    assert "missing" not in said


def test_a_field_near_none_is_unknown_without_a_suggestion() -> None:
    said = _said(_story(text="Hi.", emotion="anger", duration=5.5, mood=1))
    assert said == "s.toml: dialogue 1: unknown field(s) mood"


def test_a_missing_field_is_still_missing() -> None:
    assert _said(_story(text="Hi.", emotion="anger")) == (
        "s.toml: dialogue 1: missing field(s) duration"
    )


def test_a_mistyped_top_level_field_is_named() -> None:
    said = _said({"format": 1, "title": "T", "dialog": []})
    assert said == "s.toml: unknown top-level field(s) dialog (did you mean dialogue?)"


def test_an_unknown_builtin_story_lists_them_in_words() -> None:
    with pytest.raises(StoryError) as caught:
        builtin_story("trainig")
    assert str(caught.value) == (
        "unknown built-in story 'trainig' (did you mean training?); expected one of training, "
        "evaluation, outlier or outlier-mirror"
    )
