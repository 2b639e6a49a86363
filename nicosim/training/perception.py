"""Train the audio-visual emotion perception network (MCCNN) on synthetic actors or a data set.

:func:`train_perception` writes, in ``out``: ``mccnn.pt`` (the checkpoint), ``metrics.json``
(held-out accuracies of the fused network and of each channel, the split, the skipped clips,
timings, the per-epoch history, and the reading of the one labelled real face available
offline: the camera-format astronaut clip of :mod:`affect.data.real_face`, whose fraction of
windows read as happiness is ``real_face_happiness``), ``training_curve.png`` and
``confusion_matrix.png``; front-end inputs are cached in ``out/cache`` so a second run skips
the front-end. ``nicosim train
perception`` is its command line; the story replay's model cache calls it directly.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from affect.data.synthetic import SyntheticConfig
from affect.io import make_folder
from affect.perception.audio import AudioConfig
from affect.perception.face_crops import DetectorName, FaceConfig
from affect.perception.mccnn import MCCNN, VISIONS, MCCNNConfig, VisionName
from affect.perception.training import TrainConfig
from nicosim.errors import InvalidInput
from nicosim.training import SEED_MOST

__all__ = [
    "DATASETS",
    "DEFAULT_VISION",
    "DETECTORS",
    "VISIONS",
    "PerceptionTraining",
    "check_synthetic",
    "real_face_reading",
    "train_perception",
]

DATASETS = ("synthetic", "ravdess", "savee", "manifest")
DETECTORS = ("dlib", "haar", "none")

_SYNTHETIC, _TRAIN = SyntheticConfig(), TrainConfig()

DEFAULT_VISION: VisionName = "fer2013"
"""The vision channel the project's perception is trained with by default."""


@dataclass(frozen=True)
class PerceptionTraining:
    """What to train the perception on, and how (defaults: the project's, as the paper's)."""

    out: Path
    """Output folder (checkpoint, metrics, plots, front-end cache)."""
    dataset: str = "synthetic"
    """``synthetic`` (generated), ``ravdess`` or ``savee``."""
    data: Path | None = None
    """Data folder (synthetic: generated there if empty; default ``out/synthetic``)."""
    seed: int = 0
    """Seeds data generation and training."""
    actors: int = _SYNTHETIC.n_actors
    """Synthetic actors."""
    statements: int = _SYNTHETIC.statements
    """Statements each synthetic actor speaks (1 or 2)."""
    difficulty: float = _SYNTHETIC.difficulty
    """Synthetic difficulty (noise, intensity, identity overlap)."""
    detector: DetectorName = "dlib"
    """Face detector: dlib, haar or none (clips framed on the face)."""
    min_face: int = 100
    """Smallest face side to find (pixels)."""
    epochs_vision: int = _TRAIN.epochs_vision
    """Epochs of the vision channel's pre-training."""
    epochs_audio: int = _TRAIN.epochs_audio
    """Epochs of the audio channel's pre-training."""
    epochs_joint: int = _TRAIN.epochs_joint
    """Epochs of the joint (fused) stage."""
    val_fraction: float = _TRAIN.val_fraction
    """Fraction of actors held out for validation."""
    joint_convs: bool = False
    """Fine-tune the convolutions in the joint stage too, as the paper does."""
    vision: VisionName = DEFAULT_VISION
    """Vision channel: ``paper`` (the paper's small CNN) or ``fer2013`` (the real-face
    network)."""
    finetune_vision: bool = False
    """With ``fer2013``: fine-tune the real-face network too (frozen by default)."""
    audio_swap: float = 0.3
    """Fraction of the joint stage's windows trained with another window's audio (see
    :attr:`affect.perception.training.TrainConfig.audio_swap`)."""
    real_face: bool = True
    """Read the astronaut clip after training (``real_face_happiness`` in the metrics)."""
    real_face_clip: Path | None = None
    """The astronaut clip to read (default: written into ``out/real_face``)."""
    exclude_actors: tuple[str, ...] = field(default=())
    """Actors left out of training and validation (a study's participants)."""
    workers: int = 2
    """Threads for generation and the front-end."""
    cache: Path | None = None
    """Front-end cache folder (default ``out/cache``; trainings on the same clips can share
    one: entries are keyed by clip and front-end settings)."""
    progress: bool = True
    """Show progress bars."""


def check_synthetic(actors: int, statements: int, difficulty: float) -> None:
    """Refuse a synthetic training set no perception can learn from (the replay's model
    options are checked with it too, before anything is built).

    Raises:
        InvalidInput: fewer than 2 or more than 99 actors, statements other than 1 or 2, a
            difficulty that is not a number >= 0.
    """
    if not 2 <= actors <= 99:
        raise InvalidInput(f"--actors must be in 2..99 (one trains, one validates), got {actors}")
    if statements not in (1, 2):
        raise InvalidInput(f"--statements must be 1 or 2, got {statements}")
    if not (math.isfinite(difficulty) and difficulty >= 0):
        raise InvalidInput(f"--difficulty must be a number >= 0, got {difficulty}")


