"""``nicosim train perception`` and ``nicosim encode CLIP``: the perception on the command line.

The help a user reads is :data:`TRAIN_DESCRIPTION`, the epilogs and the options' help, never
this docstring.

Training is :func:`nicosim.training.perception.train_perception` (what it writes is described
there); encoding runs :class:`affect.perception.encoder.Perception` on one clip.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from nicosim.errors import InvalidInput

__all__ = ["add_train_arguments", "encode_command", "register", "train_command"]

TRAIN_DESCRIPTION = """\
Train the audio-visual emotion perception (the paper's MCCNN: a vision channel, an audio
channel and a joint stage) on synthetic actors generated in --data, on RAVDESS or SAVEE, or
on your own clips listed in a CSV manifest (clip,emotion,actor[,audio]; docs/perception.md).
Writes OUT/mccnn.pt (the
checkpoint `nicosim encode` reads), OUT/metrics.json (accuracies on held-out actors) and
training curves.
"""

TRAIN_EPILOG = """\
examples:
  nicosim train perception --out runs/perception          synthetic actors, generated
  nicosim train perception --vision paper --audio-swap 0 --out runs/paper   as the paper
  nicosim train perception --dataset ravdess --data ~/RAVDESS --out runs/ravdess
  nicosim train perception --data clips.csv --out runs/mine      your own clips (a manifest)
"""

ENCODE_EPILOG = """\
examples:
  nicosim encode clip.mp4 --checkpoint runs/perception/mccnn.pt      a table per window
  nicosim encode clip.mp4 --checkpoint runs/perception/mccnn.pt --out clip_features.npz
  nicosim encode face.avi --audio voice.wav --checkpoint mccnn.pt --out features.json
