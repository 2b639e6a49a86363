"""affect.runtime: torch's process-wide settings are set for a block and restored after it,
and the library's trainings leave them as their caller had them."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from affect.perception.features import FeatureSet
from affect.perception.training import TrainConfig, train_mccnn
from affect.runtime import seeded_torch, torch_threads

State = tuple[int, bool, bool, torch.Tensor]


def _state() -> State:
    return (
        torch.get_num_threads(),
        torch.are_deterministic_algorithms_enabled(),
        torch.is_deterministic_algorithms_warn_only_enabled(),
        torch.random.get_rng_state(),
    )


def _same_state(a: State, b: State) -> None:
    assert a[:3] == b[:3]
    assert torch.equal(a[3], b[3])


def test_torch_threads_restores_the_count_even_after_an_error() -> None:
    before = torch.get_num_threads()
    with torch_threads(1):
        assert torch.get_num_threads() == 1
    assert torch.get_num_threads() == before
    with pytest.raises(RuntimeError), torch_threads(1):
        raise RuntimeError("inside")
    assert torch.get_num_threads() == before
    with pytest.raises(ValueError, match=">= 1"), torch_threads(0):
        pass


def test_seeded_torch_seeds_then_restores_generator_and_kernels() -> None:
    torch.manual_seed(123)
    before = _state()
    with seeded_torch(7):
        assert torch.are_deterministic_algorithms_enabled()
        inside = torch.rand(3)
    _same_state(_state(), before)
    torch.manual_seed(7)
    assert torch.equal(inside, torch.rand(3))  # the same draws as a plain manual_seed(7)
    with seeded_torch(7, deterministic=False):
        assert not torch.are_deterministic_algorithms_enabled()


def test_train_mccnn_leaves_the_callers_torch_settings() -> None:
    rng = np.random.default_rng(0)
    n = 30
    data = FeatureSet(
        faces=rng.random((n, 3, 64, 64), dtype=np.float32),
        mels=rng.normal(-5, 3, (n, 64, 65)).astype(np.float32),
        labels=np.tile(np.arange(5), n // 5 + 1)[:n].astype(np.int64),
        actors=[f"{i // 10:02d}" for i in range(n)],
        clips=np.arange(n, dtype=np.int64),
    )
    cfg = TrainConfig(epochs_vision=1, epochs_audio=1, epochs_joint=1, batch_size=8, threads=1)
    with torch_threads(2):
        before = _state()
        train_mccnn(data, cfg, progress=False)
        _same_state(_state(), before)
