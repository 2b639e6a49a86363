"""Bad values for every option of every command: one line on stderr, exit 2, no file left
(issue 12). Every case is refused before any model is built or any frame rendered."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nicosim.cli import main

BAD_INT = ("0", "-1", "x", "1.5", "")
BAD_FLOAT = ("-1", "nan", "inf", "x")
# (command, option, bad values); the command's other arguments are valid.
TABLE: list[tuple[list[str], str, tuple[str, ...]]] = [
    (["render", "--out", "f.png"], "--emotion", ("rage", "", "0")),
    (["render", "--out", "f.png"], "--code", ("2 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0", "x", "1 2")),
    (["render", "--out", "f.png"], "--camera", ("nowhere", "")),
    (["render", "--out", "f.png"], "--size", ("0x0", "10", "-5x5", "100000x100000", "ax")),
    (["render", "--out", "f.png"], "--neck", ("x 0", "nan 0", "1")),
    (["render"], "--out", ("/proc/x.png", "/sys/x.png", "no/such/dir/x.png", ".", "x.gif", "x")),
    (["video", "--out", "v.mp4"], "--emotions", ("rage", ",", "")),
    (["video", "--out", "v.mp4"], "--seconds-per", (*BAD_FLOAT, "0")),
    (["video", "--out", "v.mp4"], "--fps", (*BAD_FLOAT, "0")),
    (["video", "--out", "v.mp4"], "--camera", ("nowhere",)),
    (["video"], "--out", ("/proc/v.mp4", "v.avi", "no/such/v.mp4")),
    (["demo", "--out", "d"], "--size", ("0x0", "x")),
    (["demo", "--out", "d"], "--seconds-per", (*BAD_FLOAT, "0")),
    (["demo"], "--out", ("/proc/d",)),
    (["golden"], "--folder", ("no/such/folder",)),
    (["encode", "--checkpoint", "no.pt"], "clip", ("no_such.mp4",)),
    (["encode", "c.mp4"], "--checkpoint", ("no_such.pt", "bad.pt")),
    (["encode", "c.mp4", "--checkpoint", "bad.pt"], "--detector", ("nope",)),
    (["encode", "c.mp4", "--checkpoint", "bad.pt"], "--out", ("x.txt",)),
    (["train", "perception", "--out", "p"], "--actors", BAD_INT),
    (["train", "perception", "--out", "p"], "--statements", ("0", "3", "x")),
    (["train", "perception", "--out", "p"], "--difficulty", BAD_FLOAT),
    (["train", "perception", "--out", "p"], "--dataset", ("nope",)),
    (["train", "perception", "--out", "p", "--dataset", "ravdess"], "--data", ("no/such",)),
    (["train", "perception", "--out", "p"], "--epochs-vision", ("-1", "x")),
    (["train", "perception", "--out", "p"], "--val-fraction", ("0", "1", "-1", "nan")),
    (["train", "perception", "--out", "p"], "--workers", ("0", "x")),
    (["train", "perception", "--out", "p"], "--detector", ("nope",)),
    (["train", "perception", "--out", "p"], "--vision", ("nope", "", "FER2013")),
    (["train", "perception", "--out", "p", "--vision", "paper"], "--finetune-vision", ("",)),
    (["train", "perception", "--out", "p"], "--audio-swap", ("1", "-0.1", "nan", "x")),
    (["train", "expression", "--out", "e"], "--episodes", ("0", "-1", "x")),
    (["train", "expression", "--out", "e"], "--moods", ("no_such.npz", "bad.npz")),
    (["train", "expression", "--out", "e"], "--reward", ("nope",)),
    (["train", "expression", "--out", "e"], "--checkpoint-every", ("-1", "x")),
    (["replay", "--out", "r"], "--participants", BAD_INT),
    (["replay", "--out", "r"], "--annotators", BAD_INT),
    (["replay", "--out", "r"], "--actors", ("1", "0", "-1", "100", "x")),
    (["replay", "--out", "r"], "--statements", ("0", "3")),
    (["replay", "--out", "r"], "--difficulty", BAD_FLOAT),
    (["replay", "--out", "r"], "--seed", ("-1", "x")),
    (["replay", "--out", "r"], "--workers", ("0", "x")),
    (["replay", "--out", "r"], "--batch-size", ("0", "x")),
    (["replay", "--out", "r"], "--updates-per-dialogue", ("-1", "x")),
    (["replay", "--out", "r"], "--epochs-vision", ("0", "x")),
    (["replay", "--out", "r"], "--epochs-audio", ("0",)),
    (["replay", "--out", "r"], "--epochs-joint", ("0",)),
    (["replay", "--out", "r"], "--gwr-epochs", ("0", "x")),
    (["replay", "--out", "r"], "--expression-episodes", ("0", "x")),
    (["replay", "--out", "r"], "--reward", ("nope",)),
    (["replay", "--out", "r", "--live"], "--reward", ("human", "scripted")),
    (["replay", "--out", "r", "--live"], "--participants", ("2",)),
    (["replay", "--out", "r"], "--dataset", ("nope",)),
    (["replay", "--out", "r"], "--data", ("no/such", "empty")),
    (["replay", "--out", "r"], "--training-story", ("no_such.toml", "bad.toml")),
    (["replay", "--out", "r"], "--evaluation-story", ("bad.toml",)),
    (["replay", "--out", "r"], "--appropriateness", ("no_such.json", "bad.json")),
    (["replay", "--out", "r", "--resume"], "--overwrite", ("",)),
    (["replay"], "--out", ("/proc/r", "file.txt")),
]
CASES = [
    pytest.param(base, option, value, id=f"{' '.join(base[:2])} {option}={value!r}")
    for base, option, values in TABLE
    for value in values
]


@pytest.fixture
def workdir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """An empty folder with a few broken files, the cache inside it."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("NICOSIM_CACHE", str(tmp_path / "cache"))
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    (tmp_path / "c.mp4").write_bytes(b"not a video")
    np.savez(tmp_path / "bad.npz", moods=np.array([{"a": 1}], dtype=object))  # pickled
    (tmp_path / "bad.toml").write_text("format = 1\n[[dialogue]]\ntext = 3\n")
    (tmp_path / "bad.json").write_text("{not json")
    (tmp_path / "file.txt").write_text("a file, not a folder")
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "notes.txt").write_text("no RAVDESS names here")
    return tmp_path


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.mark.parametrize(("base", "option", "value"), CASES)
def test_a_bad_value_is_one_line_and_exit_2_leaving_nothing(
    workdir: Path, capsys: pytest.CaptureFixture[str], base: list[str], option: str, value: str
) -> None:
    before = _files(workdir)
    argv = [*base, *([value] if option == "clip" else [option, *value.split()])]
    if option == "--overwrite":
        argv = [*base, option]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own refusal
        code = exc.code
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert "Traceback" not in err
    last = err.splitlines()[-1]
    assert "error:" in last, err
    assert _files(workdir) == before, "a refused command left files"


