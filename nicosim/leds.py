"""Texture images of NICO's LED panels and their life in a MuJoCo model.

Each LED is a tile of :data:`TEXELS` x :data:`TEXELS` texels: a lit LED is a bright red dot with
a soft glow, an unlit one a faint dot, barely darker than the face behind it (as on the real
face, where the LEDs shine through a white mask). Images are composed from two precomputed
full-panel images with one ``np.where``, so a changing face costs microseconds, not a loop.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache

import mujoco
import numpy as np
import numpy.typing as npt

from nicosim.wavelet import LedFace

__all__ = ["LIT_RGB", "TEXELS", "UNLIT_RGB", "LedTextures", "led_tile", "panel_image"]

TEXELS = 16
"""Texels per LED along each side."""
LIT_RGB = np.array([255, 36, 24], dtype=np.float64)
UNLIT_RGB = np.array([214, 204, 202], dtype=np.float64)
BACKGROUND_RGB = np.array([238, 236, 234], dtype=np.float64)

UInt8Image = npt.NDArray[np.uint8]


@cache
def led_tile(lit: bool) -> UInt8Image:
    """One LED's tile (TEXELS x TEXELS x 3): a dot with a soft edge, glowing when lit."""
    c = (np.arange(TEXELS) + 0.5) / TEXELS - 0.5
    r = np.hypot(c[:, None], c[None, :]) * 2.0  # 0 at the centre, 1 at the tile's edge midpoint
    if lit:
        core = np.clip((0.62 - r) / 0.12, 0.0, 1.0)
        glow = np.clip(1.0 - r, 0.0, 1.0) ** 1.5 * 0.75
        w = np.maximum(core, glow)[..., None]
        rgb = w * LIT_RGB + (1.0 - w) * BACKGROUND_RGB
        hot = np.minimum(255.0, rgb + np.array([0.0, 40.0, 30.0]))  # a whiter core
        rgb = np.where(core[..., None] > 0.5, hot, rgb)
    else:
        w = np.clip((0.55 - r) / 0.15, 0.0, 1.0)[..., None]
        rgb = w * UNLIT_RGB + (1.0 - w) * BACKGROUND_RGB
    return np.round(rgb).astype(np.uint8)


@cache
def _full(shape: tuple[int, int], lit: bool) -> UInt8Image:
    tile = led_tile(lit)
    img = np.tile(tile, (shape[0], shape[1], 1))
    img.setflags(write=False)
    return img


def panel_image(matrix: npt.NDArray[np.bool_]) -> UInt8Image:
    """Texture image (rows*TEXELS, cols*TEXELS, 3) of one LED matrix, row 0 at the top."""
    m = np.asarray(matrix, dtype=bool)
    shape = (int(m.shape[0]), int(m.shape[1]))
    mask = np.repeat(np.repeat(m, TEXELS, axis=0), TEXELS, axis=1)[..., None]
    return np.where(mask, _full(shape, True), _full(shape, False))


class LedTextures:
    """The LED textures of one MuJoCo model: written to ``tex_data``, uploaded on demand.

    Args:
        model: a model with one RGB texture per panel, sized rows*TEXELS x cols*TEXELS.
        textures: panel name -> texture name.
    """

    def __init__(self, model: mujoco.MjModel, textures: Mapping[str, str]) -> None:
        self._model = model
        self._slots: dict[str, tuple[int, slice, tuple[int, int, int]]] = {}
        for panel, name in textures.items():
            tex = model.texture(name)
            h, w, c = int(tex.height[0]), int(tex.width[0]), int(tex.nchannel[0])
            if c != 3:
                raise ValueError(f"texture {name!r} must have 3 channels, has {c}")
            adr = int(tex.adr[0])
            self._slots[panel] = (int(tex.id), slice(adr, adr + h * w * c), (h, w, c))
        self._matrices: dict[str, npt.NDArray[np.bool_]] = {}
        self._changed_at: dict[str, int] = dict.fromkeys(self._slots, 0)
        self.version = 0

    def write(self, face: LedFace) -> None:
        """Write the panels whose LEDs differ from what the model holds."""
        changed = False
        for panel, matrix in face.panels().items():
            old = self._matrices.get(panel)
            if old is not None and np.array_equal(old, matrix):
                continue
            _tex_id, span, shape = self._slots[panel]
            img = panel_image(matrix)
            if img.shape != shape:
                raise ValueError(f"panel {panel}: texture is {shape}, LED image is {img.shape}")
            self._model.tex_data[span] = img.reshape(-1)
            self._matrices[panel] = matrix.copy()
            changed = True
            self._changed_at[panel] = self.version + 1
        if changed:
            self.version += 1

    def upload(self, context: mujoco.MjrContext, since: int = -1) -> None:
        """Upload the textures changed after version ``since`` (needs the GL context current)."""
        for panel, (tex_id, _, _) in self._slots.items():
            if self._changed_at[panel] > since:
                mujoco.mjr_uploadTexture(self._model, context, tex_id)
