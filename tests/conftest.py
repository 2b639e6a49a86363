"""Shared test set-up.

Session fixtures: ``tiny_models`` (the tiny models, built once), ``tiny_replay`` (a finished
tiny replay on them, its cache beside it) and the annotators' study made from it
(``tiny_study_source``; ``tiny_study`` a copy per test). Under pytest-xdist (``scripts/test.sh``
runs two worker processes) each is built once for all workers: the first worker to need it
builds it under a lock, in the run's shared temporary folder, and the others wait and reuse it.
"""

from __future__ import annotations

import fcntl
import os
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest


def _shared(factory: pytest.TempPathFactory, name: str, build: Callable[[Path], None]) -> Path:
    """``ROOT/name``, built by ``build(folder)`` once per test run, whichever worker asks first.

    Without xdist ROOT is this session's temporary folder; with it, the folder all workers of
    the run share (the parent of each worker's own). A ``.done`` mark, written last, says the
    folder is complete; the lock makes the other workers wait for it.
    """
    base = factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    folder = root / f"shared-{name}"
    with (root / f".shared-{name}.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (folder / ".done").is_file():
            shutil.rmtree(folder, ignore_errors=True)  # a worker that died half-way
            folder.mkdir()
            build(folder)
            (folder / ".done").touch()
    return folder


@pytest.fixture(scope="session")
def tiny_models(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A model cache of the tiny models the end-to-end tests replay with, built once per
    session; a test copies it (``shutil.copytree``) before it adds to it or breaks it.

    The settings are those of ``TINY_MODEL_OPTIONS`` (the replay's options that make them).
    """
    from nicosim.cache.models import ensure_models
    from tests.support import tiny_models_config

    def build(folder: Path) -> None:
        ensure_models(folder / "cache", tiny_models_config(), progress=False)

    return _shared(tmp_path_factory, "tiny-models", build) / "cache"


@pytest.fixture(scope="session")
def tiny_replay(tmp_path_factory: pytest.TempPathFactory, tiny_models: Path) -> Path:
    """A finished tiny replay (``tests.support.tiny_args``), without videos; read-only. Its cache
    (a copy of :func:`tiny_models`, with the participants' recordings) is ``OUT/../cache``."""
    from nicosim.cli import main
    from tests.support import tiny_args

    def build(root: Path) -> None:
        shutil.copytree(tiny_models, root / "cache")
        args = tiny_args(root, root / "cache")
        out = str(root / "out")
        assert main(["replay", "--out", out, "--workers", "1", "--no-video", *args]) == 0

    return _shared(tmp_path_factory, "tiny-replay", build) / "out"


@pytest.fixture(scope="session")
def tiny_study_source(tiny_replay: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of the tiny replay with its annotators' study made; read-only (copy it)."""
    from nicosim.web.study import Study

    def build(root: Path) -> None:
        shutil.copytree(tiny_replay, root / "out")
        Study.create(root / "out", progress=False).close()

    return _shared(tmp_path_factory, "tiny-study", build) / "out"


@pytest.fixture
def tiny_study(tiny_study_source: Path, tmp_path: Path) -> Path:
    """A fresh copy of the tiny replay and its study, for one test to change."""
    out = tmp_path / "out"
    shutil.copytree(tiny_study_source, out)
    return out
