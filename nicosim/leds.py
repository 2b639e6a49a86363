"""Texture of NICO's LED panels and its life in a MuJoCo model.

The three panels share one RGB texture atlas (``face_leds`` in nico_head.xml): the left and
right brows side by side in the top half, the mouth in the bottom half. Each LED is a tile of
:data:`TEXELS` x :data:`TEXELS` texels: a lit LED is a bright red dot with a soft glow, an unlit
one a faint dot barely darker than the face (as on the real face, where the LEDs shine
through a white mask).

Changing LEDs must cost little next to a frame. ``mjr_uploadTexture`` re-specifies the whole
texture and rebuilds every mipmap level (about 0.5 ms on llvmpipe), so a change is uploaded
with ``glTexSubImage2D`` for just the rows of the panels that changed. Each context's copy of
the atlas is re-specified once as RGBA8 (MuJoCo allocates RGB textures, which llvmpipe
converts on every update and on the next draw, several times the cost of the upload itself),
and it is sampled without mipmaps (bilinear): regenerating them would cost three times the
upload, and the soft LED dots, 8 texels wide, stay clean when drawn down to half size.
"""

from __future__ import annotations

from functools import cache
from typing import Final

import mujoco
import numpy as np
import numpy.typing as npt

from nicosim.wavelet import BROW_SHAPE, MOUTH_SHAPE, LedFace

__all__ = ["ATLAS_SHAPE", "PANEL_ORIGIN", "TEXELS", "LedTextures", "panel_image"]

TEXELS: Final = 8
"""Texels per LED along each side."""
ATLAS_SHAPE: Final = (TEXELS * (BROW_SHAPE[0] + MOUTH_SHAPE[0]), TEXELS * MOUTH_SHAPE[1])
PANEL_ORIGIN: Final = {
    "left_brow": (0, 0),
    "right_brow": (0, TEXELS * BROW_SHAPE[1]),
    "mouth": (TEXELS * BROW_SHAPE[0], 0),
}
"""(row, column) texel of each panel's top-left corner in the atlas."""

LIT_RGB = np.array([255, 36, 24], dtype=np.float64)
UNLIT_RGB = np.array([226, 218, 216], dtype=np.float64)
BACKGROUND_RGB = np.array([255, 255, 255], dtype=np.float64)
"""The face mask's colour (white: its emissive material saturates)."""

UInt8Image = npt.NDArray[np.uint8]


@cache
def _tiles() -> UInt8Image:
    """(2, TEXELS, TEXELS, 3): the unlit and the lit LED tile."""
    c = (np.arange(TEXELS) + 0.5) / TEXELS - 0.5
    r = np.hypot(c[:, None], c[None, :]) * 2.0  # 0 at the centre, 1 at the tile's edge midpoint
    core = np.clip((0.66 - r) / 0.16, 0.0, 1.0)[..., None]
    glow = (np.clip(1.0 - r, 0.0, 1.0) ** 1.5 * 0.7)[..., None]
    w = np.maximum(core, glow)
    lit = w * LIT_RGB + (1.0 - w) * BACKGROUND_RGB
    lit = core * np.minimum(255.0, lit + np.array([0.0, 40.0, 30.0])) + (1.0 - core) * lit
    faint = np.clip((0.55 - r) / 0.2, 0.0, 1.0)[..., None]
    unlit = faint * UNLIT_RGB + (1.0 - faint) * BACKGROUND_RGB
    tiles = np.round(np.stack([unlit, lit])).astype(np.uint8)
    tiles.setflags(write=False)
    return tiles


def _fill(out: UInt8Image, matrix: npt.NDArray[np.bool_]) -> None:
    """Write the LED tiles of ``matrix`` into ``out`` (rows*TEXELS, cols*TEXELS, 3), in place.

    Splitting ``out``'s axes into (LED, texel) pairs is a view (``copy=False`` raises if it
    were not), so the tiles go straight into place: one gather, one strided copy.
    """
    rows, cols = matrix.shape
    blocks = out.reshape(rows, TEXELS, cols, TEXELS, 3, copy=False)
    blocks[...] = _tiles()[matrix.astype(np.intp)].transpose(0, 2, 1, 3, 4)


def panel_image(matrix: npt.NDArray[np.bool_]) -> UInt8Image:
    """Texture image (rows*TEXELS, cols*TEXELS, 3) of one LED matrix, row 0 at the top."""
    m = np.asarray(matrix, dtype=bool)
    image = np.empty((m.shape[0] * TEXELS, m.shape[1] * TEXELS, 3), dtype=np.uint8)
    _fill(image, m)
    return image


