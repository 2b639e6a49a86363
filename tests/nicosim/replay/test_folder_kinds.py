"""A folder says what made it (``nicosim.folders``): every other command refuses it in one line
(exit 2), and nothing in it changes."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from nicosim.cli import main
from nicosim.errors import InvalidInput
from nicosim.folders import (
    KIND_FILE,
    LOCK_FILE,
    SIGNS,
    check_folder_kind,
    claim_folder,
    folder_kind,
    hold_folder,
)
from tests.support import tiny_args

# What each command leaves in its folder (the bytes do not matter, only that they stay).
FILES = {
    "replay": [
        *("settings.json", "summary.json", "index.md", "index.html", "appropriateness.png"),
        *("P1/log.jsonl", "P1/video.mp4", LOCK_FILE),
    ],
    "study": [
        *("study.json", "summary.json", "index.md", "index.html", "learning.png"),
        *("runs/full/seed-0/P1/log.jsonl", LOCK_FILE),
    ],
    "gallery": [
        *("index.md", "gallery.png", "faces.mp4"),
        *("faces/happiness_leds.txt", "faces/happiness_front.png"),
    ],
    "tuning": ["tune.journal", "trials.csv", "best.json", ".nicosim-tune.lock"],
}


def _made(root: Path, kind: str, marked: bool) -> Path:
    """A finished-looking folder of ``kind`` (with its marker, or as made before markers)."""
    out = root / f"{kind}-{'marked' if marked else 'old'}"
    for rel in FILES[kind]:
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        (out / rel).write_text(f"{kind}: {rel}\n")
    if marked:
        (out / KIND_FILE).write_text(json.dumps({"kind": kind, "format": 1}))
    return out


def _snapshot(out: Path) -> dict[str, tuple[bytes, int]]:
    """Every file's bytes and mtime; the lock file only by name (it records its last holder)."""
    return {
        str(p.relative_to(out)): (b"", 0)
        if p.name == LOCK_FILE
        else (p.read_bytes(), p.stat().st_mtime_ns)
        for p in sorted(out.rglob("*"))
        if p.is_file()
    }


def _refused(capsys: pytest.CaptureFixture[str], argv: list[str], out: Path, made: str) -> str:
    before = _snapshot(out)
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # one line, no traceback
    assert str(out) in lines[0] and f"`nicosim {made}`" in lines[0]
    assert "choose another --out folder" in lines[0]
    assert _snapshot(out) == before  # nothing written, touched or removed
    return lines[0]


@pytest.fixture(params=[True, False], ids=["marked", "made-before-markers"])
def marked(request: pytest.FixtureRequest) -> bool:
    return bool(request.param)


def test_replay_refuses_a_study_and_a_gallery(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], marked: bool
) -> None:
    args = tiny_args(tmp_path, tmp_path / "cache")
    study = _made(tmp_path, "study", marked)
    line = _refused(capsys, ["replay", "--out", str(study), *args], study, "study")
    assert "holds a study" in line and "`nicosim replay` does not write into it" in line
    for flags in (["--overwrite"], ["--resume-if-any"]):
        _refused(capsys, ["replay", "--out", str(study), *args, *flags], study, "study")
    gallery = _made(tmp_path, "gallery", marked)
    line = _refused(capsys, ["replay", "--out", str(gallery), *args], gallery, "demo")
    assert "holds a face gallery" in line
    tuning = _made(tmp_path, "tuning", marked)
    _refused(capsys, ["replay", "--out", str(tuning), *args], tuning, "tune")
    assert not (tmp_path / "cache").exists()  # refused before any model was built


def test_study_refuses_a_replay_and_a_gallery(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], marked: bool
) -> None:
    design = tmp_path / "study.toml"
    design.write_text('format = 1\nconditions = ["full"]\nparticipants = 1\nseeds = [0]\n')
    argv = ["--config", str(design), "--cache", str(tmp_path / "cache"), "--quiet"]
    replay = _made(tmp_path, "replay", marked)
    line = _refused(capsys, ["study", "--out", str(replay), *argv], replay, "replay")
    assert "holds a replay" in line and "`nicosim study` does not write into it" in line
    gallery = _made(tmp_path, "gallery", marked)
    _refused(capsys, ["study", "--out", str(gallery), *argv], gallery, "demo")
    assert not (gallery / LOCK_FILE).exists()  # refused before the lock file was made
    assert not (tmp_path / "cache").exists()


