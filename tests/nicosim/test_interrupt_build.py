"""Ctrl-C while a replay's models are built (issue 33 item 4): the replay says before the build
which models it builds, why and about how long; interrupted, it says that the model build was
interrupted and to run the same command again (not ``--resume``: there is no replay yet), and
leaves no half-built model folder in the cache, nor the replay's folder."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from nicosim.cache.models import COMPLETE_JSON
from tests.support import ROOT, tiny_args

pytestmark = pytest.mark.slow


def test_sigint_during_a_model_build_leaves_no_half_built_model(tmp_path: Path) -> None:
    cache, out = tmp_path / "cache", tmp_path / "out"
    cmd = [sys.executable, "-m", "nicosim.cli", "replay", "--out", str(out)]
    cmd += tiny_args(tmp_path, cache)
    err = tmp_path / "stderr"
    env = os.environ | {"PYTHONPATH": str(ROOT), "PYTHONUNBUFFERED": "1"}
    with err.open("w") as fh:
        proc = subprocess.Popen(cmd, env=env, stdout=fh, stderr=fh, start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while not list(cache.glob("perception-*/*")):  # the perception's build has begun
            assert proc.poll() is None, err.read_text()
            assert time.monotonic() < deadline, "the build never started"
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)  # Ctrl-C, to the main process alone
        code = proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = err.read_text()
    assert code == 128 + signal.SIGINT, text
    assert "Traceback" not in text, text
    before = text.index("building the perception and expression models")
    assert "about 3 min" in text[before:] and "model seed 0" in text[before:]
    note = text[text.index("interrupted: ") :]
    assert "the model build was interrupted" in note
    assert "run the same command again" in note and "--resume" not in note
    assert "every completed dialogue is saved" not in text
    built = [*cache.glob("perception-*"), *cache.glob("expression-*")]
    half = [p.name for p in built if p.is_dir() and not (p / COMPLETE_JSON).is_file()]
    assert half == [], "a half-built model was left in the cache"
    assert not out.exists()
