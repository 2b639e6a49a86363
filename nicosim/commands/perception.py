"""Train the audio-visual emotion perception network (MCCNN); encode clips with it.

``nicosim train perception`` and ``nicosim encode CLIP``.

Training writes, in ``--out``: ``mccnn.pt`` (the checkpoint), ``metrics.json`` (held-out
accuracies of the fused network and of each channel, the split, the skipped clips, timings,
the per-epoch history), ``training_curve.png`` and ``confusion_matrix.png``; front-end inputs
are cached in ``--out/cache`` so a second run skips the front-end.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any

from nicosim.errors import UserError

__all__ = ["add_train_arguments", "encode_command", "register", "train_command"]

_EPILOG = """\
examples:
  nicosim train perception --out runs/perception             # synthetic actors, generated
  nicosim train perception --dataset ravdess --data ~/RAVDESS --out runs/ravdess
  nicosim encode clip.mp4 --checkpoint runs/perception/mccnn.pt --out clip_features.npz
"""


def register(subparsers: Any) -> None:
    """Add ``encode`` (``train perception`` is added by :mod:`nicosim.commands.train`)."""
    p = subparsers.add_parser(
        "encode",
        help="300-d features and emotions per 0.5 s of a clip",
        description="Run the trained perception network on a video clip with sound: one 300-d "
        "feature vector and one emotion estimate per 0.48 s window.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("clip", type=Path, help="video with sound (mp4, avi, ...)")
    p.add_argument("--checkpoint", type=Path, required=True, help="mccnn.pt from training")
    p.add_argument("--audio", type=Path, help="separate audio file (default: the clip's track)")
    p.add_argument(
        "--detector",
        choices=("dlib", "haar", "none"),
        help="override the checkpoint's face detector (none: clip framed on the face)",
    )
    p.add_argument(
        "--out", type=Path, help="save as .npz (features, probabilities, times) or .json"
    )
    p.set_defaults(func=encode_command)


def add_train_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``nicosim train perception``."""
    from affect.data.synthetic import SyntheticConfig
    from affect.perception.training import TrainConfig

    sc, tc = SyntheticConfig(), TrainConfig()
    p.epilog = _EPILOG
    p.add_argument("--dataset", choices=("synthetic", "ravdess", "savee"), default="synthetic")
    p.add_argument(
        "--data",
        type=Path,
        help="data folder (synthetic: generated there if empty; default OUT/synthetic)",
    )
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--seed", type=int, default=0, help="seeds data generation and training")
    p.add_argument("--actors", type=int, default=sc.n_actors, help="synthetic actors")
    p.add_argument(
        "--statements", type=int, default=sc.statements, help="synthetic statements (1 or 2)"
    )
    p.add_argument("--difficulty", type=float, default=sc.difficulty, help="synthetic difficulty")
    p.add_argument("--detector", choices=("dlib", "haar", "none"), default="dlib")
    p.add_argument("--min-face", type=int, default=100, help="smallest face side to find (px)")
    p.add_argument("--epochs-vision", type=int, default=tc.epochs_vision)
    p.add_argument("--epochs-audio", type=int, default=tc.epochs_audio)
    p.add_argument("--epochs-joint", type=int, default=tc.epochs_joint)
    p.add_argument(
        "--val-fraction", type=float, default=tc.val_fraction, help="fraction of actors held out"
    )
    p.add_argument(
        "--joint-convs",
        action="store_true",
        help="fine-tune the convolutions in the joint stage too, as the paper does (about "
        "four times slower); by default they stay as the channel pre-training left them",
    )
    p.add_argument(
        "--exclude-actors",
        type=_actor_list,
        default=(),
        metavar="A,B,...",
        help="actors left out of training and validation, e.g. a study's participants",
    )
    p.add_argument("--workers", type=int, default=2, help="threads for generation and front-end")


def _actor_list(text: str) -> tuple[str, ...]:
    """``"19,20"`` -> ``("19", "20")`` (actor ids as the data set's reader names them)."""
    actors = tuple(a.strip() for a in text.split(",") if a.strip())
    if not actors:
        raise argparse.ArgumentTypeError(f"expected actor ids separated by commas, got {text!r}")
    return actors


