"""The gap between the two worlds: perception from the clip's frames and from NICO's left eye.

The default replay's perception (the models cache's, built if missing) perceives the held-out
synthetic actors (the validation actors of its own training, never trained on) and the
camera-format real-face clip (:mod:`affect.data.real_face`) twice: ``direct`` (the clips' own
frames) and ``eyes`` (the clip on the seated stand-in's screen, seen by the left eye while the
neck tracks the face; :mod:`nicosim.eyes`). For each, it reports the frames with a face found,
the fused and the vision-only accuracy, and the real face's happiness share, at the default
seat and resolution and as the participant's distance (0.8, 1.2, 2.0 m) and the camera's
resolution (640x480, 1280x720) change. Accuracies of ``eyes`` are also given on the windows
both sensings kept (``*_same_windows``), with ``direct``'s on the same windows beside them.
It then runs a one-participant default replay with each sensing and reports their realtime
factors (dialogue seconds over processing seconds) and their ratio, measured in this process
one after the other, and what a whole 1920x1080 view and the stand-in's region alone take to
render (and a whole view with the floor's old 1 cm rendering grid beside its 0.5 m one).
Prints ONE JSON line.

    .venv/bin/python benchmarks/bench_eyes.py [--out /tmp/bench_eyes] [--clips 72] [--no-replay]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import platform
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from affect.data import read_dataset
from affect.data.real_face import astronaut_clip
from affect.emotions import EMOTIONS, emotion_index
from affect.perception.encoder import Encoding, Perception
from affect.perception.face_crops import NoFaceError
from nicosim.cache.models import ModelsConfig, default_cache, ensure_models
from nicosim.eyes.config import EYE_RESOLUTION, SensingConfig
from nicosim.eyes.sensing import EyeSensing

DISTANCES = (0.8, 1.2, 2.0)
RESOLUTIONS = ((640, 480), (1280, 720))


def _windows(enc: Encoding) -> dict[float, tuple[int, int]]:
    """Window start -> (fused, vision) predicted emotion index."""
    return dict(zip(enc.times.round(3).tolist(), zip(*_predictions(enc), strict=True), strict=True))


def _predictions(enc: Encoding) -> tuple[list[int], list[int]]:
    fused = enc.probabilities.argmax(axis=1).tolist()
    vision = _PERCEPTION.checkpoint.model.vision_logits(torch.from_numpy(enc.inputs.faces))
    return fused, vision.argmax(1).numpy().tolist()


_PERCEPTION: Perception


def _measure(
    clips: Sequence[tuple[Path, int]],
    real: Path,
    perceive: Any,
    frames_of: Any,
    reference: list[dict[float, tuple[int, int]]] | None,
) -> tuple[dict[str, Any], list[dict[float, tuple[int, int]]]]:
    """Figures of one sensing over the held-out clips and the real face."""
    found = frames = 0
    correct = {"fused": 0, "vision": 0}
    same = {"fused": 0, "vision": 0, "direct_fused": 0, "direct_vision": 0, "windows": 0}
    windows: list[dict[float, tuple[int, int]]] = []
    n_windows = 0
    t = time.perf_counter()
    for k, (clip, label) in enumerate(clips):
        try:
            enc, clip_frames, clip_found = perceive(clip)
        except NoFaceError:
            enc, (clip_frames, clip_found) = None, frames_of(clip)
        frames += clip_frames
        found += clip_found
        got = {} if enc is None else _windows(enc)
        windows.append(got)
        n_windows += len(got)
        for fused, vision in got.values():
            correct["fused"] += fused == label
            correct["vision"] += vision == label
        if reference is not None:
            for start, (fused, vision) in got.items():
                if start in reference[k]:
                    d_fused, d_vision = reference[k][start]
                    same["windows"] += 1
                    same["fused"] += fused == label
                    same["vision"] += vision == label
                    same["direct_fused"] += d_fused == label
                    same["direct_vision"] += d_vision == label
    seconds = time.perf_counter() - t
    happy = EMOTIONS.index("happiness")
    try:
        enc, real_frames, real_found = perceive(real)
        read_fused, read_vision = _predictions(enc)
        real_share: dict[str, Any] = {
            "happiness": round(float(np.mean(np.array(read_fused) == happy)), 3),
            "happiness_vision": round(float(np.mean(np.array(read_vision) == happy)), 3),
            "windows": len(read_fused),
        }
    except NoFaceError:
        real_frames, real_found = frames_of(real)
        real_share = {"happiness": 0.0, "happiness_vision": 0.0, "windows": 0}
    out: dict[str, Any] = {
        "faces_found": round(found / frames, 4) if frames else None,
        "real_face_faces_found": round(real_found / real_frames, 4) if real_frames else None,
        "accuracy_fused": round(correct["fused"] / n_windows, 4) if n_windows else 0.0,
        "accuracy_vision": round(correct["vision"] / n_windows, 4) if n_windows else 0.0,
        "windows": n_windows,
        "real_face": real_share,
        "seconds": round(seconds, 1),
        "frames": frames,
    }
    if reference is not None and same["windows"]:
        w = same["windows"]
        out |= {
            "same_windows": w,
            "accuracy_fused_same_windows": round(same["fused"] / w, 4),
            "direct_accuracy_fused_same_windows": round(same["direct_fused"] / w, 4),
            "accuracy_vision_same_windows": round(same["vision"] / w, 4),
            "direct_accuracy_vision_same_windows": round(same["direct_vision"] / w, 4),
        }
        out["fused_ratio_to_direct"] = round(
            out["accuracy_fused_same_windows"]
            / max(out["direct_accuracy_fused_same_windows"], 1e-9),
            4,
        )
    return out, windows


def _direct(perception: Perception) -> tuple[Any, Any]:
    def perceive(clip: Path) -> tuple[Encoding, int, int]:
        enc = perception.encode(clip)
        ci = enc.inputs
        return enc, ci.n_frames, ci.n_frames - ci.frames_without_face

    def frames_of(clip: Path) -> tuple[int, int]:
        from affect.media import probe

        return probe(clip).frames, 0

    return perceive, frames_of


def _eyes(perception: Perception, config: SensingConfig) -> tuple[Any, Any, EyeSensing]:
    eyes = EyeSensing(perception, config)

    def perceive(clip: Path) -> tuple[Encoding, int, int]:
        sight = eyes.perceive(clip)
        return sight.encoding, len(sight.pan), sight.faces_found

    def frames_of(clip: Path) -> tuple[int, int]:
        from affect.media import probe

        return probe(clip).frames, sum(b is not None for b in eyes.last_seen)

    return perceive, frames_of, eyes


def _render_costs(repeats: int = 30) -> dict[str, Any]:
    """Milliseconds of a whole 1920x1080 eye view and of the stand-in's region alone."""
    import mujoco

    from nicosim.eyes.camera import EyeView
    from nicosim.eyes.stand_in import SeatedScene
    from nicosim.head import NicoHead

    w, h = EYE_RESOLUTION
    with NicoHead() as head:
        seat = SeatedScene(head, SensingConfig(sensing="eyes"), (w, h)).seat
        mujoco.mj_forward(head.model, head.data)
        view = EyeView(head, "left_eye", (w, h), seat.changing)
        view.frame()
        t = time.perf_counter()
        for _ in range(repeats):
            head.render("left_eye", w, h)
        whole = (time.perf_counter() - t) / repeats
        t = time.perf_counter()
        for _ in range(repeats):
            view.frame()
        region = (time.perf_counter() - t) / repeats
        rw, rh = view.bounds[2:] if view.bounds else (0, 0)
    grid = {f"floor_grid_{g:g}m_ms": _floor_grid_ms(g, repeats) for g in (0.01, 0.5)}
    return {
        "whole_ms": round(1000 * whole, 2),
        "region_ms": round(1000 * region, 2),
        "region": [rw, rh],
        "whole_to_region": round(whole / region, 2),
        **grid,
    }


