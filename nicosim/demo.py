"""The demo job: a gallery of NICO's learned emotions and a video of smooth transitions.

This is what the README's first command runs on a fresh machine (no data set, no network).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import numpy.typing as npt

from affect.emotions import EMOTIONS
from affect.expression.layout import preset
from nicosim.errors import InvalidInput

__all__ = ["GALLERY", "contact_sheet", "gallery_codes", "run_demo"]

MIXED = {"happiness+surprise": ("happiness", "surprise")}
"""Mixed expressions of the gallery: the mean code of two presets."""


def gallery_codes() -> dict[str, npt.NDArray[np.float32]]:
    """The five learned presets and the mixed expressions, by name."""
    codes = {e: preset(e) for e in EMOTIONS}
    for name, (a, b) in MIXED.items():
        codes[name] = ((preset(a) + preset(b)) / 2.0).astype(np.float32)
    return codes


GALLERY = tuple(gallery_codes())


def contact_sheet(
    images: dict[str, npt.NDArray[np.uint8]], columns: int = 3
) -> npt.NDArray[np.uint8]:
    """Tile labelled images (all of one size) into one RGB image."""
    import cv2

    tiles = []
    for label, img in images.items():
        tile = img.copy()
        h = tile.shape[0]
        scale = max(0.5, h / 480.0)
        cv2.rectangle(tile, (0, 0), (tile.shape[1], int(34 * scale)), (40, 40, 44), -1)
        cv2.putText(
            tile,
            label,
            (int(10 * scale), int(24 * scale)),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.7 * scale,
            (245, 245, 245),
            max(1, int(2 * scale)),
            cv2.LINE_AA,
        )
        tiles.append(tile)
    blank = np.full_like(tiles[0], 255)
    while len(tiles) % columns:
        tiles.append(blank)
    rows = [np.concatenate(tiles[i : i + columns], axis=1) for i in range(0, len(tiles), columns)]
    return np.concatenate(rows, axis=0)


def run_demo(out: Path, size: tuple[int, int] = (640, 480), seconds_per: float = 1.5) -> Path:
    """Render the gallery, LED matrices and transition video into ``out``; return index.md.

    ``out`` becomes a gallery's folder (:func:`nicosim.folders.claim_folder`): a replay's, a
    study's or a tuning's folder is refused, unchanged.

    Raises:
        InvalidInput: ``out`` exists and is not a folder, cannot be created, or holds another
            command's output.
    """
    from affect.io import atomic_write
    from nicosim.folders import claim_folder
    from nicosim.head import NicoHead
    from nicosim.render import write_png
    from nicosim.video import render_expression_video

    if out.exists() and not out.is_dir():
        raise InvalidInput(f"output folder {out} exists and is not a folder")
    claim_folder(out, "gallery")
    try:
        (out / "faces").mkdir(exist_ok=True)
    except OSError as exc:
        raise InvalidInput(f"cannot create output folder {out}: {exc.strerror}") from None
    started = time.perf_counter()
    codes = gallery_codes()
    front: dict[str, npt.NDArray[np.uint8]] = {}
    lines = ["# NICO's face: the learned emotions", ""]
    lines += [
        "The five expressions the paper's network learned (as shipped with the NICO face",
        "software) and one mixed expression, rendered headless with MuJoCo.",
        "",
        "![gallery](gallery.png)",
        "",
        "Transitions between the emotions: [faces.mp4](faces.mp4)",
        "",
        "| expression | front | three-quarter | LEDs |",
        "|---|---|---|---|",
    ]
    with NicoHead() as head:
        for name, code in codes.items():
            head.set_expression(code)
            stem = name.replace("+", "_")
            front[name] = head.render("front", *size)
            write_png(out / "faces" / f"{stem}_front.png", front[name])
            write_png(
                out / "faces" / f"{stem}_three_quarter.png", head.render("three_quarter", *size)
            )
            with atomic_write(out / "faces" / f"{stem}_leds.txt", "w") as fh:
                fh.write(head.leds.to_text() + "\n")
            lines.append(
                f"| {name} | ![](faces/{stem}_front.png) | ![](faces/{stem}_three_quarter.png)"
                f" | [text](faces/{stem}_leds.txt) |"
            )
        write_png(out / "gallery.png", contact_sheet(front))
        keys = [codes[e] for e in EMOTIONS] + [codes[EMOTIONS[0]]]
        render_expression_video(head, out / "faces.mp4", keys, seconds_per=seconds_per, size=size)
    lines += ["", f"Rendered in {time.perf_counter() - started:.1f} s.", ""]
    index = out / "index.md"
    with atomic_write(index, "w") as fh:
        fh.write("\n".join(lines))
    return index
