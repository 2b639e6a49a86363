"""Issue 33 item 8: the replay's bar says what it is doing once every dialogue is counted (the
last videos and the pages are still being written), and an interrupted study prints the
command that continues it."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import pytest
from tqdm import tqdm

from nicosim.cli import main
from nicosim.replay.run import WRITING, _StagedBar
from nicosim.rerun import typed_command


def _bar(total: int, initial: int = 0) -> tuple[tqdm, io.StringIO]:
    screen = io.StringIO()
    return tqdm(total=total, initial=initial, file=screen, mininterval=0), screen


def test_the_bar_says_the_pages_are_written_once_every_dialogue_is_counted() -> None:
    bar, screen = _bar(3)
    staged = _StagedBar(bar, 3)
    staged.update(1)
    staged.update(1)
    assert WRITING not in screen.getvalue()
    staged.update(1)
    assert screen.getvalue().rstrip().endswith(f"{WRITING}]")  # the bar's last line
    bar.close()


def test_a_finished_replay_resumed_says_it_at_once() -> None:
    bar, screen = _bar(3, initial=3)
    _StagedBar(bar, 3)
    assert WRITING in screen.getvalue()
    bar.close()
    quiet = tqdm(total=3, initial=3, disable=True)
    _StagedBar(quiet, 3).update(1)  # a disabled bar (--quiet) is left as it is


def test_the_command_to_rerun_is_the_one_typed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "argv", ["/usr/bin/nicosim", "study", "--out", "my study"])
    assert typed_command("study", "-") == "nicosim study --out 'my study'"
    assert typed_command("replay", "fallback") == "fallback"  # started by another command


def test_an_interrupted_study_prints_the_command_that_continues_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import nicosim.study.execute

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(nicosim.study.execute, "run_study", interrupted)
    argv = ["study", "--out", str(tmp_path / "study"), "--seeds", "0", "--quiet"]
    monkeypatch.setattr(sys, "argv", ["nicosim", *argv])
    assert main(argv) == 130
    err = capsys.readouterr().err
    assert f"`nicosim study --out {tmp_path / 'study'} --seeds 0 --quiet` continues" in err
    assert err.rstrip().endswith("nicosim study: interrupted")
