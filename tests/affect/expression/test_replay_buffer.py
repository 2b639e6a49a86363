"""The replay buffer: ring behaviour, sampling, validation, atomic and safe save/load."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from affect.expression.replay_buffer import ReplayBuffer
from affect.io import SaveFileError, save_npz


def _filled(n: int, capacity: int) -> ReplayBuffer:
    buf = ReplayBuffer(capacity)
    for i in range(n):
        buf.add(np.full(5, 0.2), np.full(16, i / 100), reward=i / 100)
    return buf


def test_ring_and_sampling() -> None:
    buf = _filled(12, capacity=10)
    assert len(buf) == 10 and buf.total_added == 12
    assert sorted(np.round(buf.rewards * 100).astype(int)) == list(range(2, 12))
    batch = buf.sample(64, np.random.default_rng(0))
    assert batch.moods.shape == (64, 5) and batch.actions.shape == (64, 16)
    assert batch.rewards.dtype == np.float32 and np.all(batch.dones == 1)
    again = buf.sample(64, np.random.default_rng(0))
    np.testing.assert_array_equal(batch.rewards, again.rewards)
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(5).sample(1, np.random.default_rng(0))


def test_bad_interactions_are_not_stored() -> None:
    buf = ReplayBuffer(5)
    with pytest.raises(ValueError, match="reward must be finite"):
        buf.add(np.full(5, 0.2), np.zeros(16), float("nan"))
    with pytest.raises(ValueError, match="action must have shape"):
        buf.add(np.full(5, 0.2), np.zeros(15), 0.5)
    with pytest.raises(ValueError, match="mood must have shape"):
        buf.add(np.full(4, 0.25), np.zeros(16), 0.5)
    assert len(buf) == 0
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(0)


def test_save_load_round_trip_keeps_order(tmp_path: Path) -> None:
    buf = _filled(13, capacity=10)
    buf.save(tmp_path / "b.npz")
    loaded = ReplayBuffer.load(tmp_path / "b.npz")
    assert len(loaded) == 10 and loaded.capacity == 10 and loaded.total_added == 13
    np.testing.assert_array_equal(
        np.round(loaded.rewards * 100).astype(int), np.arange(3, 13)
    )  # oldest first
    loaded.add(np.full(5, 0.2), np.ones(16), 0.99)  # continues as a ring
    assert len(loaded) == 10 and loaded.rewards.max() == pytest.approx(0.99)
    empty = ReplayBuffer(4)
    empty.save(tmp_path / "e.npz")
    assert len(ReplayBuffer.load(tmp_path / "e.npz")) == 0


def test_bad_files(tmp_path: Path) -> None:
    path = tmp_path / "b.npz"
    _filled(5, 10).save(path)
    cut = tmp_path / "cut.npz"
    cut.write_bytes(path.read_bytes()[:300])
    with pytest.raises(SaveFileError, match=r"cut\.npz: corrupt, or not a nicosim\.replay_buffer"):
        ReplayBuffer.load(cut)
    other = tmp_path / "other.npz"
    save_npz(other, "nicosim.gwr", 1, {"w": np.zeros(3)})
    with pytest.raises(SaveFileError, match=r"expected a nicosim\.replay_buffer"):
        ReplayBuffer.load(other)
    wrong = tmp_path / "wrong.npz"
    save_npz(wrong, "nicosim.replay_buffer", 1, {"moods": np.zeros((2, 5))})
    with pytest.raises(SaveFileError, match="lacks"):
        ReplayBuffer.load(wrong)
