"""``--resume`` with nothing to continue is refused; ``--resume-if-any`` starts or continues;
the closing ``open ...`` line pastes into a shell (issue 25, items 1 and 8)."""

from __future__ import annotations

import shlex
import shutil
from pathlib import Path

import pytest

from nicosim.cli import main
from tests.support import TINY_MODEL_OPTIONS, tiny_args, tiny_models_config


@pytest.mark.parametrize("there", [False, True], ids=["no folder", "empty folder"])
def test_resume_with_no_replay_to_continue_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], there: bool
) -> None:
    out = tmp_path / "nothere"
    if there:
        out.mkdir()
    # Tiny models in a cache of its own: were it not refused, it would not build the default
    # models into the user's cache.
    small = ["--cache", str(tmp_path / "cache"), *TINY_MODEL_OPTIONS, "--participants", "1"]
    assert main(["replay", "--out", str(out), "--resume", "--no-video", *small]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert f"--resume: no replay in {out} to continue" in err and "--resume-if-any" in err
    assert out.is_dir() == there and (not there or not any(out.iterdir()))  # nothing written


def test_the_library_refuses_a_resume_with_nothing_to_continue(tmp_path: Path) -> None:
    from nicosim.errors import InvalidInput
    from nicosim.replay import ReplayConfig, run_replay

    with pytest.raises(InvalidInput, match=r"no replay in .* to continue"):
        config = ReplayConfig(participants=1, cache=str(tmp_path), models=tiny_models_config())
        run_replay(tmp_path / "none", config, resume=True, progress=False)
    assert not (tmp_path / "none").exists()


def test_resume_if_any_contradicts_overwrite(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", "--out", "x", "--resume-if-any", "--overwrite"]) == 2
    assert "--resume-if-any and --overwrite contradict" in capsys.readouterr().err


def test_open_hint_quotes_each_path_for_a_shell() -> None:
    from nicosim.commands import open_hint

    assert open_hint(Path("out/index.html")) == "open out/index.html"
    line = open_hint(Path("my runs/it's/index.html"), Path("a b/trials.png"))
    assert shlex.split(line) == ["open", "my runs/it's/index.html", "and", "a b/trials.png"]


@pytest.mark.slow
def test_resume_if_any_starts_a_replay_then_continues_it(
    tmp_path: Path, tiny_models: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    shutil.copytree(tiny_models, tmp_path / "cache")
    out = tmp_path / "my replay"  # a space: the closing line must still paste into a shell
    tiny = tiny_args(tmp_path, tmp_path / "cache")
    argv = [
        "replay",
        "--out",
        str(out),
        "--resume-if-any",
        *tiny,
        "--participants",
        "1",
        "--workers",
        "1",
        "--no-video",
    ]
    assert main(argv) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert shlex.split(last) == ["open", str(out / "index.html")] and (out / "index.html").is_file()
    log = (out / "P1" / "log.jsonl").read_text()
    # Again: the replay is there, so it is continued (finished: only its pages are refreshed),
    # where a plain run would refuse the folder.
    assert main(argv) == 0
    assert (out / "P1" / "log.jsonl").read_text() == log
    assert main(argv[:3] + argv[4:]) == 2
    assert "pass --resume to continue it" in capsys.readouterr().err