def _floor_grid_ms(grid_m: float, repeats: int) -> float:
    """Milliseconds of a whole 1920x1080 eye view (plain ``mujoco.Renderer``) with the floor
    plane's rendering grid at ``grid_m`` (the scene's is 0.5 m; it was 0.01 m)."""
    import mujoco

    from nicosim import paths
    from nicosim.head import PARTICIPANT_GROUP

    spec = mujoco.MjSpec.from_file(str(paths.scene_xml()))
    spec.geom("room_floor").size[2] = grid_m
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    option = mujoco.MjvOption()
    option.geomgroup[PARTICIPANT_GROUP] = 1
    w, h = EYE_RESOLUTION
    model.vis.global_.offwidth, model.vis.global_.offheight = w, h
    with mujoco.Renderer(model, h, w) as renderer:
        renderer.update_scene(data, "left_eye", scene_option=option)
        renderer.render()
        t = time.perf_counter()
        for _ in range(repeats):
            renderer.update_scene(data, "left_eye", scene_option=option)
            renderer.render()
        return round(1000 * (time.perf_counter() - t) / repeats, 2)


def _replay(out: Path, sensing: str) -> dict[str, Any]:
    from nicosim.cli import main

    shutil.rmtree(out, ignore_errors=True)
    with contextlib.redirect_stdout(sys.stderr):  # the one JSON line is the only output
        code = main(
            [
                "replay",
                "--out",
                str(out),
                "--participants",
                "1",
                "--no-video",
                "--quiet",
                "--sensing",
                sensing,
            ]
        )
    if code != 0:
        raise SystemExit(f"the {sensing} replay failed ({code})")
    timing = json.loads((out / "summary.json").read_text())["timing"]
    return {
        "realtime_factor": timing["realtime_factor"],
        "perception_s_per_dialogue_s": timing["seconds_per_dialogue_second"]["perception"],
        "dialogue_seconds": timing["dialogue_seconds"],
    }


