"""Shared test set-up: choose the off-screen GL back-end before any test imports MuJoCo.

MuJoCo reads MUJOCO_GL once, at import; importing nicosim first sets it (respecting a value
the caller set, else EGL, else OSMesa).

Session fixtures: ``tiny_cache`` (one models cache for every tiny replay of the session, so
the tiny models are trained once), ``tiny_replay`` (a finished tiny replay) and the
annotators' study made from it (``tiny_study_source``; ``tiny_study`` a copy per test).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import nicosim  # noqa: F401


@pytest.fixture(scope="session")
def tiny_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The models cache of the session's tiny replays (filled by the first one)."""
    return tmp_path_factory.mktemp("tiny_cache")


@pytest.fixture(scope="session")
def tiny_replay(tmp_path_factory: pytest.TempPathFactory, tiny_cache: Path) -> Path:
    """A finished tiny replay (``tests/tiny_replay.py``), without videos; read-only."""
    from nicosim.cli import main
    from tests.tiny_replay import tiny_args

    root = tmp_path_factory.mktemp("tiny_replay")
    out = root / "out"
    args = tiny_args(root, tiny_cache)
    assert main(["replay", "--out", str(out), "--workers", "1", "--no-video", *args]) == 0
    return out


@pytest.fixture(scope="session")
def tiny_study_source(tiny_replay: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of the tiny replay with its annotators' study made; read-only (copy it)."""
    from nicosim.study.study import Study

    out = tmp_path_factory.mktemp("tiny_study") / "out"
    shutil.copytree(tiny_replay, out)
    Study.create(out, progress=False).close()
    return out


@pytest.fixture
def tiny_study(tiny_study_source: Path, tmp_path: Path) -> Path:
    """A fresh copy of the tiny replay and its study, for one test to change."""
    out = tmp_path / "out"
    shutil.copytree(tiny_study_source, out)
    return out
