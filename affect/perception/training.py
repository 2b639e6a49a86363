"""Training the MCCNN: channel pre-training, then joint training, validated on held-out actors.

The paper pre-trains each channel on its own (vision on FABO, audio on SAVEE), then loads both
and trains the whole network on audio-visual clips. Here each channel is first trained through
its own 5-way head on the same clips; then the joint stage trains the fused path (both
channels' 400-d layers, the 300-d layer and its head). By default the joint stage keeps the
pre-trained convolutions fixed, which lets their outputs be computed once and makes it about
four times cheaper on a CPU; ``joint_convs=True`` fine-tunes them too, as the paper does.

With the FER2013 vision channel (``MCCNNConfig(vision="fer2013")``) the real-face network is
frozen by default: its features of every face (and of every mirrored face, the augmentation
that survives) are computed once, and the vision stage trains the dense layer and head on
them. ``finetune_fer=True`` trains its weights too, at a tenth of the stage's learning rate
(its batch normalisation keeps FER2013's statistics either way).

Validation actors are never seen in training. The figures reported are those of the last
epoch of each stage (no epoch is chosen on the validation set); the single-channel figures are
the channels as they stand after their pre-training, on the same validation windows.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import torch
import torch.nn.functional as F
from torch import Tensor, nn

from affect.emotions import NUM_EMOTIONS
from affect.perception.features import FeatureSet
from affect.perception.mccnn import MCCNN, MCCNNConfig
from affect.runtime import seeded_torch, torch_threads

__all__ = ["TrainConfig", "TrainResult", "confusion", "split_by_actor", "train_mccnn"]


@dataclass(frozen=True)
class TrainConfig:
    """Schedule and optimiser of the MCCNN training."""

    epochs_vision: int = 10
    """Epochs of vision-channel pre-training."""
    epochs_audio: int = 8
    """Epochs of audio-channel pre-training."""
    epochs_joint: int = 10
    """Epochs of joint training."""
    joint_convs: bool = False
    """Also fine-tune the convolutions in the joint stage (the paper's choice; about four
    times slower on a CPU). By default the joint stage trains both channels' dense layers,
    the 300-d fusion layer and its head on the pre-trained convolutions' outputs."""
    finetune_fer: bool = False
    """With the FER2013 vision channel: train its weights too (in the vision stage, and in the
    joint stage with ``joint_convs``), at a tenth of the learning rate. By default it is
    frozen, which keeps what it learnt from real faces and costs one forward pass per face."""
    fer_lr_scale: float = 0.1
    """Learning rate of the FER2013 network relative to the stage's, when fine-tuned."""
    audio_swap: float = 0.0
    """Fraction of the joint stage's windows whose audio is another random training window's,
    the label staying the clip's (the face's): it teaches the fusion that a voice can say
    nothing about the face it comes with, so a confident face is not overruled by a voice
    the audio channel never learnt (a real person's, where the vision channel knows real
    faces and the audio channel only synthetic voices)."""
    batch_size: int = 32
    """Windows per step."""
    lr_vision: float = 2e-3
    """Peak Adam learning rate of the vision pre-training (one cycle: warm-up, cosine decay)."""
    lr_audio: float = 1e-3
    """Peak Adam learning rate of the audio pre-training."""
    lr_joint: float = 5e-4
    """Peak Adam learning rate of the joint training."""
    weight_decay: float = 1e-4
    """L2 penalty (Adam's weight decay)."""
    val_fraction: float = 0.25
    """Fraction of actors held out for validation."""
    balance_classes: bool = True
    """Weight the loss by inverse class frequency (RAVDESS has half as many neutral clips)."""
    augment: bool = True
    """Random mirror and shift of faces, random gain of log-mels."""
    seed: int = 0
    """Seeds weights, batches, augmentation and the actor split."""
    threads: int = 2
    """Torch CPU threads."""


