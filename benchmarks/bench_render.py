"""Benchmark of the face: wavelet rasterisation, rendering with static and changing LEDs,
and writing a 10 s video. Prints one JSON line.

Rendering is timed in interleaved rounds (static, changing, and a bare one-box MuJoCo scene
as the in-process baseline) and the best round of each is kept, because this machine is
shared and noisy; ratios against the baseline are more telling than absolute rates.

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_render.py
"""

# ruff: noqa: I001  (nicosim must be imported before mujoco: it picks the GL back-end)
from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

import nicosim  # chooses the GL back-end before mujoco is imported
import mujoco
import numpy as np

from affect.emotions import EMOTIONS
from affect.expression.layout import preset
from nicosim.head import NicoHead
from nicosim.render import render_expression_video
from nicosim.wavelet import rasterize, rasterize_batch

BARE = """<mujoco><visual><quality shadowsize="0" offsamples="0"/>
<global offwidth="640" offheight="480"/></visual><worldbody>
<light pos="0 0 3" castshadow="false"/><geom type="box" size=".1 .1 .1"/>
<camera name="c" pos="0 -1 0" xyaxes="1 0 0 0 0 1"/></worldbody></mujoco>"""


def best_rate(fn, n: int, rounds: int = 3) -> float:  # type: ignore[no-untyped-def]
    best = 0.0
    for _ in range(rounds):
        t = time.perf_counter()
        fn(n)
        best = max(best, n / (time.perf_counter() - t))
    return best


def main() -> None:
    rng = np.random.default_rng(0)
    codes = rng.uniform(-1, 1, size=(20000, 16)).astype(np.float32)
    rasterize_batch(codes[:100])
    raster_batch = best_rate(lambda n: rasterize_batch(codes[:n]), 20000)
    raster_single = best_rate(lambda n: [rasterize(c) for c in codes[:n]], 2000)

    result: dict[str, float | str] = {
        "backend": nicosim.GL_BACKEND,
        "raster_codes_per_s": round(raster_batch),
        "raster_single_codes_per_s": round(raster_single),
    }
    head = NicoHead()
    bare_model = mujoco.MjModel.from_xml_string(BARE)
    bare_data = mujoco.MjData(bare_model)
    mujoco.mj_forward(bare_model, bare_data)
    ratios = []
    for width, height in ((320, 240), (640, 480)):
        bare = mujoco.Renderer(bare_model, height, width)
        static_code = preset("happiness")

        def static(n: int, w: int = width, h: int = height, c: np.ndarray = static_code) -> None:
            for _ in range(n):
                head.set_expression(c)
                head.render("front", w, h)

        def changing(n: int, w: int = width, h: int = height) -> None:
            for i in range(n):
                head.set_expression(codes[i])  # a random face: new LEDs every frame
                head.render("front", w, h)

        def baseline(n: int, r: mujoco.Renderer = bare) -> None:
            for _ in range(n):
                r.update_scene(bare_data, "c")
                r.render()

        static(10), changing(10), baseline(10)
        rates = {"static": 0.0, "changing": 0.0, "bare": 0.0}
        for _ in range(5):
            rates["static"] = max(rates["static"], best_rate(static, 100, 1))
            rates["changing"] = max(rates["changing"], best_rate(changing, 100, 1))
            rates["bare"] = max(rates["bare"], best_rate(baseline, 100, 1))
        bare.close()
        tag = f"{width}x{height}"
        result[f"render_fps_{tag}_static"] = round(rates["static"], 1)
        result[f"render_fps_{tag}_changing"] = round(rates["changing"], 1)
        result[f"bare_scene_fps_{tag}"] = round(rates["bare"], 1)
        result[f"changing_vs_bare_{tag}"] = round(rates["changing"] / rates["bare"], 3)
        ratios.append(rates["changing"] / rates["static"])
    result["render_change_ratio"] = round(min(ratios), 3)

    keys = [preset(e) for e in EMOTIONS]
    with tempfile.TemporaryDirectory() as tmp:
        best = float("inf")
        for _ in range(2):
            t = time.perf_counter()
            render_expression_video(
                head,
                Path(tmp) / "faces.mp4",
                keys,
                seconds_per=2.0,
                fps=25,
                size=(640, 480),
                progress=False,
            )
            best = min(best, time.perf_counter() - t)
    result["video_10s_seconds"] = round(best, 3)
    head.close()
    print(json.dumps(result))


if __name__ == "__main__":
    main()