def _check(cfg: PerceptionTraining) -> None:
    """Refuse settings no training can run with, before any clip is generated."""
    for option, value, least in (
        ("--epochs-vision", cfg.epochs_vision, 0),
        ("--epochs-audio", cfg.epochs_audio, 0),
        ("--epochs-joint", cfg.epochs_joint, 0),
        ("--workers", cfg.workers, 1),
        ("--min-face", cfg.min_face, 1),
        ("--seed", cfg.seed, 0),
    ):
        if value < least:
            raise InvalidInput(f"{option} must be >= {least}, got {value}")
    if cfg.seed > SEED_MOST:  # the data's and torch's seeding would refuse it mid-run
        raise InvalidInput(f"--seed must be in 0..{SEED_MOST}, got {cfg.seed}")
    if not 0.0 <= cfg.audio_swap < 1.0:
        raise InvalidInput(f"--audio-swap must be in [0, 1), got {cfg.audio_swap}")
    if cfg.vision not in VISIONS:
        raise InvalidInput(f"--vision must be one of {', '.join(VISIONS)}, got {cfg.vision!r}")
    if cfg.finetune_vision and cfg.vision != "fer2013":
        raise InvalidInput(
            f"--finetune-vision fine-tunes the fer2013 vision channel; --vision is {cfg.vision}"
        )
    if cfg.real_face_clip is not None and not Path(cfg.real_face_clip).is_file():
        raise InvalidInput(f"real_face_clip {cfg.real_face_clip}: no such file")
    if cfg.dataset == "synthetic":
        check_synthetic(cfg.actors, cfg.statements, cfg.difficulty)
        if cfg.data is not None and Path(cfg.data).is_file():
            raise InvalidInput(
                f"--data {cfg.data}: a file, not a folder (expected the folder to generate "
                "the synthetic actors into, a data set's folder with --dataset, or a .csv "
                "manifest of your own clips)"
            )
    elif cfg.data is None:
        raise InvalidInput(f"--data is required for --dataset {cfg.dataset}")
    elif cfg.dataset == "manifest":
        from affect.data.manifest import read_manifest

        try:  # every row is checked before the output folder is made
            read_manifest(cfg.data)
        except (FileNotFoundError, ValueError) as exc:
            raise InvalidInput(str(exc)) from None
    elif Path(cfg.data).is_file():
        raise InvalidInput(
            f"--data {cfg.data}: a file, not a folder (expected a {cfg.dataset} data set's "
            "folder, or a .csv manifest of your own clips)"
        )
    elif not Path(cfg.data).is_dir():
        raise InvalidInput(f"--data {cfg.data}: no such folder (a {cfg.dataset} data set)")
    if not 0 < cfg.val_fraction < 1:
        raise InvalidInput(f"--val-fraction must be between 0 and 1, got {cfg.val_fraction}")


def real_face_reading(
    model: MCCNN, face_config: FaceConfig, audio_config: AudioConfig, clip: Path
) -> dict[str, Any]:
    """How a trained network reads the astronaut clip (:mod:`affect.data.real_face`).

    Returns:
        ``happiness``: the fraction of the clip's 12-frame windows the fused network reads as
        happiness; ``happiness_vision``: the same of the vision channel alone; the windows,
        the emotion read in each, and the frames in which the detector found no face.

    Raises:
        InvalidInput: the clip cannot be read or holds no face (the message names it).
    """
    import numpy as np
    import torch

    from affect.data.real_face import ASTRONAUT_EMOTION
    from affect.emotions import EMOTIONS
    from affect.perception.clip import clip_inputs

    if face_config.detector == "none":  # a network trained on framed clips, on a camera clip
        face_config = dataclasses.replace(face_config, detector="dlib")
    ci = clip_inputs(clip, None, face_config, audio_config)
    _, probs = model.encode(torch.from_numpy(ci.faces), torch.from_numpy(ci.mels))
    model.eval()
    with torch.no_grad():
        vision = model.vision_logits(torch.from_numpy(ci.faces)).argmax(1).numpy()
    fused = probs.argmax(1).numpy()
    target = EMOTIONS.index(ASTRONAUT_EMOTION)
    return {
        "clip": str(clip),
        "emotion": ASTRONAUT_EMOTION,
        "windows": len(fused),
        "happiness": float(np.mean(fused == target)),
        "happiness_vision": float(np.mean(vision == target)),
        "perceived": [EMOTIONS[i] for i in fused],
        "perceived_vision": [EMOTIONS[i] for i in vision],
        "frames": ci.n_frames,
        "frames_without_face": ci.frames_without_face,
    }


