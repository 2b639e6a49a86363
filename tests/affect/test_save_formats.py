"""One style of save-format tag (``nicosim.<what>``), and files with the older tags still load."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from affect.expression.ddpg import CHECKPOINT_FORMAT, DDPG, DDPGConfig
from affect.expression.mood_vectors import MOOD_FILE_FORMAT, load_moods
from affect.expression.replay_buffer import BUFFER_FORMAT, ReplayBuffer
from affect.gwr import FORMAT as GWR_FORMAT
from affect.intrinsic.user import IntrinsicEmotions
from affect.io import LEGACY_FORMATS, SaveFileError, load_npz, same_format, save_npz
from affect.perception.checkpoint import FORMAT as MCCNN_FORMAT
from nicosim.cache.perception import FORMAT as PERCEPTION_CACHE_FORMAT
from nicosim.replay.state import FORMAT as PROGRESS_FORMAT
from nicosim.training.expression import PROGRESS_FORMAT as TRAINING_FORMAT


def test_every_format_name_has_the_one_style() -> None:
    names = [CHECKPOINT_FORMAT, MOOD_FILE_FORMAT, BUFFER_FORMAT, GWR_FORMAT, MCCNN_FORMAT]
    names += [PROGRESS_FORMAT, TRAINING_FORMAT, IntrinsicEmotions.FORMAT, PERCEPTION_CACHE_FORMAT]
    names += list(LEGACY_FORMATS.values())
    for name in names:
        head, _, what = name.partition(".")
        assert head == "nicosim" and what and what.replace("_", "").isalpha(), name
    assert not set(LEGACY_FORMATS) & set(LEGACY_FORMATS.values())


def test_an_archive_with_an_old_tag_loads(tmp_path: Path) -> None:
    old = tmp_path / "moods.npz"
    moods = np.full((3, 5), 0.2)
    save_npz(old, "affect.moods", 1, {"moods": moods})  # as version 0.1 wrote it
    np.testing.assert_allclose(load_moods(old), moods)
    buffer = ReplayBuffer(8)
    buffer.add(np.full(5, 0.2), np.zeros(16, np.float32), 0.5)
    path = tmp_path / "buffer.npz"
    buffer.save(path)
    data = dict(np.load(path))
    data["__format__"] = np.array("affect.expression.replay_buffer")
    np.savez(path, **data)
    assert len(ReplayBuffer.load(path)) == 1


def test_a_checkpoint_with_an_old_tag_loads(tmp_path: Path) -> None:
    agent = DDPG(DDPGConfig(seed=3))
    path = tmp_path / "agent.pt"
    agent.save(path)
    state = torch.load(path, weights_only=True)
    state["format"] = "affect.expression.ddpg"
    torch.save(state, path)
    mood = np.full(5, 0.2, np.float32)
    np.testing.assert_array_equal(DDPG.load(path).act(mood), agent.act(mood))


def test_another_format_is_still_refused(tmp_path: Path) -> None:
    path = tmp_path / "x.npz"
    save_npz(path, "nicosim.gwr", 1, {"a": np.zeros(2)})
    with pytest.raises(SaveFileError, match=r"expected a nicosim\.moods file"):
        load_npz(path, "nicosim.moods", 1)
    assert same_format("nicosim-mccnn", "nicosim.mccnn")
    assert not same_format("nicosim-mccnn", "nicosim.gwr")
    assert not same_format(None, "nicosim.gwr")
