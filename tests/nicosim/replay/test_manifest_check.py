"""A CSV-manifest participant without a clip of an emotion the stories need is refused while
the replay is planned, before anything runs, naming the participant, the actor, the emotion,
the manifest and the lines of that actor's clips (issue 33, item 5: it was caught only during
the run, as ``.../clips.csv/<no surprise clip of actor zoe>: no such file``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from affect.emotions import EMOTIONS
from nicosim.cli import main
from nicosim.errors import InvalidInput
from nicosim.replay.config import ReplayConfig
from nicosim.replay.plan import plan_replay


def _manifest(tmp_path: Path, clips: dict[str, tuple[str, ...]]) -> Path:
    """A manifest of empty clip files, ``clips``: actor -> the emotions it has a clip of,
    one line per clip in that order (the header is line 1)."""
    lines = ["clip,emotion,actor"]
    for actor, emotions in clips.items():
        for e in emotions:
            (tmp_path / actor).mkdir(parents=True, exist_ok=True)
            (tmp_path / actor / f"{e}.mp4").write_bytes(b"")
            lines.append(f"{actor}/{e}.mp4,{e},{actor}")
    path = tmp_path / "clips.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _story(path: Path, emotions: list[str]) -> Path:
    body = "".join(
        f'[[dialogue]]\ntext = "Dialogue {i}."\nemotion = "{e}"\nduration = 5.5\n'
        for i, e in enumerate(emotions, 1)
    )
    path.write_text(f'format = 1\ntitle = "{path.stem}"\n{body}', encoding="utf-8")
    return path


ALL = tuple(EMOTIONS)
NO_SURPRISE = tuple(e for e in EMOTIONS if e != "surprise")


def test_every_participant_has_every_emotion_of_the_stories(tmp_path: Path) -> None:
    path = _manifest(tmp_path, {"a1": ALL, "a2": ALL, "a3": ALL, "zoe": ALL})
    plan = plan_replay(ReplayConfig.from_options({"data": path, "participants": 2}))
    assert [u.actor for u in plan.users] == ["zoe", "a3"]


def test_a_missing_emotion_names_the_participant_the_emotion_and_the_lines(
    tmp_path: Path,
) -> None:
    # zoe (P1, the last actor) has no surprise clip; her clips are on lines 17-20.
    path = _manifest(tmp_path, {"a1": ALL, "a2": ALL, "a3": ALL, "zoe": NO_SURPRISE})
    with pytest.raises(InvalidInput) as info:
        plan_replay(ReplayConfig.from_options({"data": path, "participants": 2}))
    message = str(info.value)
    assert message.startswith(f"{path}: participant P1 (actor zoe), whose clips are on lines ")
    assert "lines 17, 18, 19, 20, has no surprise clip" in message
    assert "the training story's dialogue" in message
    assert "<no " not in message and "\n" not in message


def test_the_others_missing_are_counted(tmp_path: Path) -> None:
    path = _manifest(
        tmp_path, {"a1": ALL, "a2": ALL, "a3": ("anger", "neutral"), "zoe": NO_SURPRISE}
    )
    more = r"; 3 more missing: P2 happiness, P2 sadness, P2 surprise$"
    with pytest.raises(InvalidInput, match=more):
        plan_replay(ReplayConfig.from_options({"data": path, "participants": 2}))


def test_an_emotion_a_participant_shows_instead_is_needed_too(tmp_path: Path) -> None:
    """P3's profile: "joy comes out as surprise". Stories without surprise still need P3's
    surprise clip for the happy dialogues P3 misses."""
    train = _story(tmp_path / "train.toml", ["happiness"] * 8)
    ev = _story(tmp_path / "eval.toml", ["happiness"] * 4)
    # Participants are the last actors: P1 e, P2 d, P3 c (c's clip on line 12).
    clips = {"a1": ALL, "a2": ALL, "c": ("happiness",), "d": ALL, "e": ALL}
    path = _manifest(tmp_path, clips)
    options = {"data": path, "participants": 3, "training_story": train, "evaluation_story": ev}
    with pytest.raises(InvalidInput) as info:
        plan_replay(ReplayConfig.from_options(options))
    message = str(info.value)
    assert "participant P3 (actor c), whose clips are on line 12, has no surprise clip" in message
    assert "(where P3 shows surprise for happiness)" in message
    _manifest(tmp_path, clips | {"c": ("happiness", "surprise")})
    assert len(plan_replay(ReplayConfig.from_options(options)).users) == 3


def test_the_replay_command_refuses_it_in_one_line_before_any_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _manifest(tmp_path, {"a1": ALL, "a2": ALL, "zoe": NO_SURPRISE})
    out = tmp_path / "out"
    argv = ["replay", "--data", str(path), "--participants", "1", "--out", str(out), "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "participant P1 (actor zoe)" in err and "has no surprise clip" in err, err
    assert len(err.splitlines()) == 1, err
    assert not out.exists()
