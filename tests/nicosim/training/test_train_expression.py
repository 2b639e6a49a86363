"""``nicosim train expression``: outputs, exact resume, human ratings from stdin, bad input."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from affect.expression.ddpg import DDPG
from affect.expression.mood_vectors import save_moods
from affect.expression.replay_buffer import ReplayBuffer
from affect.expression.rewards import SymmetryReward
from affect.io import load_npz
from nicosim.cli import main


def _train(out: Path, *extra: str) -> int:
    return main(["train", "expression", "--out", str(out), "--quiet", *extra])


def _rewards(out: Path) -> np.ndarray:
    return load_npz(out / "progress.npz", "nicosim.expression_progress", 1)["rewards"]


@pytest.mark.slow
def test_resume_continues_exactly(tmp_path: Path) -> None:
    whole, parts = tmp_path / "whole", tmp_path / "parts"
    assert _train(whole, "--episodes", "70", "--no-faces") == 0
    assert _train(parts, "--episodes", "40", "--no-faces") == 0
    assert _train(parts, "--episodes", "70", "--no-faces", "--resume") == 0
    np.testing.assert_array_equal(_rewards(whole), _rewards(parts))
    a, b = DDPG.load(whole / "agent.pt"), DDPG.load(parts / "agent.pt")
    for pa, pb in zip(a.actor.parameters(), b.actor.parameters(), strict=True):
        assert torch.equal(pa, pb)
    buffer = ReplayBuffer.load(parts / "replay_buffer.npz")
    assert len(buffer) == 70
    # What was learnt from is the symmetry reward of each face for its episode's mood.
    n = len(buffer)
    expected = SymmetryReward().batch(buffer.moods[:n], buffer.actions[:n])
    np.testing.assert_allclose(buffer.rewards[:n], expected, atol=1e-6)
    assert np.ptp(expected) > 0.1
    assert (whole / "reward_curve.png").stat().st_size > 1000


@pytest.mark.render
def test_outputs_and_gallery(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    moods = tmp_path / "moods.npz"
    save_moods(moods, np.eye(5))
    assert _train(tmp_path / "run", "--episodes", "12", "--moods", str(moods)) == 0
    printed = capsys.readouterr().out
    assert "average reward of the last 100 episodes" in printed
    faces = sorted(p.name for p in (tmp_path / "run" / "faces").iterdir())
    assert {"anger.png", "happiness.png", "neutral.png", "happiness+neutral.png"} <= set(faces)
    assert "gallery.png" in faces


def test_bad_input_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not an archive")
    assert _train(tmp_path / "a", "--episodes", "3", "--moods", str(bad)) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "bad.npz" in err
    assert _train(tmp_path / "b", "--episodes", "3", "--no-faces") == 0
    assert _train(tmp_path / "b", "--episodes", "5", "--no-faces", "--resume", "--seed", "9") == 2
    assert "another config: seed=0 (expected 9)" in capsys.readouterr().err
    (tmp_path / "b" / "agent.pt").write_bytes(b"truncated")
    assert _train(tmp_path / "b", "--episodes", "5", "--no-faces", "--resume") == 2
    assert "not a readable DDPG checkpoint" in capsys.readouterr().err
    assert _train(tmp_path / "c", "--episodes", "3", "--reward", "human") == 2
    assert "continues a pre-trained agent" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.render
def test_human_ratings_from_stdin_survive_end_of_input(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert _train(out, "--episodes", "40", "--no-faces") == 0
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    cmd = [
        sys.executable,
        "-m",
        "nicosim.cli",
        "train",
        "expression",
        "--out",
        str(out),
        "--reward",
        "human",
        "--episodes",
        "10",
        "--quiet",
    ]
    proc = subprocess.run(
        cmd, input="y\nperhaps\nn\ns\nyes\n", capture_output=True, text=True, env=env, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert "please answer yes, no or skip" in proc.stdout
    assert "stopped: 3 rated faces stored" in proc.stdout
    assert len(list((out / "ratings").glob("face_*.png"))) == 5  # the 5th face was shown, unrated
    buffer = ReplayBuffer.load(out / "replay_buffer.npz")
    assert len(buffer) == 43
    np.testing.assert_array_equal(buffer.rewards[40:43], [1.0, 0.0, 1.0])
    assert DDPG.load(out / "agent.pt").episodes == 44  # the skipped face counts as an episode
