"""Benchmark of the face: wavelet rasterisation, rendering with static and changing LEDs,
and writing a 10 s video. Prints one JSON line.

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_render.py

The change ratio compares the same scene at the same size, through the same calls: every
frame sets an expression and renders the front camera. In the static run the expression is
always the same, so the LEDs never change; in the changing run every frame shows a different
LED pattern (checked: each ``set_expression`` must report a change). Because this machine is
shared and noisy, the two runs are timed in many short alternating blocks (static, changing,
then changing, static, ...), so that both see the same load, and each size reports:

- ``render_fps_<size>_static`` / ``_changing``: the best block of each (what the machine does
  when left alone), and ``..._median``: the typical block;
- ``render_change_ratio_<size>``: the median over neighbouring block pairs of static time /
  changing time (a burst of load hits both blocks of a pair alike);
- ``render_change_ratio_<size>_cpu``: the same from the process' CPU time (llvmpipe's
  threads included), which other processes disturb less than wall time.

``render_change_ratio`` is the lower of the two sizes' wall-time ratios. A bare one-box MuJoCo
scene is timed alongside as the in-process baseline (``bare_scene_fps_<size>``).
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import numpy.typing as npt

from affect.emotions import EMOTIONS
from affect.expression.layout import preset
from nicosim.head import NicoHead
from nicosim.render import ensure_gl_backend
from nicosim.video import render_expression_video
from nicosim.wavelet import rasterize, rasterize_batch

BARE = """<mujoco><visual><quality shadowsize="0" offsamples="0"/>
<global offwidth="640" offheight="480"/></visual><worldbody>
<light pos="0 0 3" castshadow="false"/><geom type="box" size=".1 .1 .1"/>
<camera name="c" pos="0 -1 0" xyaxes="1 0 0 0 0 1"/></worldbody></mujoco>"""

BLOCK = 10
"""Frames per timed block."""
PAIRS = 60
"""Static/changing block pairs per size."""


def best_rate(fn: Callable[[int], object], n: int, rounds: int = 3) -> float:
    """Best calls per second of ``fn(n)`` (which does n calls) over a few rounds."""
    best = 0.0
    for _ in range(rounds):
        t = time.perf_counter()
        fn(n)
        best = max(best, n / (time.perf_counter() - t))
    return best


def changing_codes(n: int, seed: int = 0) -> npt.NDArray[np.float32]:
    """``n`` random codes, each lighting other LEDs than the one before it."""
    rng = np.random.default_rng(seed)
    codes = [preset("neutral")]
    while len(codes) <= n:
        code = rng.uniform(-1, 1, size=16).astype(np.float32)
        if rasterize(code) != rasterize(codes[-1]):
            codes.append(code)
    return np.stack(codes[1:])


def timed(fn: Callable[[], None]) -> tuple[float, float]:
    """(wall, CPU) seconds per frame of BLOCK calls of ``fn``."""
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(BLOCK):
        fn()
    return (time.perf_counter() - wall) / BLOCK, (time.process_time() - cpu) / BLOCK


def compare(head: NicoHead, width: int, height: int) -> dict[str, float]:
    """Time static and changing frames in alternating blocks; see the module docstring."""
    static_code = preset("happiness")
    codes = changing_codes(2 * BLOCK * (PAIRS + 2))
    head.set_expression(static_code)
    state = {"next": 0, "changes": 0}

    def static() -> None:
        head.set_expression(static_code)
        head.render("front", width, height)

    def changing() -> None:
        state["changes"] += head.set_expression(codes[state["next"] % len(codes)])
        state["next"] += 1
        head.render("front", width, height)

    timed(static), timed(changing)  # warm-up
    times: dict[str, list[tuple[float, float]]] = {"static": [], "changing": []}
    state["changes"] = state["next"] = 0
    for pair in range(PAIRS):
        order = ("static", "changing") if pair % 2 == 0 else ("changing", "static")
        for name in order:
            if name == "static":
                static()  # shows and uploads the static face: no timed frame changes LEDs
            times[name].append(timed(static if name == "static" else changing))
    if state["changes"] != state["next"]:
        raise RuntimeError(f"only {state['changes']} of {state['next']} frames changed LEDs")
    walls = {k: [w for w, _ in v] for k, v in times.items()}
    cpus = {k: [c for _, c in v] for k, v in times.items()}
    pair_ratio = [s / c for s, c in zip(walls["static"], walls["changing"], strict=True)]
    cpu_ratio = [s / c for s, c in zip(cpus["static"], cpus["changing"], strict=True)]
    return {
        "static": 1.0 / min(walls["static"]),
        "changing": 1.0 / min(walls["changing"]),
        "static_median": 1.0 / statistics.median(walls["static"]),
        "changing_median": 1.0 / statistics.median(walls["changing"]),
        "ratio": statistics.median(pair_ratio),
        "ratio_cpu": statistics.median(cpu_ratio),
    }


def bare_fps(model: mujoco.MjModel, data: mujoco.MjData, width: int, height: int) -> float:
    """Best frames per second of the bare scene at this size."""
    with mujoco.Renderer(model, height, width) as renderer:

        def frames(n: int) -> None:
            for _ in range(n):
                renderer.update_scene(data, "c")
                renderer.render()

        frames(10)
        return best_rate(frames, 100, 5)


def main() -> None:
    rng = np.random.default_rng(0)
    codes = rng.uniform(-1, 1, size=(20000, 16)).astype(np.float32)
    rasterize_batch(codes[:100])
    raster_batch = best_rate(lambda n: rasterize_batch(codes[:n]), 20000)
    raster_single = best_rate(lambda n: [rasterize(c) for c in codes[:n]], 2000)

    result: dict[str, float | str] = {
        "backend": ensure_gl_backend(),  # bare_fps makes mujoco.Renderers of its own
        "raster_codes_per_s": round(raster_batch),
        "raster_single_codes_per_s": round(raster_single),
    }
    head = NicoHead()
    bare_model = mujoco.MjModel.from_xml_string(BARE)
    bare_data = mujoco.MjData(bare_model)
    mujoco.mj_forward(bare_model, bare_data)
    ratios = []
    for width, height in ((320, 240), (640, 480)):
        tag = f"{width}x{height}"
        rates = compare(head, width, height)
        bare = bare_fps(bare_model, bare_data, width, height)
        for key in ("static", "changing", "static_median", "changing_median"):
            result[f"render_fps_{tag}_{key}"] = round(rates[key], 1)
        result[f"render_change_ratio_{tag}"] = round(rates["ratio"], 3)
        result[f"render_change_ratio_{tag}_cpu"] = round(rates["ratio_cpu"], 3)
        result[f"bare_scene_fps_{tag}"] = round(bare, 1)
        result[f"changing_vs_bare_{tag}"] = round(rates["changing"] / bare, 3)
        ratios.append(rates["ratio"])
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