@dataclass
class TrainResult:
    """A trained network and its record."""

    model: MCCNN
    """The trained network (eval mode)."""
    history: list[dict[str, Any]] = field(default_factory=list)
    """One row per epoch: stage, epoch, train loss, validation accuracy."""
    metrics: dict[str, Any] = field(default_factory=dict)
    """Final validation accuracies and counts."""
    confusions: dict[str, npt.NDArray[np.int64]] = field(default_factory=dict)
    """Validation confusion matrices (true x predicted) of fused, vision and audio."""


def split_by_actor(
    actors: list[str], val_fraction: float, seed: int
) -> tuple[list[str], list[str]]:
    """(training actors, validation actors): a seeded split, at least one actor each."""
    names = sorted(set(actors))
    if len(names) < 2:
        raise ValueError(f"need at least 2 actors to hold one out, got {len(names)}")
    n_val = min(len(names) - 1, max(1, round(val_fraction * len(names))))
    order = np.random.default_rng(seed).permutation(len(names))
    val = sorted(names[i] for i in order[:n_val])
    return [a for a in names if a not in val], val


def confusion(truth: Iterable[int], pred: Iterable[int]) -> npt.NDArray[np.int64]:
    """Counts of (true, predicted) emotion pairs."""
    m = np.zeros((NUM_EMOTIONS, NUM_EMOTIONS), np.int64)
    for t, p in zip(truth, pred, strict=True):
        m[t, p] += 1
    return m


def _augment(faces: Tensor, mels: Tensor, gen: torch.Generator) -> tuple[Tensor, Tensor]:
    n = len(faces)
    flip = torch.rand(n, generator=gen) < 0.5
    faces = torch.where(flip[:, None, None, None], faces.flip(-1), faces)
    # Brightness and contrast per face: skin tone and lighting are identity, not emotion.
    contrast = 1.0 + 0.25 * (2 * torch.rand(n, 1, 1, 1, generator=gen) - 1)
    bright = 0.1 * (2 * torch.rand(n, 1, 1, 1, generator=gen) - 1)
    tint = 1.0 + 0.08 * (2 * torch.rand(n, 3, 1, 1, generator=gen) - 1)
    faces = (faces * contrast * tint + bright).clamp(0.0, 1.0)
    dx, dy = (int(v) for v in torch.randint(-3, 4, (2,), generator=gen))
    faces = torch.roll(faces, shifts=(dy, dx), dims=(-2, -1))
    gain = torch.randn(n, 1, 1, generator=gen) * 0.3  # +-0.3 in log power: about +-1.3 dB
    return faces, mels + gain


def _batched(fn: Callable[[Tensor], Tensor], x: Tensor, model: nn.Module) -> Tensor:
    model.eval()
    with torch.no_grad():
        out = torch.cat([fn(x[i : i + 128]) for i in range(0, len(x), 128)])
    model.train()
    return out


def _vision_trunks(model: MCCNN, faces: Tensor) -> Tensor:
    return _batched(model.vision_trunk, faces, model)


def _audio_trunks(model: MCCNN, mels: Tensor) -> Tensor:
    return _batched(model.audio_trunk, mels, model)


def _trunks(model: MCCNN, faces: Tensor, mels: Tensor) -> tuple[Tensor, Tensor]:
    return _vision_trunks(model, faces), _audio_trunks(model, mels)


def _augment_precomputed(
    v: Tensor, mels: Tensor, flipped: Tensor | None, idx: Tensor, gen: torch.Generator
) -> tuple[Tensor, Tensor]:
    """The augmentation left for precomputed vision outputs: the mirrored face's, half the
    time, and the log-mels' random gain."""
    n = len(v)
    if flipped is not None:
        flip = torch.rand(n, generator=gen) < 0.5
        v = torch.where(flip[:, None], flipped[idx], v)
    return v, mels + torch.randn(n, 1, 1, generator=gen) * 0.3


def _batches(n: int, size: int, gen: torch.Generator) -> list[Tensor]:
    return list(torch.randperm(n, generator=gen).split(size))


