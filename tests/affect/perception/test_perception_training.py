"""Training on held-out synthetic actors: it learns, fusion helps, and it is reproducible."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from affect.data import read_dataset
from affect.data.synthetic import SyntheticConfig, generate
from affect.perception.audio import AudioConfig
from affect.perception.face_crops import FaceConfig
from affect.perception.features import FeatureSet, extract_dataset
from affect.perception.training import TrainConfig, confusion, split_by_actor, train_mccnn


def _random_set(n_actors: int = 3, per: int = 10, seed: int = 0) -> FeatureSet:
    rng = np.random.default_rng(seed)
    n = n_actors * per
    return FeatureSet(
        faces=rng.random((n, 3, 64, 64), dtype=np.float32),
        mels=rng.normal(-5, 3, (n, 64, 65)).astype(np.float32),
        labels=np.tile(np.arange(5), n // 5 + 1)[:n].astype(np.int64),
        actors=[f"{i // per:02d}" for i in range(n)],
        clips=np.arange(n, dtype=np.int64),
    )


def test_split_holds_out_whole_actors_and_is_seeded() -> None:
    actors = [f"{a:02d}" for a in range(1, 17) for _ in range(3)]
    train, val = split_by_actor(actors, 0.25, seed=3)
    assert len(val) == 4 and len(train) == 12 and not set(train) & set(val)
    assert split_by_actor(actors, 0.25, seed=3) == (train, val)
    with pytest.raises(ValueError, match="at least 2 actors"):
        split_by_actor(["01"] * 5, 0.25, 0)


def test_confusion_counts_pairs() -> None:
    m = confusion([0, 0, 1, 4], [0, 1, 1, 4])
    assert m.shape == (5, 5) and m[0, 0] == 1 and m[0, 1] == 1 and m.sum() == 4


def test_same_seed_same_network() -> None:
    data = _random_set()
    cfg = TrainConfig(epochs_vision=1, epochs_audio=1, epochs_joint=1, batch_size=8, seed=4)
    a = train_mccnn(data, cfg, progress=False)
    b = train_mccnn(data, cfg, progress=False)
    faces, mels = torch.from_numpy(data.faces[:5]), torch.from_numpy(data.mels[:5])
    torch.testing.assert_close(
        a.model.encode(faces, mels)[0], b.model.encode(faces, mels)[0], rtol=0, atol=0
    )
    assert a.history == b.history
    assert [h["stage"] for h in a.history] == ["vision", "audio", "fused"]


def test_joint_stage_fine_tunes_the_convolutions_only_when_asked() -> None:
    data = _random_set()
    base = {"epochs_vision": 1, "epochs_audio": 1, "batch_size": 8, "seed": 4}

    def convs(**kw: object) -> list[torch.Tensor]:
        model = train_mccnn(data, TrainConfig(**base, **kw), progress=False).model  # type: ignore[arg-type]
        return [p.detach().clone() for p in [*model.vision.parameters(), *model.audio.parameters()]]

    frozen_1, frozen_2 = convs(epochs_joint=1), convs(epochs_joint=2)
    tuned = convs(epochs_joint=1, joint_convs=True)
    assert all(torch.equal(a, b) for a, b in zip(frozen_1, frozen_2, strict=True))
    assert not all(torch.equal(a, b) for a, b in zip(frozen_1, tuned, strict=True))


@pytest.fixture(scope="module")
def synthetic_features(tmp_path_factory: pytest.TempPathFactory) -> FeatureSet:
    root = tmp_path_factory.mktemp("actors")
    cfg = SyntheticConfig(n_actors=8, statements=1, duration_s=2.0, seed=21)
    generate(root, cfg, progress=False)
    return extract_dataset(
        read_dataset("synthetic", root), FaceConfig(), AudioConfig(), root / "cache", progress=False
    )


@pytest.mark.slow
def test_dlib_front_end_sees_every_synthetic_face(synthetic_features: FeatureSet) -> None:
    assert synthetic_features.failures == []
    assert len(synthetic_features.clip_names) == 8 * 9
    assert synthetic_features.faces.shape == (8 * 9 * 4, 3, 64, 64)


@pytest.mark.slow
def test_learns_on_held_out_actors_and_fusion_helps(synthetic_features: FeatureSet) -> None:
    cfg = TrainConfig(epochs_vision=6, epochs_audio=6, epochs_joint=4, val_fraction=0.25, seed=0)
    result = train_mccnn(synthetic_features, cfg, progress=False)
    m = result.metrics
    assert not set(m["val_actors"]) & set(m["train_actors"])
    assert m["val_accuracy_fused"] > 0.6  # chance is 0.2
    assert m["val_accuracy_vision"] > 0.35 and m["val_accuracy_audio"] > 0.35
    assert m["val_accuracy_fused"] > max(m["val_accuracy_vision"], m["val_accuracy_audio"])
    assert result.confusions["fused"].sum() == m["val_windows"]
