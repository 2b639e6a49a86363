"""`nicosim train perception` and `nicosim encode`: outputs, and one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from affect.emotions import EMOTIONS
from affect.io import load_npz
from affect.media import write_mp4
from affect.perception.checkpoint import load_checkpoint
from nicosim.cli import main
from nicosim.training.perception import PerceptionTraining
from tests.support import face_frames, tone


@pytest.fixture(scope="module")
def framed_set(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Three actors x five emotions of small framed clips in the RAVDESS layout."""
    root = tmp_path_factory.mktemp("framed")
    codes = {"neutral": 1, "happiness": 3, "sadness": 4, "anger": 5, "surprise": 8}
    for actor in (1, 2, 3):
        for k, code in enumerate(codes.values()):
            path = root / f"Actor_{actor:02d}" / f"01-01-{code:02d}-01-01-01-{actor:02d}.mp4"
            path.parent.mkdir(parents=True, exist_ok=True)
            frames = face_frames(36, seed=10 * actor + k)
            write_mp4(path, frames, 25.0, tone(1.5, freq=150.0 + 60 * k), 48000)
    return root


@pytest.fixture(scope="module")
def trained(framed_set: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run")
    argv = ["train", "perception", "--dataset", "ravdess", "--data", str(framed_set)]
    argv += ["--out", str(out), "--detector", "none", "--val-fraction", "0.34"]
    argv += ["--epochs-vision", "1", "--epochs-audio", "1", "--epochs-joint", "1"]
    assert main(argv) == 0
    return out


def test_training_writes_checkpoint_metrics_and_images(trained: Path) -> None:
    for name in ("mccnn.pt", "metrics.json", "training_curve.png", "confusion_matrix.png"):
        assert (trained / name).is_file(), name
    m = json.loads((trained / "metrics.json").read_text())
    for key in ("val_accuracy_fused", "val_accuracy_vision", "val_accuracy_audio"):
        assert 0.0 <= m[key] <= 1.0
    assert m["clips_used"] == 15 and m["clips_failed"] == []
    assert len(m["val_actors"]) == 1 and set(m["val_actors"]).isdisjoint(m["train_actors"])
    assert [h["stage"] for h in m["history"]] == ["vision", "audio", "fused"]
    assert (trained / "training_curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    ck = load_checkpoint(trained / "mccnn.pt")
    assert ck.face_config.detector == "none"
    assert not list(trained.glob(".*.tmp"))
    # The default vision channel, and its reading of the one real face (by dlib: a camera clip).
    assert m["vision"] == ck.model.config.vision == PerceptionTraining(out=Path()).vision
    real = m["real_face"]
    assert real["windows"] == 10 and real["frames_without_face"] == 0
    assert (
        m["real_face_happiness"] == real["happiness"] == real["perceived"].count("happiness") / 10
    )
    assert (trained / "real_face" / "astronaut.mp4").is_file()


def test_the_paper_vision_trains_and_encodes(
    framed_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "paper"
    argv = ["train", "perception", "--dataset", "ravdess", "--data", str(framed_set)]
    argv += ["--out", str(out), "--detector", "none", "--val-fraction", "0.34", "--no-real-face"]
    argv += ["--epochs-vision", "1", "--epochs-audio", "1", "--epochs-joint", "1"]
    assert main([*argv, "--vision", "paper"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["vision"] == "paper" and "real_face" not in m
    ck = load_checkpoint(out / "mccnn.pt")
    assert ck.model.config.vision == "paper" and ck.model.fer is None
    clip = next(framed_set.rglob("*.mp4"))
    capsys.readouterr()
    assert main(["encode", str(clip), "--checkpoint", str(out / "mccnn.pt")]) == 0
    assert len(capsys.readouterr().out.splitlines()) == 1 + 3


def test_encode_prints_and_saves(trained: Path, framed_set: Path, tmp_path: Path, capsys) -> None:
    clip = next(framed_set.rglob("*.mp4"))
    out = tmp_path / "enc.npz"
    assert (
        main(["encode", str(clip), "--checkpoint", str(trained / "mccnn.pt"), "--out", str(out)])
        == 0
    )
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:2] == ["time_s", "emotion"] and len(lines) == 1 + 3
    assert lines[1].split()[1] in EMOTIONS
    z = load_npz(out, "nicosim.clip_encoding", 1)
    assert z["features"].shape == (3, 300) and z["features"].dtype == np.float32
    np.testing.assert_allclose(z["probabilities"].sum(1), 1.0, rtol=1e-5)
    np.testing.assert_allclose(z["times"], [0.0, 0.48, 0.96])


def _one_line_error(capsys, fragment: str) -> None:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fragment in err[0], err


def test_errors_are_one_line(trained: Path, framed_set: Path, tmp_path: Path, capsys) -> None:
    ck = str(trained / "mccnn.pt")
    assert main(["encode", str(tmp_path / "nope.mp4"), "--checkpoint", ck]) == 2
    _one_line_error(capsys, "nope.mp4: no such file")
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"junk")
    assert main(["encode", str(tmp_path / "x.mp4"), "--checkpoint", str(bad)]) == 2
    _one_line_error(capsys, "bad.pt: not a readable checkpoint")
    empty = tmp_path / "empty"
    empty.mkdir()
    argv = ["train", "perception", "--dataset", "ravdess", "--data", str(empty)]
    assert main([*argv, "--out", str(tmp_path / "o")]) == 2
    _one_line_error(capsys, "no usable ravdess clip")
    assert main(["train", "perception", "--dataset", "savee", "--out", str(tmp_path / "o")]) == 2
    _one_line_error(capsys, "--data is required for --dataset savee")
    argv = ["train", "perception", "--dataset", "ravdess", "--data", str(framed_set)]
    assert main([*argv, "--out", str(tmp_path / "o"), "--exclude-actors", "03,24"]) == 2
    _one_line_error(capsys, "no actor 24 in ravdess (its actors: 01, 02, 03)")