def _predict(
    fn: Callable[[Tensor, Tensor], Tensor], faces: Tensor, mels: Tensor, model: nn.Module
) -> npt.NDArray[np.int64]:
    model.eval()
    with torch.no_grad():
        out = [
            fn(faces[i : i + 128], mels[i : i + 128]).argmax(1) for i in range(0, len(faces), 128)
        ]
    model.train()
    return torch.cat(out).numpy().astype(np.int64)


def train_mccnn(
    data: FeatureSet,
    config: TrainConfig | None = None,
    net: MCCNNConfig | None = None,
    progress: bool = True,
) -> TrainResult:
    """Train an MCCNN on ``data``, validating on held-out actors.

    Raises:
        ValueError: fewer than two actors, or no training or validation window.
    """
    cfg = config or TrainConfig()
    # Dropout and the layers' initialisation draw from torch's global generator: seeded, with
    # deterministic kernels, on the configured threads, all restored for the caller afterwards.
    with torch_threads(cfg.threads), seeded_torch(cfg.seed):
        return _train(data, cfg, net, progress)


def _train(
    data: FeatureSet, cfg: TrainConfig, net: MCCNNConfig | None, progress: bool
) -> TrainResult:
    """:func:`train_mccnn`'s body, inside its seeded block."""
    from tqdm import tqdm

    gen = torch.Generator().manual_seed(cfg.seed)
    train_actors, val_actors = split_by_actor(data.actors, cfg.val_fraction, cfg.seed)
    is_val = np.isin(np.asarray(data.actors), val_actors)
    faces, mels = torch.from_numpy(data.faces), torch.from_numpy(data.mels)
    labels = torch.from_numpy(data.labels)
    tr, va = torch.from_numpy(np.flatnonzero(~is_val)), torch.from_numpy(np.flatnonzero(is_val))
    model = MCCNN(net)
    model.set_input_stats(faces[tr], mels[tr])
    result = TrainResult(model)
    y_val = data.labels[is_val]
    weights = None
    if cfg.balance_classes:
        counts = torch.bincount(labels[tr], minlength=model.config.n_classes).float()
        weights = torch.where(counts > 0, counts.sum() / (len(counts) * counts.clamp_min(1)), 0.0)

    fer_frozen = model.fer is not None and not cfg.finetune_fer
    if model.fer is not None:
        model.fer.requires_grad_(not fer_frozen)
    # A frozen FER2013 network's outputs are computed once, of each face and of its mirror.
    vt = vt_flip = None
    if fer_frozen:
        vt = _vision_trunks(model, faces)
        vt_flip = _vision_trunks(model, faces.flip(-1)) if cfg.augment else None

    def heads(stage: str, precomputed: bool) -> Callable[[Tensor, Tensor], Tensor]:
        if stage == "vision":
            if precomputed:
                return lambda v, m: model.vision_logits_from_trunk(v)
            return lambda f, m: model.vision_logits(f)
        if stage == "audio":
            return lambda f, m: model.audio_logits(m)
        if cfg.joint_convs:
            if precomputed:
                return lambda v, m: model.from_trunks(v, model.audio_trunk(m))[1]
            return lambda f, m: model(f, m)[1]
        return lambda v, a: model.from_trunks(v, a)[1]  # inputs are the trunks' outputs

    dense = [*model.fusion.parameters(), *model.head.parameters()]
    vis, aud = model.vision_parameters(), [*model.audio.parameters()]
    if fer_frozen:
        vis = []
    vis_d, aud_d = [*model.vision_dense.parameters()], [*model.audio_dense.parameters()]
    params = {
        "vision": [*vis_d, *model.vision_head.parameters()],
        "audio": [*aud, *aud_d, *model.audio_head.parameters()],
        "fused": [*aud, *vis_d, *aud_d, *dense] if cfg.joint_convs else [*vis_d, *aud_d, *dense],
    }
    # The vision convolutions: the paper's train at the stage's rate, FER2013's at a fraction.
    vis_scale = cfg.fer_lr_scale if model.fer is not None else 1.0
    stages = [
        ("vision", cfg.epochs_vision, cfg.lr_vision),
        ("audio", cfg.epochs_audio, cfg.lr_audio),
        ("fused", cfg.epochs_joint, cfg.lr_joint),
    ]
    total = sum(e for _, e, _ in stages) * math.ceil(len(tr) / cfg.batch_size)
    bar = tqdm(total=total, desc="training", unit="batch", disable=not progress)
    model.train()
    for stage, epochs, lr in stages:
        x1, x2, augment = faces, mels, cfg.augment
        flipped = None
        if stage == "fused" and not cfg.joint_convs:
            # Frozen convolutions: their outputs are computed once (dropout acts after them).
            x1, x2 = _trunks(model, faces, mels) if vt is None else (vt, _audio_trunks(model, mels))
            augment = False
        elif stage != "audio" and vt is not None:
            x1, flipped = vt, vt_flip  # a frozen FER2013 network: its outputs, computed once
        head = heads(stage, x1 is not faces)
        rates = [lr]
        groups: list[dict[str, Any]] = [{"params": params[stage], "lr": lr}]
        if vis and (stage == "vision" or (stage == "fused" and cfg.joint_convs)):
            groups.append({"params": vis, "lr": lr * vis_scale})
            rates.append(lr * vis_scale)
        opt = torch.optim.Adam(groups, lr=lr, weight_decay=cfg.weight_decay, foreach=True)
        # One cycle per stage: a warm-up (a full-rate first step can kill every ReLU of the
        # 400-unit layers), then a cosine decay, so the reported last epoch is a settled one.
        steps = max(1, epochs * math.ceil(len(tr) / cfg.batch_size))
        # A fifth of the steps warm up; a tiny run (a test's) keeps at least one warm-up step,
        # since OneCycleLR divides by zero when the warm-up ends on step 0.
        pct = 0.2 if steps >= 10 else 2.0 / max(steps, 4)
        sched = torch.optim.lr_scheduler.OneCycleLR(
            opt,
            max_lr=rates,
            total_steps=max(steps, 4),
            pct_start=pct,
            cycle_momentum=False,
        )
        acc = float("nan")
        for epoch in range(1, epochs + 1):
            losses = []
            for b in _batches(len(tr), cfg.batch_size, gen):
                idx = tr[b]
                f, m = x1[idx], x2[idx]
                if stage == "fused" and cfg.audio_swap > 0:
                    swap = torch.rand(len(idx), generator=gen) < cfg.audio_swap
                    other = tr[torch.randint(len(tr), (len(idx),), generator=gen)]
                    m = torch.where(swap.view(-1, *[1] * (m.dim() - 1)), x2[other], m)
                if augment and x1 is faces:
                    f, m = _augment(f, m, gen)
                elif augment:
                    f, m = _augment_precomputed(f, m, flipped, idx, gen)
                loss = F.cross_entropy(head(f, m), labels[idx], weight=weights)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                sched.step()
                losses.append(float(loss.detach()))
                bar.update(1)
            pred = _predict(head, x1[va], x2[va], model)
            acc = float(np.mean(pred == y_val)) if len(y_val) else float("nan")
            row = {
                "stage": stage,
                "epoch": epoch,
                "loss": float(np.mean(losses)),
                "val_accuracy": acc,
            }
            result.history.append(row)
            bar.set_postfix(stage=stage, loss=f"{row['loss']:.3f}", val=f"{acc:.3f}")
        result.metrics[f"val_accuracy_{stage}"] = acc
        result.confusions[stage] = confusion(y_val, _predict(head, x1[va], x2[va], model))
    bar.close()
    model.eval()
    result.metrics.update(
        {
            "train_actors": train_actors,
            "val_actors": val_actors,
            "train_windows": len(tr),
            "val_windows": len(va),
        }
    )
    return result
