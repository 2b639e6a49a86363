"""Speed of the perception front-end and the MCCNN on a 10 s, 640x480, 25 fps clip with sound.

Prints ONE JSON line. Per pass (dlib detection on every frame, and the same clip treated as
already framed on the face, ``detector=none``): seconds of each stage from an instrumented
pass run one stage after the other (video decoding, face detection, face crops and means,
audio features, of which ``audio_read_s`` is decoding and resampling, and the CNN; the
pipeline itself runs the audio in a second thread while the video decodes), and the end-to-end
wall time (best of ``--repeats``) of the front-end, i.e. ``clip_inputs``: decoding, detection,
crops, 12-frame means, audio decoding and log-mels; and of front-end plus ``MCCNN.encode``.
``realtime_factor_dlib`` and ``realtime_factor_framed`` are clip seconds over front-end
seconds; ``*_with_cnn`` include the CNN. ``front_end_cpu_s`` is the process CPU time of the
best front-end run (all threads), a figure that other load on the machine disturbs less. The
clip is a synthetic actor rendered at 640x480 (face about 200 px), written as H.264/AAC mp4.
Imports, librosa's JIT cache and the detector's construction are warmed up first (a process
pays them once).

    .venv/bin/python benchmarks/bench_perception.py [--seconds 10] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from affect.data.synthetic import SyntheticConfig, render_clip
from affect.media import iter_frames, probe, read_audio, write_mp4
from affect.perception.audio import AudioConfig, audio_mels
from affect.perception.clip import clip_inputs
from affect.perception.face_crops import FaceConfig, FaceDetector, crop_face
from affect.perception.mccnn import MCCNN


def make_clip(path: Path, seconds: float) -> None:
    """Render and write the benchmark clip."""
    import soxr

    cfg = SyntheticConfig(n_actors=1, duration_s=seconds, width=640, height=480, seed=42)
    frames, audio = render_clip(cfg, 1, "happiness", 2, 1, 1)
    write_mp4(path, frames, 25.0, soxr.resample(audio, 16000, 48000), 48000)


def whole(
    path: Path, fc: FaceConfig, det: FaceDetector, model: MCCNN
) -> tuple[float, float, int, float]:
    """Wall times of the front-end (decoding included) and the CNN, windows, front-end CPU."""
    t, c = time.perf_counter(), time.process_time()
    ci = clip_inputs(path, None, fc, AudioConfig(), det)
    t_front, c_front = time.perf_counter() - t, time.process_time() - c
    t = time.perf_counter()
    model.encode(torch.from_numpy(ci.faces), torch.from_numpy(ci.mels))
    return t_front, time.perf_counter() - t, len(ci.faces), c_front


def stages(path: Path, fc: FaceConfig, det: FaceDetector, model: MCCNN) -> dict[str, float]:
    """Seconds of each stage, measured separately."""
    t = time.perf_counter()
    framed = fc.detector == "none"  # the pipeline lets the decoder scale framed clips
    # ... and stops after the last complete window, as the pipeline does
    limit = probe(path).frames // fc.frames_per_mean * fc.frames_per_mean or None
    frames = list(iter_frames(path, (fc.crop_size, fc.crop_size) if framed else None, limit))
    out = {"decode_s": time.perf_counter() - t}
    t = time.perf_counter()
    boxes, prev = [], None
    for f in frames:
        prev = det.detect(f, prev)
        boxes.append(prev)
    out["detect_s"] = time.perf_counter() - t
    t = time.perf_counter()
    acc = []
    for i in range(0, len(frames) - 11, 12):
        crops = [
            crop_face(f, b) for f, b in zip(frames[i : i + 12], boxes[i : i + 12], strict=True) if b
        ]
        acc.append(np.mean(crops, axis=0, dtype=np.float32).transpose(2, 0, 1) / 255.0)
    faces = torch.from_numpy(np.stack(acc).astype(np.float32))
    out["crops_s"] = time.perf_counter() - t
    t = time.perf_counter()
    y = read_audio(path)
    out["audio_read_s"] = time.perf_counter() - t
    mels = audio_mels(y, str(path), AudioConfig(), 25.0, 12, len(acc))
    out["audio_s"] = time.perf_counter() - t
    t = time.perf_counter()
    model.encode(faces, torch.from_numpy(mels))
    out["cnn_s"] = time.perf_counter() - t
    return out


def main() -> None:
    """Run the benchmark and print one JSON line."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3, help="best of N end-to-end runs")
    args = ap.parse_args()
    torch.set_num_threads(2)
    torch.manual_seed(0)
    model = MCCNN().eval()
    with tempfile.TemporaryDirectory() as tmp:
        clip = Path(tmp) / "bench.mp4"
        make_clip(clip, args.seconds)
        warm = Path(tmp) / "warm.mp4"
        make_clip(warm, 1.0)
        result: dict[str, object] = {
            "benchmark": "perception",
            "clip": {"seconds": args.seconds, "width": 640, "height": 480, "fps": 25},
            "torch_threads": torch.get_num_threads(),
            "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        }
        for name, fc in (("dlib", FaceConfig()), ("framed", FaceConfig(detector="none"))):
            det = FaceDetector(fc)
            whole(warm, fc, det, model)  # warm-up: imports, JIT cache, allocations
            runs = [whole(clip, fc, det, model) for _ in range(args.repeats)]
            best = min(runs, key=lambda r: r[0])
            front = best[0]
            both = min(r[0] + r[1] for r in runs)
            st = stages(clip, fc, det, model)
            result[name] = {k: round(v, 3) for k, v in st.items()} | {
                "front_end_s": round(front, 3),
                "front_end_cpu_s": round(best[3], 3),
                "with_cnn_s": round(both, 3),
                "windows": runs[0][2],
            }
            result[f"realtime_factor_{name}"] = round(args.seconds / front, 2)
            result[f"realtime_factor_{name}_with_cnn"] = round(args.seconds / both, 2)
        print(json.dumps(result))


if __name__ == "__main__":
    main()
