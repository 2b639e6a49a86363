"""Shared test set-up: choose the off-screen GL back-end before any test imports MuJoCo.

MuJoCo reads MUJOCO_GL once, at import; importing nicosim first sets it (respecting a value
the caller set, else EGL, else OSMesa).
"""

from __future__ import annotations

from pathlib import Path

import pytest

import nicosim  # noqa: F401


@pytest.fixture(scope="session")
def tiny_models(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A model cache of the tiny models the end-to-end tests replay with, built once per
    session; a test copies it (``shutil.copytree``) before it adds to it or breaks it.

    The settings are those of ``TINY_MODEL_OPTIONS`` (the replay's options that make them).
    """
    from nicosim.replay.models import ModelsConfig, ensure_models

    cache = tmp_path_factory.mktemp("tiny-models") / "cache"
    config = ModelsConfig(
        actors=2,
        statements=1,
        epochs_vision=1,
        epochs_audio=1,
        epochs_joint=1,
        gwr_epochs=3,
        expression_episodes=40,
    )
    ensure_models(cache, config, progress=False)
    return cache


TINY_MODEL_OPTIONS = ["--actors", "2", "--statements", "1", "--epochs-vision", "1",
                      "--epochs-audio", "1", "--epochs-joint", "1", "--gwr-epochs", "3",
                      "--expression-episodes", "40"]  # fmt: skip
"""``nicosim replay`` options whose models are :func:`tiny_models`'s."""
