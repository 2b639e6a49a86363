"""The MCCNN on the FER2013 vision channel: the network, its training (frozen or fine-tuned),
its checkpoint (self-contained, no pickle, version 1 files still load), and the astronaut clip."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from affect.io import SaveFileError
from affect.perception.audio import AudioConfig
from affect.perception.checkpoint import load_checkpoint, save_checkpoint
from affect.perception.face_crops import FaceConfig
from affect.perception.features import FeatureSet
from affect.perception.fer2013 import default_weights, load_fer2013
from affect.perception.mccnn import MCCNN, MCCNNConfig, fer_input
from affect.perception.training import TrainConfig, train_mccnn

FER = MCCNNConfig(vision="fer2013")


@pytest.fixture(scope="module")
def fer_net():
    assert default_weights().is_file(), "scripts/setup.sh fetches the FER2013 weights"
    return load_fer2013()


def _faces(n: int, seed: int = 0) -> torch.Tensor:
    return torch.rand(n, 3, 64, 64, generator=torch.Generator().manual_seed(seed))


def _feature_set(n_per: int = 4) -> FeatureSet:
    """Two actors x five emotions of random faces and log-mels (shapes only matter here)."""
    rng = np.random.default_rng(0)
    n = 2 * 5 * n_per
    labels = np.tile(np.repeat(np.arange(5), n_per), 2).astype(np.int64)
    return FeatureSet(
        rng.random((n, 3, 64, 64), dtype=np.float32),
        rng.standard_normal((n, 64, 65)).astype(np.float32),
        labels,
        ["1"] * (n // 2) + ["2"] * (n // 2),
        np.arange(n, dtype=np.int64) // n_per,
        [f"c{i}" for i in range(n // n_per)],
    )


def test_the_vision_channel_is_the_fer2013_network(fer_net) -> None:
    model = MCCNN(FER, fer=fer_net)
    faces = _faces(3)
    with torch.no_grad():
        np.testing.assert_array_equal(
            model.vision_trunk(faces).numpy(), fer_net.features(fer_input(faces)).numpy()
        )
        feats, logits = model.eval()(faces, torch.zeros(3, 64, 65))
    assert feats.shape == (3, 300) and logits.shape == (3, 5)
    model.train()
    assert model.training and not model.fer.training  # FER2013's batch-norm statistics stay
    logits_model = MCCNN(MCCNNConfig(vision="fer2013", fer_output="logits"), fer=fer_net)
    assert logits_model.vision_dense.in_features == 7
    # The grey conversion is OpenCV's (the network's own preprocessing).
    import cv2

    rgb = (np.asarray(faces[0].permute(1, 2, 0)) * 255).round().astype(np.uint8)
    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY) / 127.5 - 1.0
    ours = fer_input(torch.from_numpy(rgb.transpose(2, 0, 1)[None] / 255.0)).numpy()[0, 0]
    np.testing.assert_allclose(ours, grey, atol=1.5 / 127.5)


def test_a_bad_vision_config_is_refused() -> None:
    with pytest.raises(ValueError, match="unknown vision channel 'nope'"):
        MCCNNConfig(vision="nope")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="unknown fer_output"):
        MCCNNConfig(vision="fer2013", fer_output="x")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="64x64"):
        MCCNNConfig(vision="fer2013", face_size=48)


@pytest.mark.parametrize("finetune", [False, True])
def test_frozen_keeps_and_finetuned_changes_the_real_face_weights(fer_net, finetune) -> None:
    before = {k: v.clone() for k, v in fer_net.state_dict().items()}
    cfg = TrainConfig(epochs_vision=1, epochs_audio=1, epochs_joint=1, finetune_fer=finetune)
    result = train_mccnn(_feature_set(), cfg, FER, progress=False)
    after = result.model.fer.state_dict()
    changed = [k for k in before if not torch.equal(before[k], after[k])]
    assert bool(changed) == finetune, changed
    # Batch-norm statistics are FER2013's either way.
    assert all("running" not in k for k in changed)
    assert {"val_accuracy_vision", "val_accuracy_audio", "val_accuracy_fused"} <= set(
        result.metrics
    )


def test_same_seed_same_model(fer_net) -> None:
    cfg = TrainConfig(epochs_vision=1, epochs_audio=1, epochs_joint=1)
    a = train_mccnn(_feature_set(), cfg, FER, progress=False).model.state_dict()
    b = train_mccnn(_feature_set(), cfg, FER, progress=False).model.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_checkpoint_round_trip_needs_no_weights_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    model = MCCNN(FER, fer=load_fer2013()).eval()  # its own copy: changed below
    with torch.no_grad():  # as a fine-tuning would: the checkpoint keeps its own weights
        next(model.fer.parameters()).add_(0.01)
    path = tmp_path / "fer.pt"
    save_checkpoint(path, model, FaceConfig(), AudioConfig(), {"vision": "fer2013"})
    monkeypatch.setenv("NICOSIM_WEIGHTS", str(tmp_path / "nowhere"))  # no weights file now
    ck = load_checkpoint(path)
    assert ck.model.config == FER and ck.model.fer is not None
    faces, mels = _faces(4, 1), torch.randn(4, 64, 65)
    np.testing.assert_array_equal(ck.model.encode(faces, mels)[1], model.encode(faces, mels)[1])
    data = torch.load(path, weights_only=True)  # plain tensors and text, no pickled objects
    assert data["version"] == 2 and json.loads(data["vision_model"])["class_name"] == "Model"
    # A fer2013 file without its architecture is named, not half-loaded.
    data["vision_model"] = ""
    torch.save(data, tmp_path / "broken.pt")
    with pytest.raises(SaveFileError, match=r"broken\.pt: a fer2013 vision checkpoint without"):
        load_checkpoint(tmp_path / "broken.pt")


def test_a_version_1_checkpoint_loads_as_the_paper_vision(tmp_path: Path) -> None:
    torch.manual_seed(0)
    model = MCCNN(MCCNNConfig()).eval()
    path = tmp_path / "v1.pt"
    save_checkpoint(path, model, FaceConfig(), AudioConfig())
    data = torch.load(path, weights_only=True)
    data["version"] = 1  # as written before the vision channel was an option
    for key in ("vision", "fer_output"):
        del data["config"][key]
    del data["vision_model"]
    torch.save(data, path)
    ck = load_checkpoint(path)
    assert ck.model.config.vision == "paper" and ck.model.fer is None
    data["version"] = 3
    torch.save(data, path)
    with pytest.raises(SaveFileError, match="version 3, this code reads versions 1, 2"):
        load_checkpoint(path)


@pytest.mark.slow
def test_a_small_default_training_reads_the_astronaut_as_happy(tmp_path: Path) -> None:
    """The project's default perception (fer2013 vision, audio swap), trained on four synthetic
    actors, reads the camera-format astronaut clip as happiness in most windows through its
    vision channel (the fused reading needs the full default training: see
    benchmarks/bench_real_face.py)."""
    from nicosim.training.perception import PerceptionTraining, train_perception

    m = train_perception(
        PerceptionTraining(out=tmp_path / "run", actors=4, statements=1, progress=False)
    )
    assert m["vision"] == "fer2013"
    real = m["real_face"]
    assert real["windows"] == 10 and real["frames_without_face"] == 0
    assert m["real_face_happiness_vision"] >= 0.75, (real, m["val_accuracy_fused"])
    ck = load_checkpoint(tmp_path / "run" / "mccnn.pt")
    assert ck.model.config.vision == "fer2013"


def test_the_replay_builds_the_default_perception() -> None:
    from nicosim.cache.models import ModelsConfig
    from nicosim.training.perception import DEFAULT_VISION, PerceptionTraining

    assert ModelsConfig().vision == PerceptionTraining(out=Path()).vision == DEFAULT_VISION
    # Each vision channel's perception has its own cache folder.
    from nicosim.cache.models import PERCEPTION_FIELDS

    paper, default = ModelsConfig(vision="paper"), ModelsConfig()
    assert default.key(*PERCEPTION_FIELDS) != paper.key(*PERCEPTION_FIELDS)


def test_the_models_vision_channels_are_the_networks() -> None:
    from affect.perception.mccnn import VISIONS
    from nicosim.cache.models import VISION_CHANNELS, ModelsConfig

    assert VISION_CHANNELS == VISIONS
    with pytest.raises(ValueError, match="vision = 'cnn': expected one of paper, fer2013"):
        ModelsConfig(vision="cnn")  # type: ignore[arg-type]
