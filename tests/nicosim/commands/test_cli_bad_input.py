"""Bad values for every option of every command: one line on stderr, exit 2, no file left
(issue 12). Every case is refused before any model is built or any frame rendered."""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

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
    # issue 25: refused before the study's folder is made (the folder "s" must not appear)
    (["study", "--out", "s"], "--epochs-audio", ("-7", "0")),
    (["study", "--out", "s"], "--expression-episodes", ("-7", "0")),
    (["study", "--out", "s"], "--model-seed", ("-7",)),
    (["study", "--out", "s"], "--statements", ("-7", "3")),
    (["study"], "--out", ("/proc/nicosim-x", "/proc/a/b", "file.txt")),
    (["encode", "c.mp4"], "--checkpoint", ("pop.pt", "empty.pt", "zip.pt", "key.pt")),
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
    for name, junk in JUNK_CHECKPOINTS.items():
        (tmp_path / name).write_bytes(junk)
    return tmp_path


JUNK_CHECKPOINTS = {
    "pop.pt": b".",  # torch's unpickler: "IndexError: pop from empty list"
    "empty.pt": b"",  # EOFError
    "zip.pt": b"PK\x05\x06" + bytes(18),  # an empty zip archive: torch's RuntimeError
    "key.pt": b"hello world\n",  # KeyError: 101
}
"""Files that are no torch checkpoint, each failing inside torch in its own way."""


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
    from affect.expression.mood_vectors import load_moods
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


# -- issue 25: junk checkpoints, read-only folders, closed pipes, figures ----------------------