def test_a_corrupt_npz_says_corrupt_not_allow_pickle(workdir: Path) -> None:
    from affect.expression.moods import load_moods
    from affect.io import SaveFileError

    with pytest.raises(SaveFileError) as info:
        load_moods(workdir / "bad.npz")
    assert "allow_pickle" not in str(info.value)
    assert "corrupt, or not a nicosim." in str(info.value)


def test_render_writes_jpeg_for_jpg(tmp_path: Path) -> None:
    out = tmp_path / "face.jpg"
    assert main(["render", "--size", "64x48", "--out", str(out)]) == 0
    assert out.read_bytes()[:3] == b"\xff\xd8\xff"  # JPEG, not PNG bytes


def test_gym_make_after_import_nicosim_alone() -> None:
    import subprocess
    import sys

    code = (
        "import nicosim, gymnasium as gym\n"
        "env = gym.make('nicosim/Express-v0')\n"
        "print(env.reset(seed=0)[0].shape)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "(5,)"


def test_replay_help_gives_every_options_real_default() -> None:
    from nicosim.cli import build_parser

    parser = build_parser()
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    replay = sub.choices["replay"]
    text = replay.format_help()
    assert "its own" not in text
    for action in replay._actions:
        if action.dest == "help" or action.help == "==SUPPRESS==":  # a deprecated spelling
            continue
        assert action.help, action.dest
        takes_value = action.nargs != 0
        if takes_value and action.dest != "out":
            assert "default" in action.help, action.dest


def test_replay_and_study_offer_every_vision_channel_of_the_network() -> None:
    from affect.perception.mccnn import VISIONS
    from nicosim.cli import build_parser

    (sub,) = [a for a in build_parser()._actions if a.dest == "command"]
    for command in ("replay", "study"):
        (vision,) = [a for a in sub.choices[command]._actions if a.dest == "vision"]
        assert tuple(vision.choices) == VISIONS, command
    with pytest.raises(SystemExit) as refused:  # argparse's usage error, before anything
        main(["study", "--out", "s", "--vision", "cnn"])
    assert refused.value.code == 2


def test_fer2013_without_its_weights_is_one_line_before_anything_is_made(
    workdir: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("NICOSIM_WEIGHTS", str(workdir / "no_weights"))
    before = _files(workdir)
    assert main(["train", "perception", "--out", "p", "--vision", "fer2013"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fer2013_mini_xception.hdf5" in err[0] and "setup.sh" in err[0]
    assert _files(workdir) == before
