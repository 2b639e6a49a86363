"""One perception for both worlds: held-out synthetic actors and the one real face offline.

For each vision channel asked for (``paper``: the paper's small CNN; ``fer2013``: the FER2013
real-face network, frozen; ``fer2013-finetuned``: the same, fine-tuned), trains the perception
as ``nicosim train perception`` does (the project's defaults unless told otherwise, same
synthetic actors, same seed) and reports what its ``metrics.json`` records: the fused, vision
and audio accuracies on held-out synthetic actors, and the fraction of the camera-format
astronaut clip's 12-frame windows (:mod:`affect.data.real_face`) the fused network (and the
vision channel alone) reads as happiness. Prints ONE JSON line.

The synthetic actors are generated once into ``--data`` (reused when there) and the front-end
inputs cached in ``--cache``, so the variants differ in their network only.

    .venv/bin/python benchmarks/bench_real_face.py --out /tmp/real_face \
        [--variants paper,fer2013] [--actors 16] [--epochs-vision 10 ...]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

from affect.data.real_face import astronaut_clip
from nicosim.training.perception import PerceptionTraining, train_perception

VARIANTS: dict[str, dict[str, object]] = {
    "paper": {"vision": "paper", "audio_swap": 0.0},  # the paper's perception, as it was
    "fer2013": {"vision": "fer2013"},  # the project's default
    "fer2013-no-swap": {"vision": "fer2013", "audio_swap": 0.0},
    "fer2013-finetuned": {"vision": "fer2013", "finetune_vision": True},
}


def main() -> None:
    """Train each variant and print one JSON line."""
    d = PerceptionTraining(out=Path())
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="folder of the runs")
    ap.add_argument("--data", type=Path, help="synthetic actors (default OUT/synthetic)")
    ap.add_argument("--cache", type=Path, help="front-end cache (default OUT/cache)")
    ap.add_argument("--variants", default="paper,fer2013", help=f"of {', '.join(VARIANTS)}")
    ap.add_argument("--actors", type=int, default=d.actors)
    ap.add_argument("--seed", type=int, default=d.seed)
    ap.add_argument("--epochs-vision", type=int, default=d.epochs_vision)
    ap.add_argument("--epochs-audio", type=int, default=d.epochs_audio)
    ap.add_argument("--epochs-joint", type=int, default=d.epochs_joint)
    args = ap.parse_args()
    names = [v.strip() for v in args.variants.split(",") if v.strip()]
    bad = [v for v in names if v not in VARIANTS]
    if bad or not names:
        ap.error(f"--variants: unknown {bad}; use {', '.join(VARIANTS)}")
    args.out.mkdir(parents=True, exist_ok=True)
    clip = args.out / "astronaut.mp4"
    if not clip.is_file():
        astronaut_clip(clip)
    result: dict[str, object] = {
        "benchmark": "real_face",
        "actors": args.actors,
        "seed": args.seed,
        "epochs": [args.epochs_vision, args.epochs_audio, args.epochs_joint],
        "clip": "astronaut, 1280x720, 25 fps, 5 s, espeak-ng speech",
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
    }
    for name in names:
        t = time.perf_counter()
        m = train_perception(
            PerceptionTraining(
                out=args.out / name,
                data=args.data or args.out / "synthetic",
                cache=args.cache or args.out / "cache",
                seed=args.seed,
                actors=args.actors,
                epochs_vision=args.epochs_vision,
                epochs_audio=args.epochs_audio,
                epochs_joint=args.epochs_joint,
                real_face_clip=clip,
                progress=False,
                **VARIANTS[name],  # type: ignore[arg-type]
            )
        )
        result[name] = {
            "val_accuracy_fused": round(m["val_accuracy_fused"], 4),
            "val_accuracy_vision": round(m["val_accuracy_vision"], 4),
            "val_accuracy_audio": round(m["val_accuracy_audio"], 4),
            "real_face_happiness": m["real_face_happiness"],
            "real_face_happiness_vision": m["real_face_happiness_vision"],
            "real_face_windows": m["real_face"]["windows"],
            "real_face_perceived": m["real_face"]["perceived"],
            "val_windows": m["val_windows"],
            "train_s": m["seconds"]["train"],
            "wall_s": round(time.perf_counter() - t, 1),
        }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
