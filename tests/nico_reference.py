"""NICO's face drawing done the documented way, with PIL itself: the reference of the tests.

Written from the facts of issue 13 (NICO face software's ``draw_wavelet``, ``gen_mouth``,
``gen_eyebrowse``, ``sim_show_face`` and ``send_PIL``), plainly and one code at a time: numpy's
``linspace`` and the Ricker formula as NICO writes them, PIL's ``ImageDraw.line``, PIL's
rotations, NICO's face view pasted together with PIL, and ``np.packbits`` for the bytes.
"""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw

from affect.expression.layout import wavelet_slice


def draw_wavelet(image: Image.Image, ys: float, yo: float, xs: float, xo: float) -> None:
    """One wavelet into ``image`` as NICO's ``draw_wavelet(2, ys, yo, xs, xo, image)`` does."""
    length, (w, h) = 2, image.size
    dt = float(length) / w
    t = np.linspace(-length / 2 * xs + xo, (length - dt) / 2 * xs + xo, int(length / dt))
    f = 0.2
    y = (1.0 - 2.0 * (np.pi**2) * (f**2) * (t**2)) * np.exp(-(np.pi**2) * (f**2) * (t**2))
    y = y * ys + yo
    y = (y + 1) / 2 * h
    ImageDraw.Draw(image).line(list(zip(range(len(t)), y, strict=True)), fill=255)


def _wavelet(code: np.ndarray, name: str) -> tuple[float, float, float, float]:
    ys, yo, xs, xo = (float(v) for v in code[wavelet_slice(name)])
    return ys, yo, xs, xo


def device_images(code: np.ndarray) -> dict[str, Image.Image]:
    """The three bitmaps NICO's software sends: ``{"m": 8x16, "l": 8x8, "r": 8x8}`` images."""
    mouth = Image.new("L", (16, 8))
    draw_wavelet(mouth, *_wavelet(code, "upper_lip"))
    draw_wavelet(mouth, *_wavelet(code, "lower_lip"))
    left = Image.new("L", (8, 8))
    draw_wavelet(left, *_wavelet(code, "left_brow"))
    ys, yo, xs, xo = _wavelet(code, "right_brow")
    right = Image.new("L", (8, 8))
    draw_wavelet(right, -ys, -yo, xs, xo)
    return {"m": mouth.rotate(90, expand=1), "l": left.rotate(270), "r": right.rotate(90)}


def face_view(code: np.ndarray) -> dict[str, np.ndarray]:
    """The viewer's matrices, cut from NICO's ``sim_show_face`` image (18 x 24 pixels)."""
    images = device_images(code)
    face = Image.new("L", (24, 18))
    draw = ImageDraw.Draw(face)
    draw.ellipse((9, 2, 13, 6), fill=255)
    draw.ellipse((9, 11, 13, 15), fill=255)
    face.paste(images["l"], (0, 10))
    face.paste(images["r"], (0, 0))
    face = face.rotate(180)
    face.paste(images["m"], (0, 1))
    view = np.asarray(face.rotate(90, expand=1)) > 0
    assert view.shape == (24, 18)
    return {"left_brow": view[0:8, 0:8], "right_brow": view[0:8, 10:18], "mouth": view[16:24, 1:17]}


def raw_commands(code: np.ndarray) -> dict[str, tuple[str, str]]:
    """(command, reply) per display, as NICO's ``send_PIL`` builds them."""
    out = {}
    verbose = {"m": "mouth:", "l": "eyebrow l ", "r": "eyebrow r "}
    for disp, image in device_images(code).items():
        packed = np.packbits(np.asarray(image))
        hexes = "".join(f"{b:02X}" for b in packed)
        entries = "".join(
            f"{i} {hexes[2 * i : 2 * i + 2].lstrip('0') or '0'}" for i in range(len(packed))
        )
        out[disp] = (f"raw{disp}{hexes}", f"Displaying on {verbose[disp]}{entries} \r\n")
    return out
