"""nicosim.replay.run's per-process perception: loaded once, reloaded when its file changes."""

from __future__ import annotations

import os
import threading
from pathlib import Path
from typing import Any

import torch

from affect.perception.audio import AudioConfig
from affect.perception.checkpoint import save_checkpoint
from affect.perception.faces import FaceConfig
from affect.perception.mccnn import MCCNN, MCCNNConfig
from nicosim.replay.run import _perception


def _checkpoint(path: Path, seed: int) -> None:
    torch.manual_seed(seed)
    save_checkpoint(path, MCCNN(MCCNNConfig()), FaceConfig(detector="none"), AudioConfig())


def test_perception_is_loaded_once_and_again_when_its_checkpoint_changes(tmp_path: Path) -> None:
    path = tmp_path / "mccnn.pt"
    _checkpoint(path, 0)
    first = _perception(path)
    assert _perception(path) is first  # the next run of this process reuses it
    faces, mels = torch.rand(2, 3, 64, 64), torch.randn(2, 64, 65)
    before = first.checkpoint.model.encode(faces, mels)[0]

    _checkpoint(path, 1)  # a rebuilt model under the same path (written atomically)
    second = _perception(path)
    assert second is not first
    assert not torch.equal(second.checkpoint.model.encode(faces, mels)[0], before)

    # Same bytes, touched: loaded again rather than trusted.
    os.utime(path, ns=(path.stat().st_atime_ns, path.stat().st_mtime_ns + 1))
    assert _perception(path) is not second

    other: list[Any] = []
    t = threading.Thread(target=lambda: other.append(_perception(path)))
    t.start()
    t.join()
    assert other[0] is not _perception(path)  # each thread has its own
