"""The Multi-Channel CNN: shapes, the shunting layer by hand, checkpoints, determinism."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from affect.io import SaveFileError
from affect.perception.audio import AudioConfig
from affect.perception.checkpoint import load_checkpoint, save_checkpoint
from affect.perception.face_crops import FaceConfig
from affect.perception.mccnn import MCCNN, MCCNNConfig, ShuntingConv2d


def test_shunting_inhibition_by_hand() -> None:
    layer = ShuntingConv2d(1, 1, 2, decay=0.5)
    with torch.no_grad():
        layer.conv.weight.zero_()
        layer.conv.bias.zero_()
        layer.conv.weight[0, 0] = torch.tensor([[1.0, 0.0], [0.0, 1.0]])  # excitatory
        layer.conv.weight[1, 0] = torch.tensor([[0.0, 1.0], [0.0, 0.0]])  # inhibitory
        layer.conv.bias[1] = -1.0
    x = torch.tensor([[[[1.0, 3.0, -2.0], [2.0, 4.0, 5.0], [0.0, -6.0, 1.0]]]])
    # excitatory: x[i,j] + x[i+1,j+1]; inhibitory: x[i,j+1] - 1; both through ReLU
    exc = torch.tensor([[5.0, 8.0], [-4.0, 5.0]]).clamp_min(0)
    inh = torch.tensor([[2.0, -3.0], [3.0, 4.0]]).clamp_min(0)
    want = exc / (0.5 + inh)
    torch.testing.assert_close(layer(x)[0, 0], want)
    assert torch.isclose(layer(x)[0, 0, 0, 0], torch.tensor(5.0 / 2.5))


def test_learnable_decay_is_a_parameter_and_stays_positive() -> None:
    layer = ShuntingConv2d(2, 3, 3, decay=0.5, learnable_decay=True)
    assert any(p is layer.decay for p in layer.parameters())
    with torch.no_grad():
        layer.decay.fill_(-1.0)
    assert torch.isfinite(layer(torch.randn(1, 2, 5, 5))).all()
    fixed = ShuntingConv2d(2, 3, 3)
    assert not any(p is fixed.decay for p in fixed.parameters())
    with pytest.raises(ValueError, match="positive"):
        ShuntingConv2d(1, 1, 3, decay=0.0)


def test_shapes_and_dtypes() -> None:
    torch.manual_seed(0)
    m = MCCNN()
    faces, mels = torch.rand(4, 3, 64, 64), torch.randn(4, 64, 65)
    assert m.vision_code(faces).shape == (4, 400)
    assert m.audio_code(mels).shape == (4, 400)
    assert m.fusion.in_features == 800
    feats, logits = m(faces, mels)
    assert feats.shape == (4, 300) and logits.shape == (4, 5)
    assert m.vision_logits(faces).shape == (4, 5) and m.audio_logits(mels).shape == (4, 5)
    f, p = m.encode(faces, mels)
    assert f.dtype == torch.float32 and p.shape == (4, 5)
    torch.testing.assert_close(p.sum(1), torch.ones(4))
    # the paper's layers: vision 8@7x7 then 16@7x7 (shunting); audio 16@9x9 then 16@5x6
    assert m.vision[0].kernel_size == (7, 7) and m.vision[0].out_channels == 8
    assert m.vision[2].conv.kernel_size == (7, 7) and m.vision[2].out_channels == 16
    assert m.audio[0].kernel_size == (9, 9) and m.audio[2].kernel_size == (5, 6)


def test_same_seed_same_features() -> None:
    faces, mels = torch.rand(3, 3, 64, 64), torch.randn(3, 64, 65)
    outs = []
    for _ in range(2):
        torch.manual_seed(11)
        outs.append(MCCNN().encode(faces, mels)[0])
    torch.testing.assert_close(outs[0], outs[1], rtol=0, atol=0)


def test_checkpoint_round_trip(tmp_path: Path) -> None:
    torch.manual_seed(1)
    m = MCCNN(MCCNNConfig(learnable_decay=True))
    m.set_input_stats(torch.rand(8, 3, 64, 64), torch.randn(8, 64, 65) * 3 - 10)
    path = tmp_path / "mccnn.pt"
    save_checkpoint(path, m, FaceConfig(detector="haar"), AudioConfig(), {"seed": 1})
    ck = load_checkpoint(path)
    assert ck.face_config.detector == "haar" and ck.info == {"seed": 1}
    assert ck.model.config == m.config
    faces, mels = torch.rand(2, 3, 64, 64), torch.randn(2, 64, 65)
    torch.testing.assert_close(ck.model.encode(faces, mels)[0], m.encode(faces, mels)[0])
    assert not list(tmp_path.glob(".*tmp"))


def test_checkpoint_of_another_config_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "small.pt"
    save_checkpoint(path, MCCNN(MCCNNConfig(feature_dim=100)), FaceConfig(), AudioConfig())
    with pytest.raises(SaveFileError, match=r"small.pt: trained with another network config"):
        load_checkpoint(path, expect=MCCNNConfig())
    # weights that do not fit their declared config
    data = torch.load(path, weights_only=True)
    data["config"]["feature_dim"] = 300
    torch.save(data, path)
    with pytest.raises(SaveFileError, match=r"small.pt: weights do not fit the network config"):
        load_checkpoint(path)


def test_corrupt_and_foreign_checkpoints_are_refused(tmp_path: Path) -> None:
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(SaveFileError, match=r"bad.pt: not a readable checkpoint"):
        load_checkpoint(bad)
    other = tmp_path / "other.pt"
    torch.save({"format": "something-else", "version": 1}, other)
    with pytest.raises(SaveFileError, match=r"other.pt: not an MCCNN checkpoint"):
        load_checkpoint(other)
    with pytest.raises(SaveFileError, match=r"missing.pt: no such checkpoint"):
        load_checkpoint(tmp_path / "missing.pt")
