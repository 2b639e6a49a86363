"""The command line's usage errors and list options (issue 33, items 6 and 9): one line from
the sub-command the error is about, naming the near option or command; empty list items
refused by name."""

from __future__ import annotations

from pathlib import Path

import pytest

from nicosim.cli import main


class _Started(Exception):
    """Raised where a command would start its work: every case here is refused before."""


@pytest.fixture(autouse=True)
def _no_work(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    def started(*args: object, **kwargs: object) -> None:
        raise _Started

    monkeypatch.setenv("NICOSIM_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr("nicosim.study.execute.run_study", started)
    monkeypatch.setattr("nicosim.replay.api.run_replay", started)
    monkeypatch.setattr("nicosim.training.perception.make_folder", started)


def _refused(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """The one line ``nicosim ARGV`` says on stderr, after checking it exits with 2."""
    with pytest.raises(SystemExit) as exited:
        main(argv)
    assert exited.value.code == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.splitlines()
    return line


@pytest.mark.parametrize(
    ("argv", "said"),
    [
        (
            ["replay", "--particpants", "3"],
            "nicosim replay: error: unrecognized option --particpants "
            "(did you mean --participants?)",
        ),
        (
            ["train", "perception", "--ot", "x"],  # a mistyped --out, not a missing one
            "nicosim train perception: error: unrecognized option --ot (did you mean --out?)",
        ),
        (
            ["study", "--out", "s", "--sede=3"],  # (--seed=3 is argparse's --seeds=3)
            "nicosim study: error: unrecognized option --sede (did you mean --seeds?)",
        ),
        (
            ["replay", "--zzzzzz"],
            "nicosim replay: error: unrecognized option --zzzzzz "
            "(`nicosim replay --help` lists the options)",
        ),
        (
            ["replay", "extra"],
            "nicosim replay: error: unexpected argument 'extra' "
            "(`nicosim replay --help` lists the options)",
        ),
        (["replya"], "nicosim: error: unknown command 'replya' (did you mean replay?)"),
        (
            ["train", "perceptoin"],
            "nicosim train: error: unknown command 'perceptoin' (did you mean perception?)",
        ),
        (
            ["replay", "--participants", "x"],
            "nicosim replay: error: argument --participants: invalid int value: 'x'",
        ),
        (["study"], "nicosim study: error: the following arguments are required: --out"),
    ],
)
def test_a_usage_error_is_one_line_from_its_sub_command(
    argv: list[str], said: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _refused(argv, capsys) == said


@pytest.mark.parametrize(
    ("option", "value", "said"),
    [
        ("--seeds", "0,,1", "'0,,1': expected whole numbers separated by single commas"),
        ("--seeds", "0,", "'0,': expected whole numbers"),
        ("--seeds", ",", "',': expected whole numbers"),
        ("--seeds", "0,x", "'0,x': expected whole numbers"),
        ("--seeds", "٣", "'٣': expected whole numbers"),
        ("--conditions", "full,", "'full,': an empty item"),
        ("--conditions", ",full", "',full': an empty item"),
        ("--conditions", ",", "',': expected at least one item"),
    ],
)
def test_an_empty_list_item_is_refused_by_name(
    option: str,
    value: str,
    said: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "s"
    line = _refused(["study", "--out", str(out), f"{option}={value}"], capsys)
    assert line.startswith(f"nicosim study: error: argument {option}: {said}"), line
    assert not out.exists()


@pytest.mark.parametrize(
    ("option", "value", "said"),
    [
        ("--seeds", "0,0", "seeds = [0, 0]: expected distinct integers"),
        ("--conditions", "full,full", "each at most once"),
    ],
)
def test_a_repeated_seed_or_condition_is_refused_before_the_folder(
    option: str,
    value: str,
    said: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "s"
    assert main(["study", "--out", str(out), option, value]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("nicosim study: error: ") and said in line, line
    assert not out.exists()


def test_list_items_are_read_with_spaces_around_them() -> None:
    from nicosim.commands.study import _csv, _seeds

    assert _csv(" full , no-memory") == ("full", "no-memory")
    assert _seeds("0, 1,2") == (0, 1, 2)


@pytest.mark.parametrize("value", ["1920*1080", "wide", "", "1x2x3", "٣x٣"])
def test_a_bad_eye_resolution_says_what_is_expected(
    value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["replay", "--out", str(tmp_path / "r"), "--sensing", "eyes"]
    line = _refused([*argv, f"--eye-resolution={value}"], capsys)
    assert line == (
        f"nicosim replay: error: --eye-resolution {value!r}: expected WIDTHxHEIGHT in pixels, "
        "e.g. 1920x1080"
    )


def test_parse_resolution_is_the_librarys_error_and_argparses() -> None:
    import argparse

    from nicosim.errors import InvalidInput
    from nicosim.eyes.config import parse_resolution

    with pytest.raises(InvalidInput) as caught:
        parse_resolution("1920*1080")
    assert isinstance(caught.value, argparse.ArgumentTypeError)
    assert parse_resolution("1280X720") == (1280, 720)


# -- --data: a plain file, misnamed clips -----------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "said"),
    [
        (["replay"], "plain.txt: a file, not a data folder (expected a folder of RAVDESS-named"),
        (["replay", "--dataset", "savee"], "plain.txt: a file, not a data folder (expected the"),
        (["train", "perception"], "plain.txt: a file, not a folder (expected the folder to"),
        (
            ["train", "perception", "--dataset", "ravdess"],
            "plain.txt: a file, not a folder (expected a ravdess data set's folder, or a .csv",
        ),
    ],
)
def test_a_plain_file_as_data_says_it_is_a_file_and_what_is_expected(
    argv: list[str], said: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plain = tmp_path / "plain.txt"
    plain.write_text("a file")
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out), "--data", str(plain)]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert said in line and "no such" not in line, line
    assert ".csv manifest" in line
    assert not out.exists()


def test_misnamed_clips_of_a_ravdess_folder_are_counted_before_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = tmp_path / "ravdess"
    for actor in (1, 2, 3):
        folder = data / f"Actor_{actor:02d}"
        folder.mkdir(parents=True)
        for code in (1, 3, 4, 5, 8):  # the five emotions
            (folder / f"01-01-{code:02d}-01-01-01-{actor:02d}.mp4").write_bytes(b"")
    (data / "Actor_01" / "happy take.mp4").write_bytes(b"")
    (data / "Actor_02" / "01-01-03-01.mp4").write_bytes(b"")
    (data / "Actor_02" / "notes.txt").write_text("not a clip: not counted")
    with pytest.raises(_Started):  # the run itself is not this test's business
        main(["replay", "--out", str(tmp_path / "r"), "--data", str(data), "--participants", "1"])
    err = capsys.readouterr().err
    assert (
        f"nicosim replay: 2 files in {data} not named as RAVDESS names its clips were left out "
        "(e.g. Actor_01/happy take.mp4)"
    ) in err.splitlines()


# -- a study's folder holding another design ---------------------------------------------------


def test_a_study_rerun_with_other_settings_names_each_setting_and_both_values(
    tmp_path: Path,
) -> None:
    from dataclasses import replace

    from nicosim.study.config import STUDY_REPLAY, StudyConfig, StudyError
    from nicosim.study.execute import _check_design

    out = tmp_path / "study"
    first = StudyConfig(seeds=(0,))
    assert _check_design(out, first) is True
    assert _check_design(out, first) is False  # the same design: it continues
    learner = replace(STUDY_REPLAY.learner, batch_size=64)
    other = replace(first, seeds=(0, 1), replay=replace(STUDY_REPLAY, learner=learner))
    with pytest.raises(StudyError) as caught:
        _check_design(out, other)
    said = str(caught.value)
    assert said == (
        f"{out} holds another study (it differs in replay.learner.batch_size: 32 there, "
        "64 now; seeds: [0] there, [0, 1] now): use another --out folder"
    )