class LedTextures:
    """The LED atlas of one MuJoCo model: written to ``tex_data``, uploaded on demand.

    Args:
        model: a model with the RGB texture ``texture`` of :data:`ATLAS_SHAPE`.
        texture: name of the atlas texture.
    """

    def __init__(self, model: mujoco.MjModel, texture: str = "face_leds") -> None:
        tex = model.texture(texture)
        h, w, c = int(tex.height[0]), int(tex.width[0]), int(tex.nchannel[0])
        if (h, w) != ATLAS_SHAPE or c != 3:
            raise ValueError(
                f"texture {texture!r} is {w}x{h}x{c}, expected "
                f"{ATLAS_SHAPE[1]}x{ATLAS_SHAPE[0]}x3 (RGB)"
            )
        self._model = model
        self.tex_id = int(tex.id)
        adr = int(tex.adr[0])
        self._atlas = model.tex_data[adr : adr + h * w * c].reshape(h, w, c)  # a view
        self._matrices: dict[str, npt.NDArray[np.bool_]] = {}
        self._changed_at: dict[str, int] = dict.fromkeys(PANEL_ORIGIN, 0)
        self.version = 0

    def write(self, face: LedFace) -> bool:
        """Write the panels whose LEDs differ from what the atlas holds; True if any did."""
        panels = face.panels()
        changed = [
            p
            for p, m in panels.items()
            if p not in self._matrices or not np.array_equal(self._matrices[p], m)
        ]
        if not changed:
            return False
        self.version += 1
        for panel in changed:
            matrix = panels[panel]
            rows, cols = matrix.shape
            r0, c0 = PANEL_ORIGIN[panel]
            _fill(self._atlas[r0 : r0 + rows * TEXELS, c0 : c0 + cols * TEXELS], matrix)
            self._matrices[panel] = matrix.copy()
            self._changed_at[panel] = self.version
        return True

    def _region(self, since: int) -> tuple[int, int] | None:
        """Rows [top, bottom) of the atlas holding every panel changed after ``since``."""
        rows = [
            (PANEL_ORIGIN[p][0], PANEL_ORIGIN[p][0] + TEXELS * m.shape[0])
            for p, m in self._matrices.items()
            if self._changed_at[p] > since
        ]
        if not rows:
            return None
        return min(r[0] for r in rows), max(r[1] for r in rows)

    def prepare(self, context: mujoco.MjrContext) -> None:
        """Give a new context its own RGBA8 copy of the atlas, sampled without mipmaps (needs
        its GL context current), so that updates are cheap and every context shows it alike."""
        _respecify(int(context.texture[self.tex_id]), self._atlas)

    def upload(self, context: mujoco.MjrContext, since: int = -1) -> None:
        """Upload what changed after version ``since``; needs ``context``'s GL context current.

        A context that never saw the atlas (``since < 0``) gets a full upload.
        """
        if since < 0:
            self.prepare(context)
            return
        region = self._region(since)
        if region is None:
            return
        top, bottom = region
        _sub_upload(int(context.texture[self.tex_id]), self._atlas, top, bottom)


def _respecify(gl_name: int, atlas: UInt8Image) -> None:
    from OpenGL import GL

    GL.glBindTexture(GL.GL_TEXTURE_2D, gl_name)
    GL.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
    h, w = atlas.shape[:2]
    GL.glTexImage2D(
        GL.GL_TEXTURE_2D,
        0,
        GL.GL_RGBA8,
        w,
        h,
        0,
        GL.GL_RGB,
        GL.GL_UNSIGNED_BYTE,
        np.ascontiguousarray(atlas),
    )
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MIN_FILTER, GL.GL_LINEAR)
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MAX_LEVEL, 0)


def _sub_upload(gl_name: int, atlas: UInt8Image, top: int, bottom: int) -> None:
    import ctypes

    from OpenGL import GL
    from OpenGL.raw.GL.VERSION import GL_1_1

    # Raw entry points (and a pointer): PyOpenGL's checking wrappers cost more than the upload.
    GL_1_1.glBindTexture(GL.GL_TEXTURE_2D, gl_name)
    GL_1_1.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
    rows = np.ascontiguousarray(atlas[top:bottom])
    GL_1_1.glTexSubImage2D(
        GL.GL_TEXTURE_2D,
        0,
        0,
        top,
        atlas.shape[1],
        bottom - top,
        GL.GL_RGB,
        GL.GL_UNSIGNED_BYTE,
        rows.ctypes.data_as(ctypes.c_void_p),
    )