def train_command(args: argparse.Namespace) -> int:
    """Generate or read the data, extract, train, and write checkpoint, metrics and plots."""
    from affect.data import read_dataset
    from affect.data.synthetic import SyntheticConfig, generate
    from affect.io import write_json
    from affect.perception.audio import AudioConfig
    from affect.perception.checkpoint import save_checkpoint
    from affect.perception.faces import FaceConfig
    from affect.perception.features import NoUsableDataError, extract_dataset
    from affect.perception.plots import plot_confusions, plot_history
    from affect.perception.training import TrainConfig, train_mccnn

    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} is a file, not a folder")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    seconds: dict[str, float] = {}
    data = args.data
    if args.dataset == "synthetic":
        data = data or out / "synthetic"
        cfg = SyntheticConfig(
            n_actors=args.actors,
            statements=args.statements,
            difficulty=args.difficulty,
            seed=args.seed,
        )
        try:
            generate(data, cfg, workers=args.workers)
        except ValueError as exc:
            raise UserError(str(exc)) from exc
        seconds["generate"] = time.perf_counter() - t0
    elif data is None:
        raise UserError(f"--data is required for --dataset {args.dataset}")
    try:
        index = read_dataset(args.dataset, data).without_actors(args.exclude_actors)
        face_cfg = FaceConfig(detector=args.detector, min_face=args.min_face)
    except (FileNotFoundError, ValueError) as exc:
        raise UserError(str(exc)) from exc
    if not index.items:
        raise UserError(f"{data}: no usable {args.dataset} clip ({index.summary()})")
    print(index.summary(), file=sys.stderr)
    t1 = time.perf_counter()
    audio_cfg = AudioConfig()
    try:
        feats = extract_dataset(index, face_cfg, audio_cfg, out / "cache", args.workers)
    except NoUsableDataError as exc:
        raise UserError(str(exc)) from exc
    seconds["front_end"] = time.perf_counter() - t1
    if feats.failures:
        print(f"{len(feats.failures)} clip(s) skipped (listed in metrics.json)", file=sys.stderr)
    tcfg = TrainConfig(
        epochs_vision=args.epochs_vision,
        epochs_audio=args.epochs_audio,
        epochs_joint=args.epochs_joint,
        joint_convs=args.joint_convs,
        val_fraction=args.val_fraction,
        seed=args.seed,
    )
    t2 = time.perf_counter()
    try:
        result = train_mccnn(feats, tcfg)
    except ValueError as exc:
        raise UserError(f"{data}: {exc}") from exc
    seconds["train"] = time.perf_counter() - t2
    seconds["total"] = time.perf_counter() - t0
    metrics: dict[str, Any] = {
        **{
            k: result.metrics[k]
            for k in ("val_accuracy_fused", "val_accuracy_vision", "val_accuracy_audio")
        },
        "dataset": args.dataset,
        "data": str(data),
        "seed": args.seed,
        "clips_used": len(feats.clip_names),
        "clips_failed": feats.failures,
        "files_left_out": dict(index.skipped),
        "excluded_actors": sorted(args.exclude_actors),
        **{
            k: result.metrics[k]
            for k in ("train_actors", "val_actors", "train_windows", "val_windows")
        },
        "confusion_fused": result.confusions["fused"].tolist(),
        "seconds": {k: round(v, 1) for k, v in seconds.items()},
        "train_config": dataclasses.asdict(tcfg),
        "history": result.history,
    }
    save_checkpoint(
        out / "mccnn.pt",
        result.model,
        face_cfg,
        audio_cfg,
        {
            "dataset": args.dataset,
            "seed": args.seed,
            "val_accuracy_fused": metrics["val_accuracy_fused"],
        },
    )
    write_json(out / "metrics.json", metrics)
    plot_history(out / "training_curve.png", result.history)
    plot_confusions(out / "confusion_matrix.png", result.confusions)
    print(
        json.dumps(
            {
                k: round(metrics[k], 3)
                for k in ("val_accuracy_fused", "val_accuracy_vision", "val_accuracy_audio")
            }
            | {"seconds": metrics["seconds"]["total"], "out": str(out)}
        )
    )
    return 0


def encode_command(args: argparse.Namespace) -> int:
    """Encode one clip; print a table of windows, or save the arrays."""
    from affect.io import save_npz, write_json
    from affect.media import MediaError
    from affect.perception.encoder import Perception
    from affect.perception.faces import NoFaceError

    perception = Perception.load(args.checkpoint, args.detector)
    try:
        enc = perception.encode(args.clip, args.audio)
    except (MediaError, NoFaceError) as exc:
        raise UserError(str(exc)) from exc
    if args.out is not None:
        suffix = args.out.suffix.lower()
        if suffix == ".npz":
            save_npz(
                args.out,
                "nicosim-clip-encoding",
                1,
                {"features": enc.features, "probabilities": enc.probabilities, "times": enc.times},
            )
        elif suffix == ".json":
            write_json(
                args.out,
                {
                    "clip": str(args.clip),
                    "times": enc.times.tolist(),
                    "emotions": enc.emotions,
                    "probabilities": enc.probabilities.round(4).tolist(),
                    "features": enc.features.round(5).tolist(),
                },
            )
        else:
            raise UserError(f"--out {args.out}: use a .npz or .json file name")
    from affect.emotions import EMOTIONS

    print("time_s  emotion     " + " ".join(f"{e[:5]:>6}" for e in EMOTIONS))
    for t, e, p in zip(enc.times, enc.emotions, enc.probabilities, strict=True):
        print(f"{t:6.2f}  {e:<10}  " + " ".join(f"{v:6.3f}" for v in p))
    ci = enc.inputs
    print(
        f"{len(enc.times)} windows x {enc.features.shape[1]} features; "
        f"{ci.frames_without_face} of {ci.n_frames} frames without a face, "
        f"{ci.windows_dropped} window(s) dropped",
        file=sys.stderr,
    )
    return 0