def test_the_demo_and_tune_refuse_a_replay(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], marked: bool
) -> None:
    replay = _made(tmp_path, "replay", marked)
    _refused(capsys, ["demo", "--out", str(replay)], replay, "replay")
    study = _made(tmp_path, "study", marked)
    _refused(capsys, ["demo", "--out", str(study)], study, "study")
    _refused(capsys, ["tune", "expression", "--out", str(replay)], replay, "replay")


def test_claim_marks_a_new_folder_and_accepts_its_own_kind(tmp_path: Path) -> None:
    out = tmp_path / "new" / "replay"
    assert folder_kind(out) is None
    claim_folder(out, "replay")
    assert json.loads((out / KIND_FILE).read_text()) == {"kind": "replay", "format": 1}
    stamp = (out / KIND_FILE).stat().st_mtime_ns
    claim_folder(out, "replay")  # its own kind: accepted, the marker kept
    assert (out / KIND_FILE).stat().st_mtime_ns == stamp
    with pytest.raises(InvalidInput, match=r"holds a replay \(made by `nicosim replay`\)"):
        claim_folder(out, "study")
    empty = tmp_path / "empty"
    empty.mkdir()
    claim_folder(empty, "gallery")  # an empty folder is anyone's
    assert folder_kind(empty) == "gallery"


def test_an_old_folder_is_recognised_by_its_files_and_marked_by_its_own_command(
    tmp_path: Path,
) -> None:
    for kind in FILES:
        out = _made(tmp_path, kind, marked=False)
        assert folder_kind(out) == kind
        claim_folder(out, kind)
        assert json.loads((out / KIND_FILE).read_text())["kind"] == kind
    assert {k for k, _ in SIGNS} == set(FILES)


def test_sign_file_names_are_the_commands_own() -> None:
    """folders.py names the files of layers above it: they must stay those layers' names."""
    from nicosim.replay.log import SETTINGS_JSON
    from nicosim.study.execute import STUDY_JSON
    from nicosim.tune.run import JOURNAL, LOCK

    signs = dict(SIGNS)
    assert signs["study"] == (STUDY_JSON,) and signs["replay"] == (SETTINGS_JSON,)
    assert signs["tuning"] == (JOURNAL, LOCK)


def test_a_bad_marker_is_named(tmp_path: Path) -> None:
    out = tmp_path / "o"
    out.mkdir()
    (out / KIND_FILE).write_text('{"kind": ["replay"]}')
    with pytest.raises(InvalidInput, match=r"\.nicosim-folder: not a nicosim folder marker"):
        check_folder_kind(out, "replay")


def test_a_refused_hold_leaves_no_folder_and_a_failed_first_run_frees_it(tmp_path: Path) -> None:
    out = tmp_path / "o"
    with pytest.raises(RuntimeError), hold_folder(out):
        claim_folder(out, "study")
        raise RuntimeError("models failed")
    assert not out.exists()  # the marker and the lock went with the folder
    gallery = _made(tmp_path, "gallery", marked=True)
    with pytest.raises(InvalidInput, match="holds a face gallery"), hold_folder(gallery):
        pass
    assert not (gallery / LOCK_FILE).exists()


def test_a_finished_replay_is_refused_by_a_study_and_the_demo(
    tiny_replay: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The real thing: a finished tiny replay, its pages and summary kept byte for byte."""
    out = tmp_path / "replay"
    shutil.copytree(tiny_replay, out)
    for p in [out, *out.rglob("*")]:
        p.chmod(p.stat().st_mode | 0o200)  # the fixture is read-only; its copy is not
    assert folder_kind(out) == "replay"
    design = tmp_path / "study.toml"
    design.write_text('format = 1\nconditions = ["full"]\nparticipants = 1\nseeds = [0]\n')
    argv = ["study", "--out", str(out), "--config", str(design), "--quiet"]
    _refused(capsys, [*argv, "--cache", str(tmp_path / "cache")], out, "replay")
    _refused(capsys, ["demo", "--out", str(out)], out, "replay")


def test_the_demo_marks_its_gallery_and_a_replay_refuses_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from nicosim.demo import run_demo

    gallery = tmp_path / "out" / "faces"
    run_demo(gallery, size=(160, 120), seconds_per=0.2)
    assert json.loads((gallery / KIND_FILE).read_text()) == {"kind": "gallery", "format": 1}
    args = tiny_args(tmp_path, tmp_path / "cache")
    _refused(capsys, ["replay", "--out", str(gallery), *args], gallery, "demo")
    run_demo(gallery, size=(160, 120), seconds_per=0.2)  # its own folder: written again
