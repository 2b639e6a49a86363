"""Render the contact sheet of the synthetic actors: held-out actors (rows) acting the five
emotions (columns), each tile the strong take's frame at 1.6 s (neutral: the normal take), as
the training clips show it (difficulty 1: noise, side light, head motion).

    .venv/bin/python scripts/actor_sheet.py [--out docs/actors.png] [--first-actor 17]
        [--actors 6]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from affect.data.synthetic import SyntheticConfig, render_clip
from affect.emotions import EMOTIONS
from affect.io import atomic_write

COLUMNS = ("anger", "happiness", "neutral", "sadness", "surprise")


def sheet(first: int, n: int, tile: int = 96) -> np.ndarray:
    """The sheet as an RGB image."""
    assert set(COLUMNS) == set(EMOTIONS)
    cfg = SyntheticConfig(seed=0)
    label_h = 18
    out = np.full((label_h + n * tile, len(COLUMNS) * tile, 3), 255, np.uint8)
    for j, emotion in enumerate(COLUMNS):
        cv2.putText(
            out,
            emotion,
            (j * tile + 6, 13),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.42,
            (0, 0, 0),
            1,
            cv2.LINE_AA,
        )
        for i in range(n):
            frames, _ = render_clip(cfg, first + i, emotion, 1 if emotion == "neutral" else 2, 1, 1)
            f = frames[40]
            h, w = f.shape[:2]
            side = int(0.72 * h)  # the head and a little around it
            y0, x0 = (h - side) // 2 - int(0.03 * h), (w - side) // 2
            crop = f[y0 : y0 + side, x0 : x0 + side]
            y = label_h + i * tile
            out[y : y + tile, j * tile : (j + 1) * tile] = cv2.resize(
                crop, (tile, tile), interpolation=cv2.INTER_AREA
            )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("docs/actors.png"))
    ap.add_argument("--first-actor", type=int, default=17)
    ap.add_argument("--actors", type=int, default=6)
    args = ap.parse_args()
    img = cv2.cvtColor(sheet(args.first_actor, args.actors), cv2.COLOR_RGB2BGR)
    ok, png = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
    assert ok
    with atomic_write(args.out, "wb") as f:
        f.write(png.tobytes())
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
