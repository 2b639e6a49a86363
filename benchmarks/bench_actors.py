"""Do the synthetic actors look like faces to a network trained on real ones? Prints ONE JSON
line.

Held-out actors (17.. by default: the default perception trains on actors 1..16 of seed 0,
and the replay's participants are 17, 18, ...) act the five emotions; every clip is written
as the training set's clips are (H.264 + AAC mp4, ultrafast) and read back through the
project's own front-end (:func:`affect.perception.clip.clip_inputs`: dlib with default
settings, 64x64 crops, the mean of every 12 frames). The FER2013 mini-Xception
(:mod:`affect.perception.fer2013`, trained on real 48x48 photographs) reads each window's
mean face; a window agrees when the argmax over its seven classes is the intended emotion.

Figures: ``fer2013_agreement`` per emotion (windows that agree over all windows of that
emotion) and ``fer2013_mean`` over the five; ``confusion`` (FER2013 class counts per acted
emotion); ``dlib_detection_rate``, frames with a face over frames decoded. Clips per actor:
each emotion at normal and strong intensity (statement 1), neutral in both statements, so
every emotion has two clips per actor.

    .venv/bin/python benchmarks/bench_actors.py [--first-actor 17] [--actors 6]
        [--difficulty 1.0] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import soxr
import torch
from tqdm import tqdm

from affect.data.synthetic import SyntheticConfig, render_clip
from affect.emotions import EMOTIONS
from affect.media import write_mp4
from affect.perception.clip import clip_inputs
from affect.perception.face_crops import FaceConfig, FaceDetector
from affect.perception.fer2013 import (
    FER2013_CLASSES,
    FER2013_TO_NICO,
    load_fer2013,
    preprocess_faces,
)


def plan(first: int, n: int) -> list[tuple[int, str, int, int]]:
    """(actor, emotion, intensity, statement) of every clip."""
    clips = []
    for actor in range(first, first + n):
        for emotion in EMOTIONS:
            takes = [(1, 1), (1, 2)] if emotion == "neutral" else [(1, 1), (2, 1)]
            clips += [(actor, emotion, i, s) for i, s in takes]
    return clips


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--first-actor", type=int, default=17)
    ap.add_argument("--actors", type=int, default=6)
    ap.add_argument("--difficulty", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    t0 = time.perf_counter()
    torch.set_num_threads(1)
    net = load_fer2013()
    cfg = SyntheticConfig(seed=args.seed, difficulty=args.difficulty)
    det = FaceDetector(FaceConfig())
    nico_to_fer = {v: k for k, v in FER2013_TO_NICO.items()}
    hits = dict.fromkeys(EMOTIONS, 0)
    windows = dict.fromkeys(EMOTIONS, 0)
    confusion = {e: dict.fromkeys(FER2013_CLASSES, 0) for e in EMOTIONS}
    decoded = missing = 0
    clips = plan(args.first_actor, args.actors)
    with tempfile.TemporaryDirectory() as tmp:
        for actor, emotion, intensity, statement in tqdm(clips, desc="actors", unit="clip"):
            frames, audio = render_clip(cfg, actor, emotion, intensity, statement, 1)
            path = Path(tmp) / f"{actor}-{emotion}-{intensity}-{statement}.mp4"
            voice = soxr.resample(audio, 16000, cfg.sample_rate).astype(np.float32)
            write_mp4(path, frames, cfg.fps, voice, cfg.sample_rate, preset="ultrafast")
            ci = clip_inputs(path, detector=det)
            decoded += ci.n_frames // 12 * 12  # the frames the front-end decoded
            missing += ci.frames_without_face
            with torch.no_grad():
                p = net.probabilities(preprocess_faces(ci.faces.transpose(0, 2, 3, 1)))
            read = p.argmax(dim=1).numpy()
            for k in read:
                confusion[emotion][FER2013_CLASSES[k]] += 1
            hits[emotion] += int(np.sum(read == FER2013_CLASSES.index(nico_to_fer[emotion])))
            windows[emotion] += len(read)
            path.unlink()
    agreement = {e: round(hits[e] / windows[e], 3) for e in EMOTIONS}
    print(
        json.dumps(
            {
                "benchmark": "actors",
                "fer2013_agreement": agreement,
                "fer2013_mean": round(float(np.mean(list(agreement.values()))), 3),
                "dlib_detection_rate": round(1.0 - missing / decoded, 4),
                "frames_decoded": decoded,
                "frames_without_face": missing,
                "windows": sum(windows.values()),
                "actors": list(range(args.first_actor, args.first_actor + args.actors)),
                "clips": len(clips),
                "difficulty": args.difficulty,
                "seed": args.seed,
                "confusion": confusion,
                "seconds": round(time.perf_counter() - t0, 1),
            }
        )
    )


if __name__ == "__main__":
    main()