"""


def register(subparsers: Any) -> None:
    """Add ``encode`` (``train perception`` is added by :mod:`nicosim.commands.train`)."""
    p = subparsers.add_parser(
        "encode",
        help="300-d features and emotions per 0.5 s of a clip",
        description="Run the trained perception network on a video clip with sound: one 300-d "
        "feature vector and one emotion estimate per 0.48 s window. Prints a table of the "
        "windows; --out saves the arrays.",
        epilog=ENCODE_EPILOG,
    )
    p.add_argument("clip", type=Path, help="video with sound (mp4, avi, ...)")
    p.add_argument(
        "--checkpoint", type=Path, required=True, help="mccnn.pt of `nicosim train perception`"
    )
    p.add_argument("--audio", type=Path, help="separate audio file (default: the clip's track)")
    p.add_argument(
        "--detector",
        choices=("dlib", "haar", "none"),
        help="the face detector, instead of the checkpoint's (none: the clip is framed on the "
        "face)",
    )
    p.add_argument(
        "--out", type=Path, help="save as .npz (features, probabilities, times) or .json"
    )
    p.set_defaults(func=encode_command)


def add_train_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``nicosim train perception``."""
    from nicosim.training.perception import DATASETS, DETECTORS, VISIONS, PerceptionTraining

    d = PerceptionTraining(out=Path())
    p.description = TRAIN_DESCRIPTION
    p.epilog = TRAIN_EPILOG
    p.add_argument(
        "--dataset",
        choices=DATASETS,
        help="what --data holds: synthetic actors, RAVDESS or SAVEE file names, or a manifest "
        f"(default: manifest for a .csv file, else {d.dataset})",
    )
    p.add_argument(
        "--data",
        type=Path,
        help="the data set's folder, or the manifest (synthetic: generated there if empty; "
        "default: OUT/synthetic)",
    )
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.add_argument("--seed", type=int, default=d.seed, help="seeds data generation and training")
    p.add_argument("--actors", type=int, default=d.actors, help="synthetic actors")
    p.add_argument(
        "--statements", type=int, default=d.statements, help="synthetic statements (1 or 2)"
    )
    p.add_argument("--difficulty", type=float, default=d.difficulty, help="synthetic difficulty")
    p.add_argument(
        "--detector",
        choices=DETECTORS,
        default=d.detector,
        help="how faces are found in the clips (none: the clips are framed on the face)",
    )
    p.add_argument(
        "--min-face", type=int, default=d.min_face, help="smallest face side to find (px)"
    )
    p.add_argument(
        "--vision",
        choices=VISIONS,
        default=d.vision,
        help="vision channel: paper (the paper's small CNN, trained here) or fer2013 (the "
        "FER2013 network trained on real faces, frozen)",
    )
    p.add_argument(
        "--finetune-vision",
        action="store_true",
        help="with --vision fer2013: fine-tune the real-face network too (slower)",
    )
    p.add_argument(
        "--audio-swap",
        type=float,
        default=d.audio_swap,
        help="fraction of the joint stage's windows trained with another window's audio, so "
        "a voice the network never learnt cannot overrule a face",
    )
    p.add_argument(
        "--no-real-face",
        action="store_true",
        help="skip reading the astronaut clip after training (real_face_happiness in "
        "metrics.json: the one labelled real face available offline)",
    )
    for stage, what in (
        ("vision", "the vision channel's pre-training"),
        ("audio", "the audio channel's pre-training"),
        ("joint", "the joint stage"),
    ):
        p.add_argument(
            f"--epochs-{stage}",
            type=int,
            default=getattr(d, f"epochs_{stage}"),
            help=f"epochs of {what}",
        )
    p.add_argument(
        "--val-fraction", type=float, default=d.val_fraction, help="fraction of actors held out"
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
    p.add_argument(
        "--workers", type=int, default=d.workers, help="threads for generation and front-end"
    )


def _actor_list(text: str) -> tuple[str, ...]:
    """``"19,20"`` -> ``("19", "20")`` (actor ids as the data set's reader names them)."""
    actors = tuple(a.strip() for a in text.split(",") if a.strip())
    if not actors:
        raise argparse.ArgumentTypeError(f"expected actor ids separated by commas, got {text!r}")
    return actors


def train_command(args: argparse.Namespace) -> int:
    """Run :func:`nicosim.training.perception.train_perception` with the options given."""
    from nicosim.replay.config import is_manifest
    from nicosim.training.perception import PerceptionTraining, train_perception

    dataset = args.dataset or ("manifest" if is_manifest(args.data) else "synthetic")
    cfg = PerceptionTraining(
        out=args.out,
        dataset=dataset,
        data=args.data,
        seed=args.seed,
        actors=args.actors,
        statements=args.statements,
        difficulty=args.difficulty,
        detector=args.detector,
        min_face=args.min_face,
        epochs_vision=args.epochs_vision,
        epochs_audio=args.epochs_audio,
        epochs_joint=args.epochs_joint,
        val_fraction=args.val_fraction,
        joint_convs=args.joint_convs,
        vision=args.vision,
        finetune_vision=args.finetune_vision,
        real_face=not args.no_real_face,
        audio_swap=args.audio_swap,
        exclude_actors=tuple(args.exclude_actors),
        workers=args.workers,
    )
    metrics = train_perception(cfg)
    accuracies = ("val_accuracy_fused", "val_accuracy_vision", "val_accuracy_audio")
    headline = {k: round(metrics[k], 3) for k in accuracies}
    if "real_face_happiness" in metrics:
        headline["real_face_happiness"] = round(metrics["real_face_happiness"], 3)
    print(json.dumps(headline | {"seconds": metrics["seconds"]["total"], "out": str(args.out)}))
    return 0


def encode_command(args: argparse.Namespace) -> int:
    """Encode one clip; print a table of windows, or save the arrays."""
    import numpy as np

    from affect.emotions import EMOTIONS
    from affect.io import save_npz, write_json
    from affect.media import MediaError
    from affect.perception.encoder import Perception
    from affect.perception.face_crops import NoFaceError

    if args.out is not None and args.out.suffix.lower() not in (".npz", ".json"):
        raise InvalidInput(f"--out {args.out}: use a .npz or .json file name")
    perception = Perception.load(args.checkpoint, args.detector)
    try:
        enc = perception.encode(args.clip, args.audio)
    except (MediaError, NoFaceError) as exc:
        raise InvalidInput(str(exc)) from exc
    if args.out is not None:
        suffix = args.out.suffix.lower()
        if suffix == ".npz":
            save_npz(
                args.out,
                "nicosim.clip_encoding",
                1,
                {
                    "features": enc.features,
                    "probabilities": enc.probabilities,
                    "times": enc.times,
                    "emotions": np.asarray(EMOTIONS),  # the order of the probabilities' columns
                    "perceived": np.asarray(enc.emotions),
                },
            )
        elif suffix == ".json":
            write_json(
                args.out,
                {
                    "clip": str(args.clip),
                    "times": enc.times.tolist(),
                    "emotion_order": list(EMOTIONS),
                    "emotions": enc.emotions,
                    "probabilities": enc.probabilities.round(4).tolist(),
                    "features": enc.features.round(5).tolist(),
                },
            )
        else:
            raise InvalidInput(f"--out {args.out}: use a .npz or .json file name")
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
    if args.out is not None:
        print(
            f"wrote {args.out} ({len(enc.times)} windows: features, probabilities of "
            f"{', '.join(EMOTIONS)}, times)",
            file=sys.stderr,
        )
    return 0