def train_perception(cfg: PerceptionTraining) -> dict[str, Any]:
    """Generate or read the data, extract, train; write checkpoint, metrics and plots.

    Returns:
        The metrics written to ``metrics.json``.

    Raises:
        InvalidInput: ``out`` is a file, no data folder for a data set, no usable clip, or too
            few actors to split (each message names the folder).
    """
    from affect.data import read_dataset
    from affect.data.real_face import astronaut_clip
    from affect.data.synthetic import generate
    from affect.io import write_json
    from affect.perception.checkpoint import save_checkpoint
    from affect.perception.features import NoUsableDataError, extract_dataset
    from affect.perception.plots import plot_confusions, plot_history
    from affect.perception.training import train_mccnn

    _check(cfg)
    if cfg.vision == "fer2013":
        from affect.perception.fer2013 import load_fer2013

        load_fer2013()  # a missing weights file is said now, not after the front-end
    out = make_folder(cfg.out, "--out")
    t0 = time.perf_counter()
    seconds: dict[str, float] = {}
    data = cfg.data
    if cfg.dataset == "synthetic":
        data = data or out / "synthetic"
        synthetic = SyntheticConfig(
            n_actors=cfg.actors, statements=cfg.statements, difficulty=cfg.difficulty, seed=cfg.seed
        )
        try:
            generate(data, synthetic, workers=cfg.workers, progress=cfg.progress)
        except ValueError as exc:
            raise InvalidInput(str(exc)) from exc
        seconds["generate"] = time.perf_counter() - t0
    elif data is None:
        raise InvalidInput(f"--data is required for --dataset {cfg.dataset}")
    try:
        index = read_dataset(cfg.dataset, data).without_actors(cfg.exclude_actors)
        face_cfg = FaceConfig(detector=cfg.detector, min_face=cfg.min_face)
    except (FileNotFoundError, ValueError) as exc:
        raise InvalidInput(str(exc)) from exc
    if not index.items:
        raise InvalidInput(f"{data}: no usable {cfg.dataset} clip ({index.summary()})")
    print(index.summary(), file=sys.stderr)
    t1 = time.perf_counter()
    audio_cfg = AudioConfig()
    try:
        feats = extract_dataset(
            index,
            face_cfg,
            audio_cfg,
            cfg.cache or out / "cache",
            cfg.workers,
            progress=cfg.progress,
        )
    except NoUsableDataError as exc:
        raise InvalidInput(str(exc)) from exc
    seconds["front_end"] = time.perf_counter() - t1
    if feats.failures:
        print(f"{len(feats.failures)} clip(s) skipped (listed in metrics.json)", file=sys.stderr)
    tcfg = TrainConfig(
        epochs_vision=cfg.epochs_vision,
        epochs_audio=cfg.epochs_audio,
        epochs_joint=cfg.epochs_joint,
        joint_convs=cfg.joint_convs,
        finetune_fer=cfg.finetune_vision,
        audio_swap=cfg.audio_swap,
        val_fraction=cfg.val_fraction,
        seed=cfg.seed,
    )
    t2 = time.perf_counter()
    try:
        result = train_mccnn(feats, tcfg, MCCNNConfig(vision=cfg.vision), progress=cfg.progress)
    except ValueError as exc:
        raise InvalidInput(f"{data}: {exc}") from exc
    seconds["train"] = time.perf_counter() - t2
    real: dict[str, Any] = {}
    if cfg.real_face:
        t3 = time.perf_counter()
        clip = cfg.real_face_clip
        if clip is None:
            clip = out / "real_face" / "astronaut.mp4"
            if not clip.is_file():
                clip.parent.mkdir(parents=True, exist_ok=True)
                astronaut_clip(clip)
        real = real_face_reading(result.model, face_cfg, audio_cfg, clip)
        seconds["real_face"] = time.perf_counter() - t3
    seconds["total"] = time.perf_counter() - t0
    accuracies = ("val_accuracy_fused", "val_accuracy_vision", "val_accuracy_audio")
    split = ("train_actors", "val_actors", "train_windows", "val_windows")
    metrics: dict[str, Any] = {
        **{k: result.metrics[k] for k in accuracies},
        **(
            {
                "real_face_happiness": real["happiness"],
                "real_face_happiness_vision": real["happiness_vision"],
            }
            if real
            else {}
        ),
        "vision": cfg.vision,
        "finetune_vision": cfg.finetune_vision,
        "dataset": cfg.dataset,
        "data": str(data),
        "seed": cfg.seed,
        "clips_used": len(feats.clip_names),
        "clips_failed": feats.failures,
        "files_left_out": dict(index.skipped),
        "excluded_actors": sorted(cfg.exclude_actors),
        **{k: result.metrics[k] for k in split},
        "confusion_fused": result.confusions["fused"].tolist(),
        "seconds": {k: round(v, 1) for k, v in seconds.items()},
        "train_config": dataclasses.asdict(tcfg),
        "history": result.history,
        **({"real_face": real} if real else {}),
    }
    provenance = {
        "vision": cfg.vision,
        "dataset": cfg.dataset,
        "seed": cfg.seed,
        "val_accuracy_fused": metrics["val_accuracy_fused"],
    }
    save_checkpoint(out / "mccnn.pt", result.model, face_cfg, audio_cfg, provenance)
    write_json(out / "metrics.json", metrics)
    plot_history(out / "training_curve.png", result.history)
    plot_confusions(out / "confusion_matrix.png", result.confusions)
    return metrics