def main() -> None:
    """Measure both sensings and print one JSON line."""
    global _PERCEPTION
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("/tmp/bench_eyes"), help="work folder")
    ap.add_argument("--clips", type=int, default=0, help="held-out clips (default: all)")
    ap.add_argument("--no-replay", action="store_true", help="skip the replays' timing")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    models = ensure_models(default_cache(), ModelsConfig(), progress=False)
    _PERCEPTION = perception = Perception.load(models.perception)
    folder = models.perception.parent
    val = set(json.loads((folder / "metrics.json").read_text())["val_actors"])
    items = [i for i in read_dataset("synthetic", folder / "synthetic").items if i.actor in val]
    if args.clips:
        items = items[:: max(1, len(items) // args.clips)][: args.clips]
    clips = [(i.video, emotion_index(i.emotion)) for i in items]
    real = args.out / "astronaut.mp4"
    if not real.is_file():
        astronaut_clip(real)
    perceive, frames_of = _direct(perception)
    direct, reference = _measure(clips, real, perceive, frames_of, None)
    result: dict[str, Any] = {
        "benchmark": "eyes",
        "held_out_clips": len(clips),
        "held_out_actors": sorted(val),
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "direct": direct,
    }
    settings = [("eyes", SensingConfig(sensing="eyes"))]
    settings += [
        (f"distance_{d:g}m", SensingConfig(sensing="eyes", distance_m=d)) for d in DISTANCES
    ]
    settings += [
        (f"resolution_{w}x{h}", SensingConfig(sensing="eyes", resolution=(w, h)))
        for w, h in RESOLUTIONS
    ]
    for name, config in settings:
        perceive, frames_of, eyes = _eyes(perception, config)
        try:
            result[name], _ = _measure(clips, real, perceive, frames_of, reference)
        finally:
            eyes.close()
        result[name]["distance_m"] = config.distance_m
        result[name]["resolution"] = "x".join(map(str, config.resolution))
    result["default_resolution"] = "x".join(map(str, EYE_RESOLUTION))
    result["render"] = _render_costs()
    for name in ("direct", *(n for n, _ in settings)):
        got = result[name]
        got["ms_per_frame"] = round(1000 * got["seconds"] / max(got["frames"], 1), 2)
    if not args.no_replay:
        rt = {s: _replay(args.out / f"replay-{s}", s) for s in ("direct", "eyes")}
        result["replay"] = rt | {
            "eyes_to_direct_time": round(
                rt["direct"]["realtime_factor"] / rt["eyes"]["realtime_factor"], 2
            )
        }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
