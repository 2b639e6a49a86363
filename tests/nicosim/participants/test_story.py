"""Story files: the shipped stories, and clear errors for bad ones before anything runs."""

from __future__ import annotations

from pathlib import Path

import pytest

from affect.emotions import EMOTIONS
from nicosim.cli import main
from nicosim.participants.story import StoryError, builtin_story, load_story

GOOD = """format = 1
title = "Test"
[[dialogue]]
text = "Hello NICO."
emotion = "happiness"
duration = 5.5
"""


def test_builtin_stories_match_the_paper() -> None:
    train, evaluation = builtin_story("training"), builtin_story("evaluation")
    assert (len(train), len(evaluation)) == (21, 10)
    for story in (train, evaluation):
        assert all(5.0 <= d.duration_s <= 6.0 for d in story.dialogues)
        counts = story.emotion_counts()
        assert set(counts) == set(EMOTIONS)
    # The training story moves through every context, several times each.
    assert min(train.emotion_counts().values()) >= 4
    assert evaluation.emotion_counts()["anger"] >= 2


def test_a_good_file_round_trips(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(GOOD.replace('"happiness"', '"Happiness"'))
    story = load_story(path)
    assert story.title == "Test" and story.dialogues[0].emotion == "happiness"
    assert story.seconds == 5.5


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (('"happiness"', '"joy"'), "dialogue 1, emotion 'joy' is unknown"),
        (("5.5", "7"), "dialogue 1, duration 7 s is outside 5.0-6.0 s"),
        (("5.5", "4.9"), "duration 4.9 s is outside"),
        (("5.5", '"long"'), "duration must be a number"),
        (("format = 1", "format = 2"), "format must be 1"),
        (("duration = 5.5\n", ""), "dialogue 1: missing field(s) duration"),
        (('text = "Hello NICO."', 'text = "Hello NICO."\nmood = 1'), "unknown field(s) mood"),
        (('"Hello NICO."', '"Hello\\tNICO"'), "text must be printable"),
        (('"Test"', '"Te\\u0007st"'), "title must be a non-empty string of printable"),
        (("[[dialogue]]", "[dialog]"), "unknown top-level field(s) dialog"),
        (("title", "= broken"), "not valid TOML"),
    ],
)
def test_bad_files_name_the_file_dialogue_and_field(
    tmp_path: Path, edit: tuple[str, str], message: str
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(GOOD.replace(*edit, 1))
    with pytest.raises(StoryError) as info:
        load_story(path)
    assert str(path) in str(info.value) and message in str(info.value)


def test_any_language_is_a_story_and_the_video_spells_it_in_ascii(tmp_path: Path) -> None:
    """Titles and texts in any script are read as written (issue 25: "Grüße" was refused);
    only the video's ASCII fonts get their closest ASCII spelling."""
    from nicosim.replay.output.drawing import ascii_text

    path = tmp_path / "grüße.toml"
    text = GOOD.replace('"Test"', '"Grüße"').replace("Hello NICO.", "„Ça va?“ — 日本語, naïve")
    path.write_text(text, encoding="utf-8")
    story = load_story(path)
    assert story.title == "Grüße"
    assert story.dialogues[0].text == "„Ça va?“ — 日本語, naïve"
    assert ascii_text(story.title) == "Grusse"
    assert ascii_text(story.dialogues[0].text) == '"Ca va?" - ???, naive'


def test_missing_file() -> None:
    with pytest.raises(StoryError, match="no such story file"):
        load_story("/nonexistent/story.toml")


def test_cli_rejects_a_bad_story_before_running(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(GOOD.replace("5.5", "9"))
    out = tmp_path / "out"
    # A cache that does not exist: if anything ran, it would start building models there.
    code = main(
        [
            "replay",
            "--training-story",
            str(bad),
            "--out",
            str(out),
            "--cache",
            str(tmp_path / "cache"),
        ]
    )
    assert code == 2
    err = capsys.readouterr().err
    assert "bad.toml: dialogue 1, duration 9 s" in err
    assert not out.exists() and not (tmp_path / "cache").exists()
