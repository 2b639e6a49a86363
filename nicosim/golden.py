"""Reference renders of the face for regression tests: write them, compare against them.

``renders/`` holds, for each gallery expression (the five presets and the mixed ones), the
front camera at :data:`SIZE` as PNG and its LED matrices as text, and the views of
:data:`EXTRA_VIEWS` (what the robot's left eye sees of the lab in front of it). LED matrices
must match exactly; images may differ by a small pixel RMS, since software rasterisers
differ a little between Mesa versions. Regenerate with ``nicosim golden --update`` after an
intended change of the model or the rasteriser, and look at the new images before committing.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from nicosim.errors import InvalidInput

__all__ = [
    "EXTRA_VIEWS",
    "RMS_TOLERANCE",
    "SIZE",
    "Comparison",
    "compare",
    "reference_names",
    "write_references",
]

SIZE = (320, 240)
CAMERA = "front"
EXTRA_VIEWS: dict[str, tuple[str, str]] = {"left_eye_room": ("happiness", "left_eye")}
"""Reference stem -> (gallery expression, camera) of the references beyond the front views."""
RMS_TOLERANCE = 1.5
"""Largest pixel RMS (0-255 scale, all channels) between a render and its reference."""


def reference_names() -> tuple[str, ...]:
    """File stems of the references: one per gallery expression, then the extra views."""
    return tuple(stem for stem, _, _ in _cases())


def _cases() -> list[tuple[str, npt.NDArray[np.float32], str]]:
    """(stem, code, camera) of every reference."""
    from nicosim.demo import gallery_codes

    codes = gallery_codes()
    cases = [(n.replace("+", "_"), code, CAMERA) for n, code in codes.items()]
    cases += [(stem, codes[name], camera) for stem, (name, camera) in EXTRA_VIEWS.items()]
    return cases


def _read_png(path: Path) -> npt.NDArray[np.uint8]:
    import cv2

    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise InvalidInput(f"cannot read reference image {path}")
    return np.ascontiguousarray(bgr[:, :, ::-1])


@dataclass(frozen=True)
class Comparison:
    """One expression rendered now against its reference."""

    name: str
    leds_equal: bool
    rms: float
    expected: npt.NDArray[np.uint8]
    actual: npt.NDArray[np.uint8]

    @property
    def ok(self) -> bool:
        """LEDs identical and the image within :data:`RMS_TOLERANCE`."""
        return self.leds_equal and self.rms <= RMS_TOLERANCE

    def side_by_side(self) -> npt.NDArray[np.uint8]:
        """Expected | actual | amplified absolute difference, as one RGB image."""
        diff = np.abs(self.expected.astype(np.int16) - self.actual.astype(np.int16))
        diff = np.clip(diff * 8, 0, 255).astype(np.uint8)
        return np.concatenate([self.expected, self.actual, diff], axis=1)


def rms(a: npt.NDArray[np.uint8], b: npt.NDArray[np.uint8]) -> float:
    """Root mean square difference of two images of one shape (inf if shapes differ)."""
    if a.shape != b.shape:
        return float("inf")
    return float(np.sqrt(np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)))


def compare(folder: Path) -> list[Comparison]:
    """Render every reference view and compare it with the references in ``folder``."""
    from nicosim.head import NicoHead

    results = []
    with NicoHead() as head:
        for stem, code, camera in _cases():
            png, txt = folder / f"{stem}.png", folder / f"{stem}_leds.txt"
            if not png.is_file() or not txt.is_file():
                raise InvalidInput(
                    f"missing reference {png} or {txt}; run `nicosim golden --update`"
                )
            head.set_expression(code)
            actual = head.render(camera, *SIZE)
            expected = _read_png(png)
            leds_equal = head.leds.to_text() + "\n" == txt.read_text()
            results.append(Comparison(stem, leds_equal, rms(expected, actual), expected, actual))
    return results


def write_references(folder: Path) -> list[Path]:
    """Render and write every reference (PNG and LED text) into ``folder``."""
    from affect.io import atomic_write
    from nicosim.head import NicoHead
    from nicosim.render import write_png

    folder.mkdir(parents=True, exist_ok=True)
    written = []
    with NicoHead() as head:
        for stem, code, camera in _cases():
            head.set_expression(code)
            written.append(write_png(folder / f"{stem}.png", head.render(camera, *SIZE)))
            with atomic_write(folder / f"{stem}_leds.txt", "w") as fh:
                fh.write(head.leds.to_text() + "\n")
            written.append(folder / f"{stem}_leds.txt")
    return written