@pytest.mark.parametrize("name", sorted(JUNK_CHECKPOINTS))
def test_a_junk_checkpoint_is_named_with_what_was_expected_not_torchs_error(
    workdir: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    from affect.expression.ddpg import DDPG
    from affect.io import SaveFileError

    assert main(["encode", "c.mp4", "--checkpoint", name]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith(f"nicosim encode: error: {name}: not a readable checkpoint (")
    assert "expected the mccnn.pt that `nicosim train perception` writes" in line
    for leak in ("IndexError", "pop from empty list", "KeyError", "Weights only", "EOFError"):
        assert leak not in line
    with pytest.raises(SaveFileError, match=r"expected the agent\.pt") as info:
        DDPG.load(workdir / name)
    assert "pop from empty list" not in str(info.value)


@pytest.fixture
def read_only() -> Iterator[Callable[[Path], Path]]:
    """Makes a folder read-only for this process: ``chattr +i`` as root (who ignores modes),
    else mode 0555; skips the test where neither stops a write."""
    frozen: list[Path] = []

    def make(folder: Path) -> Path:
        if os.geteuid() == 0:
            done = subprocess.run(["chattr", "+i", str(folder)], capture_output=True, text=True)
            if done.returncode != 0:
                pytest.skip(f"chattr +i fails here ({done.stderr.strip()}): root ignores modes")
            frozen.append(folder)
        else:
            folder.chmod(0o555)
        try:
            (folder / ".probe").touch()
        except OSError:
            return folder
        (folder / ".probe").unlink()
        pytest.skip(f"{folder} stays writable (file system without immutable folders)")

    yield make
    for folder in frozen:
        subprocess.run(["chattr", "-i", str(folder)], check=True)


def _one_line(capsys: pytest.CaptureFixture[str], *names: str) -> str:
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err
    (line,) = err.splitlines()
    assert "error:" in line
    for name in names:
        assert name in line, line
    return line


def test_commands_into_a_read_only_folder_are_one_line_before_any_model(
    workdir: Path, read_only: Callable[[Path], Path], capsys: pytest.CaptureFixture[str]
) -> None:
    (workdir / "ro").mkdir()
    ro = read_only(workdir / "ro")
    tiny = ["--participants", "1", "--seeds", "0", "--conditions", "full", "--quiet"]
    assert main(["study", "--out", str(ro / "st"), *tiny]) == 2
    _one_line(capsys, f"--out {ro / 'st'}", "Operation not permitted")
    assert main(["study", "--out", str(ro), *tiny]) == 2  # the folder exists: its lock
    _one_line(capsys, f"cannot write into {ro}", "Operation not permitted")
    assert not (workdir / "cache").exists(), "a model was built before the folder was tried"
    for argv in (
        ["train", "perception", "--out", str(ro / "p"), "--actors", "2"],
        ["tune", "expression", "--out", str(ro / "t"), "--trials", "1"],
        ["replay", "--out", str(ro / "r"), "--participants", "1"],
    ):
        assert main(argv) == 2, argv
        _one_line(capsys, argv[-3], "not permitted")  # argv[-3]: the --out folder
    assert list(ro.iterdir()) == []


def test_a_study_refused_leaves_an_empty_folder_empty(
    workdir: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (workdir / "D").mkdir()
    (workdir / "s.toml").write_text("participants = 1\n[models]\nepochs_audio = 1.5\n")
    cases = [
        (["--epochs-audio", "-7"], "--epochs-audio"),
        (["--expression-episodes", "-7"], "--expression-episodes"),
        (["--model-seed", "-7"], "--model-seed"),
        (["--statements", "-7"], "--statements"),
        (["--config", "s.toml"], "s.toml: [models] epochs_audio: expected a whole"),
    ]
    for bad, named in cases:
        assert main(["study", "--out", "D", *bad]) == 2, bad
        _one_line(capsys, named)
        assert list((workdir / "D").iterdir()) == [], bad
    assert not (workdir / "cache").exists()


def test_annotating_a_read_only_replay_is_one_line(
    tiny_replay: Path,
    tmp_path: Path,
    read_only: Callable[[Path], Path],
    capsys: pytest.CaptureFixture[str],
) -> None:
    out = tmp_path / "replay"
    shutil.copytree(tiny_replay, out)
    read_only(out)
    before = _files(out)
    assert main(["annotate", str(out), "--invite", "1", "--no-serve", "--quiet"]) == 2
    _one_line(capsys, f"cannot write into {out}", "Operation not permitted")
    assert _files(out) == before


def _into_a_closed_pipe(argv: list[str]) -> subprocess.CompletedProcess[str]:
    """``nicosim ARGV | head`` after head has gone: stdout is a pipe nobody reads."""
    r, w = os.pipe()
    os.close(r)
    try:
        cmd = [sys.executable, "-m", "nicosim.cli", *argv]
        return subprocess.run(cmd, stdout=w, stderr=subprocess.PIPE, text=True, timeout=120)
    finally:
        os.close(w)


def test_a_closed_pipe_ends_a_command_quietly() -> None:
    from nicosim.robot.emulator import FirmwareEmulator

    with FirmwareEmulator() as emu:
        done = _into_a_closed_pipe(["face", "--port", emu.port, "--calibrate"])
    assert (done.returncode, done.stderr) == (141, "")  # 128 + SIGPIPE, as a shell's tools


def test_every_command_is_quiet_on_a_closed_pipe(
    workdir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The handling is main's, for every command: one that prints into a closed pipe ends
    with 141 and nothing on stderr (a traceback before)."""
    import io

    from nicosim.cli import build_parser

    (sub,) = [a for a in build_parser()._actions if a.dest == "command"]
    for name in sub.choices:
        r, w = os.pipe()
        os.close(r)
        stdout = io.TextIOWrapper(io.FileIO(w, "w"), write_through=True)
        monkeypatch.setattr(sys, "stdout", stdout)

        def prints(args: Any) -> int:
            print("a line for head")
            return 0

        monkeypatch.setattr(
            "argparse.ArgumentParser.parse_args",
            lambda self, argv=None, namespace=None, n=name: argparse.Namespace(
                command=n, func=prints
            ),
        )
        assert main([name]) == 141, name
        stdout.close()


def test_study_figures_are_stored_rounded_and_few_participants_warned() -> None:
    from nicosim.study.stats import study_statistics

    rows = _study_rows(participants=3, seeds=2)
    stats = study_statistics(rows, ("full", "mimicry"))
    floats: list[float] = []

    def walk(v: Any) -> None:
        if isinstance(v, dict):
            for x in v.values():
                walk(x)
        elif isinstance(v, list):
            for x in v:
                walk(x)
        elif isinstance(v, float) and np.isfinite(v):
            floats.append(v)

    walk(stats)
    assert floats and all(len(repr(f)) <= 10 for f in floats), [
        f for f in floats if len(repr(f)) > 10
    ]
    assert "3 participants" in stats["warning"] and "0.25" in stats["warning"]
    many = study_statistics(_study_rows(participants=6, seeds=1), ("full",))
    assert many["warning"] is None  # 6 differences can reach p = 0.03


def test_stored_figures_drop_the_float_noise_of_the_issue() -> None:
    from nicosim.replay.output.summary import stored_figures

    assert stored_figures({"difference": 5.551115123125783e-17}) == {"difference": 0.0}
    assert stored_figures([0.6099999999999999, -0.09999999999999998]) == [0.61, -0.1]
    assert stored_figures({"wilcoxon_p": 1.23456789e-9}) == {"wilcoxon_p": 1.23457e-9}
    assert stored_figures({"n": 3, "kappa": None, "x": -1e-9}) == {"n": 3, "kappa": None, "x": 0.0}


def _study_rows(participants: int, seeds: int) -> dict[tuple[str, int, str], list[Any]]:
    """Hand-made logs of a study: 10 evaluation and 3 training dialogues per run, ratings drawn
    so that means over seeds and paired differences are not exact binary fractions."""
    rng = np.random.default_rng(7)
    rows: dict[tuple[str, int, str], list[Any]] = {}
    for cond in ("full", "mimicry"):
        for seed in range(seeds):
            for i in range(participants):
                run = []
                for step in range(13):
                    mood = rng.dirichlet(np.ones(5)).tolist()
                    code = rng.uniform(-1, 1, 16).tolist()
                    run.append(
                        {
                            "phase": "training" if step < 3 else "evaluation",
                            "step": step,
                            "portrayed": ("happiness", "anger", "sadness")[step % 3],
                            "status": "ok",
                            "participant_rating": bool(rng.random() < 0.6),
                            "annotator_mean": float(rng.integers(0, 11)) / 10,
                            "mood": mood,
                            "perceived": ["anger", "happiness"][step % 2 :],
                            "code": code,
                            "shown": "anger",
                            "baseline": {"code": code[::-1], "shown": "sadness"},
                        }
                    )
                rows[(cond, seed, f"P{i + 1}")] = run
    return rows


def test_the_study_prints_its_conditions_table_and_warns_when_few(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """What ``nicosim study`` says at the end: the page's table of conditions, the warning."""
    from affect.io import write_json
    from nicosim.study import execute, report
    from nicosim.study.stats import study_statistics

    stats = study_statistics(_study_rows(participants=2, seeds=1), ("full", "mimicry"))

    def fake_report(out: Path, study: Any, result: Any) -> Path:
        write_json(out / "summary.json", {"statistics": stats})
        return out / "index.html"

    monkeypatch.setattr(execute, "run_study", lambda out, *a, **k: None)
    monkeypatch.setattr(report, "write_study_report", fake_report)
    assert main(["study", "--out", str(tmp_path / "s"), "--conditions", "full,mimicry"]) == 0
    out, err = capsys.readouterr()
    header, *lines = out.strip().splitlines()
    assert header.split("  ")[0] == "condition" and "kappa (median)" in header
    assert [ln.split()[0] for ln in lines[:2]] == ["full", "mimicry"]
    full = stats["conditions"]["full"]["appropriateness"]
    assert f"{full['mean']:.3f} [{full['ci95'][0]:.3f}, {full['ci95'][1]:.3f}]" in lines[0]
    assert "p = " in lines[1] and lines[-1] == f"open {tmp_path / 's' / 'index.html'}"
    assert "warning: 2 participants" in err


def test_the_replays_headline_prints_rounded_figures(capsys: pytest.CaptureFixture[str]) -> None:
    from nicosim.replay.output.report import _print_headline

    overall = {
        "baseline_appropriateness": 0.7000000000000001,
        "appropriateness": 0.6099999999999999,
        "kappa": 0.7844827586206896,
    }
    _print_headline({"overall": overall}, {"mixed_share": None}, {"realtime_factor": 2.0})
    err = capsys.readouterr().err
    assert "pre-trained 0.70, after online training 0.61; kappa 0.78" in err


def test_a_replays_summary_stores_its_figures_rounded(tiny_replay: Path) -> None:
    import re

    text = (tiny_replay / "summary.json").read_text()
    assert not re.findall(r"-?\d+\.\d{7,}", text)  # 6 decimals at most: no float noise


def test_the_study_page_and_summary_carry_the_few_participants_warning(tmp_path: Path) -> None:
    import dataclasses
    import json
    import re

    from nicosim.participants.population import draw_participants
    from nicosim.study.config import STUDY_REPLAY, StudyConfig
    from nicosim.study.execute import StudyResult
    from nicosim.study.report import CONDITIONS_HEADER, write_study_report

    replay = dataclasses.replace(STUDY_REPLAY, participants=2)
    study = StudyConfig(conditions=("full", "mimicry"), seeds=(0,), replay=replay)
    users = {u.pid: u for u in draw_participants(study.population, 2, 0)}
    result = StudyResult(_study_rows(participants=2, seeds=1), users, 2, {}, None)  # type: ignore[arg-type]
    page = write_study_report(tmp_path, study, result).read_text()
    assert "Few participants" in page and "2 participants: the intervals" in page
    assert all(h in page for h in CONDITIONS_HEADER)
    text = (tmp_path / "summary.json").read_text()
    assert json.loads(text)["statistics"]["warning"].startswith("2 participants")
    assert not re.findall(r"-?\d+\.\d{7,}", text)  # 6 decimals at most: no float noise
