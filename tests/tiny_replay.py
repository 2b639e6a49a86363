"""The smallest real replay: tiny models, two participants, a 4-dialogue training story and a
2-dialogue evaluation story (the settings of test_replay.py's fixture)."""

from __future__ import annotations

from pathlib import Path

from tests.conftest import TINY_MODEL_OPTIONS

TRAIN = [
    ("happiness", "I won the garden prize!"),
    ("anger", "They cut down my tree!"),
    ("sadness", "My old dog is very ill."),
    ("anger", "Nobody listens to us!"),
]
EVAL = [("sadness", "I miss my grandmother."), ("happiness", "We are going on holiday!")]


def write_story(path: Path, title: str, items: list[tuple[str, str]]) -> Path:
    """A story file of (emotion, text) dialogues of 5 s."""
    text = f'format = 1\ntitle = "{title}"\n'
    for emotion, line in items:
        text += f'\n[[dialogue]]\ntext = "{line}"\nemotion = "{emotion}"\nduration = 5.0\n'
    path.write_text(text)
    return path


def tiny_args(root: Path, cache: Path) -> list[str]:
    """``nicosim replay`` options for the tiny replay (stories written into ``root``)."""
    return [
        "--cache", str(cache),
        "--training-story", str(write_story(root / "train.toml", "Train", TRAIN)),
        "--evaluation-story", str(write_story(root / "eval.toml", "Eval", EVAL)),
        "--participants", "2", *TINY_MODEL_OPTIONS,
        "--updates-per-dialogue", "10", "--annotators", "4", "--quiet",
    ]  # fmt: skip


def kill_after(cmd: list[str], progress: Path, done: int) -> int:
    """Run the replay ``cmd`` in a process of its own, SIGKILL it (no chance to clean up:
    mid-dialogue, mid-write) once ``progress`` says ``done`` dialogues are saved; return how
    many were saved when it died."""
    import json
    import os
    import signal
    import subprocess
    import time

    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env=os.environ | {"PYTHONUNBUFFERED": "1"})  # fmt: skip
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if progress.is_file() and json.loads(progress.read_text())["done"] >= done:
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    saved: int = json.loads(progress.read_text())["done"]
    return saved
