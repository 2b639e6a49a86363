"""Shared test set-up: choose the off-screen GL back-end before any test imports MuJoCo.

MuJoCo reads MUJOCO_GL once, at import; importing nicosim first sets it (respecting a value
the caller set, else EGL, else OSMesa).

Session fixtures: ``tiny_models`` (the tiny models, built once), ``tiny_replay`` (a finished
tiny replay on them, its cache beside it) and the annotators' study made from it
(``tiny_study_source``; ``tiny_study`` a copy per test).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import pytest

import nicosim  # noqa: F401


@pytest.fixture(scope="session")
def tiny_models(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A model cache of the tiny models the end-to-end tests replay with, built once per
    session; a test copies it (``shutil.copytree``) before it adds to it or breaks it.

    The settings are those of ``TINY_MODEL_OPTIONS`` (the replay's options that make them).
    """
    from nicosim.replay.models import ensure_models

    cache = tmp_path_factory.mktemp("tiny-models") / "cache"
    ensure_models(cache, tiny_models_config(), progress=False)
    return cache


TINY_MODEL_OPTIONS = ["--actors", "2", "--statements", "1", "--epochs-vision", "1",
                      "--epochs-audio", "1", "--epochs-joint", "1", "--gwr-epochs", "3",
                      "--expression-episodes", "40"]  # fmt: skip
"""``nicosim replay`` options whose models are :func:`tiny_models`'s."""


@pytest.fixture(scope="session")
def tiny_replay(tmp_path_factory: pytest.TempPathFactory, tiny_models: Path) -> Path:
    """A finished tiny replay (``tests/tiny_replay.py``), without videos; read-only. Its cache
    (a copy of :func:`tiny_models`, with the participants' recordings) is ``OUT/../cache``."""
    from nicosim.cli import main
    from tests.tiny_replay import tiny_args

    root = tmp_path_factory.mktemp("tiny_replay")
    shutil.copytree(tiny_models, root / "cache")
    out = root / "out"
    args = tiny_args(root, root / "cache")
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


def tiny_models_config() -> Any:
    """The :class:`~nicosim.replay.models.ModelsConfig` of :func:`tiny_models`."""
    from nicosim.replay.models import ModelsConfig

    return ModelsConfig(
        actors=2,
        statements=1,
        epochs_vision=1,
        epochs_audio=1,
        epochs_joint=1,
        gwr_epochs=3,
        expression_episodes=40,
    )
