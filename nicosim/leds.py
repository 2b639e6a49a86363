"""Texture of NICO's LED panels and its life in a MuJoCo model.

The three panels share one RGB texture atlas (``face_leds`` in nico_head.xml), a grid of
16 x 16 LEDs: the left and right brows side by side in the top half, the mouth in the bottom
half. Each LED is a tile of :data:`TEXELS` x :data:`TEXELS` texels: a lit LED is a bright red
dot with a soft glow, an unlit one a faint dot barely darker than the face (as on the real
face, where the LEDs shine through a white mask).

Changing LEDs must cost little next to a frame. ``mjr_uploadTexture`` re-specifies the whole
texture and rebuilds every mipmap level (about 0.5 ms on llvmpipe), so a change is uploaded
with ``glTexSubImage2D`` for just the rows of LEDs that changed. Each context's copy of the
atlas is re-specified once as RGBA8 (MuJoCo allocates RGB textures, which llvmpipe converts on
every update and on the next draw) and sampled without mipmaps (bilinear): regenerating them
would cost three times the upload, and the soft LED dots, 8 texels wide, stay clean when drawn
down to half size. Updates are sent from an RGBA copy of the atlas kept next to ``tex_data``,
so that the driver copies rows instead of converting texels (17 us instead of about 100 for
the whole atlas), through bare ctypes entry points (:func:`bare_gl`). One compiled loop
compares the new LED matrices with the painted ones and writes the tiles of the LEDs that
changed into both images (about 10 us for a random new face, a sixth of numpy's cost).
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from functools import cache
from typing import Any, Final, cast

import mujoco
import numba
import numpy as np
import numpy.typing as npt

from affect.types import UInt8Array
from nicosim.wavelet import BROW_SHAPE, MOUTH_SHAPE, LedFace

__all__ = [
    "ATLAS_SHAPE",
    "GRID_SHAPE",
    "PANEL_ORIGIN",
    "TEXELS",
    "LedTextures",
    "bare_gl",
    "panel_image",
    "respecify",
    "upload_rows",
]

TEXELS: Final = 8
"""Texels per LED along each side."""
GRID_SHAPE: Final = (BROW_SHAPE[0] + MOUTH_SHAPE[0], MOUTH_SHAPE[1])
"""LEDs of the atlas (rows, columns)."""
ATLAS_SHAPE: Final = (TEXELS * GRID_SHAPE[0], TEXELS * GRID_SHAPE[1])
_GRID_ORIGIN: Final = {
    "left_brow": (0, 0),
    "right_brow": (0, BROW_SHAPE[1]),
    "mouth": (BROW_SHAPE[0], 0),
}
PANEL_ORIGIN: Final = {p: (TEXELS * r, TEXELS * c) for p, (r, c) in _GRID_ORIGIN.items()}
"""(row, column) texel of each panel's top-left corner in the atlas."""

LIT_RGB = np.array([255, 36, 24], dtype=np.float64)
UNLIT_RGB = np.array([226, 218, 216], dtype=np.float64)
BACKGROUND_RGB = np.array([255, 255, 255], dtype=np.float64)
"""The face mask's colour (white: its emissive material saturates)."""


@cache
def _tiles() -> UInt8Array:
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


def panel_image(matrix: npt.NDArray[np.bool_]) -> UInt8Array:
    """Texture image (rows*TEXELS, cols*TEXELS, 3) of one LED matrix, row 0 at the top."""
    m = np.asarray(matrix, dtype=bool)
    rows, cols = m.shape
    tiles = _tiles()[m.astype(np.intp)]  # (rows, cols, TEXELS, TEXELS, 3)
    return np.ascontiguousarray(tiles.transpose(0, 2, 1, 3, 4)).reshape(
        rows * TEXELS, cols * TEXELS, 3
    )


@numba.njit(cache=True)
def _paint(
    grid: npt.NDArray[np.uint8],
    matrix: npt.NDArray[np.bool_],
    r0: int,
    c0: int,
    tiles: tuple[UInt8Array, npt.NDArray[np.uint32]],
    rgb: UInt8Array,
    rgba: npt.NDArray[np.uint32],
    span: npt.NDArray[np.int64],
) -> None:  # pragma: no cover - compiled; the tests compare the atlas with panel_image
    """Paint the LEDs of ``matrix`` (its top-left at LED ``r0, c0``) that differ from ``grid``
    into both atlases, record them in ``grid`` and widen ``span`` (first, last + 1 LED row).

    ``rgb`` is the RGB atlas as (rows, 3 * columns) bytes, ``rgba`` the RGBA one as
    (rows, columns) 32-bit texels; ``tiles`` holds both LED tiles in the same two shapes.
    """
    tile_rgb, tile_rgba = tiles
    for i in range(matrix.shape[0]):
        for j in range(matrix.shape[1]):
            v = np.uint8(1) if matrix[i, j] else np.uint8(0)
            gi, gj = r0 + i, c0 + j
            if grid[gi, gj] == v:
                continue
            grid[gi, gj] = v
            span[0] = min(span[0], gi)
            span[1] = max(span[1], gi + 1)
            for y in range(TEXELS):
                row = gi * TEXELS + y
                for k in range(3 * TEXELS):
                    rgb[row, 3 * TEXELS * gj + k] = tile_rgb[v, y, k]
                for k in range(TEXELS):
                    rgba[row, TEXELS * gj + k] = tile_rgba[v, y, k]


@numba.njit(cache=True)
def _paint_face(
    grid: npt.NDArray[np.uint8],
    left: npt.NDArray[np.bool_],
    right: npt.NDArray[np.bool_],
    mouth: npt.NDArray[np.bool_],
    tiles: tuple[UInt8Array, npt.NDArray[np.uint32]],
    rgb: UInt8Array,
    rgba: npt.NDArray[np.uint32],
    span: npt.NDArray[np.int64],
) -> None:  # pragma: no cover - compiled
    """:func:`_paint` for the three panels in one call (one dispatch instead of three)."""
    span[0], span[1] = grid.shape[0], 0
    _paint(grid, left, 0, 0, tiles, rgb, rgba, span)
    _paint(grid, right, 0, left.shape[1], tiles, rgb, rgba, span)
    _paint(grid, mouth, left.shape[0], 0, tiles, rgb, rgba, span)


@cache
def _tile_rows() -> tuple[UInt8Array, npt.NDArray[np.uint32]]:
    """The LED tiles as :func:`_paint` reads them: RGB rows and RGBA texels."""
    tiles = _tiles()
    rgba = np.concatenate([tiles, np.full((*tiles.shape[:3], 1), 255, np.uint8)], axis=3)
    return tiles.reshape(2, TEXELS, 3 * TEXELS), rgba.view(np.uint32)[..., 0]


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
        self.tex_id = int(tex.id)
        adr = int(tex.adr[0])
        self._atlas = model.tex_data[adr : adr + h * w * c].reshape(h, w, c, copy=False)
        self._rgba = np.full((h, w, 4), 255, dtype=np.uint8)
        self._rgba[..., :3] = self._atlas
        self._grid = np.full(GRID_SHAPE, 2, dtype=np.uint8)  # 2: not painted yet
        self._span = np.zeros(2, dtype=np.int64)
        self._tiles = _tile_rows()
        self._rgb_rows = self._atlas.reshape(h, w * c, copy=False)  # views of the two atlases
        self._texels = self._rgba.view(np.uint32)[..., 0]
        self._row_version = np.zeros(GRID_SHAPE[0], dtype=np.int64)
        self._last: tuple[int, int] = (0, ATLAS_SHAPE[0])
        self.version = 0

    def write(self, face: LedFace) -> bool:
        """Write the LEDs that differ from what the atlas holds; True if any did."""
        span = self._span
        _paint_face(self._grid, *face.arrays(), self._tiles, self._rgb_rows, self._texels, span)
        lo, hi = int(span[0]), int(span[1])
        if hi <= lo:
            return False
        self.version += 1
        self._row_version[lo:hi] = self.version
        self._last = (TEXELS * lo, TEXELS * hi)
        return True

    def _region(self, since: int) -> tuple[int, int] | None:
        """Texel rows [top, bottom) of the atlas holding every LED changed after ``since``."""
        if since >= self.version:
            return None
        if since == self.version - 1:
            return self._last
        rows = np.flatnonzero(self._row_version > since)
        return TEXELS * int(rows[0]), TEXELS * (int(rows[-1]) + 1)

    def prepare(self, context: mujoco.MjrContext) -> None:
        """Give a new context its own RGBA8 copy of the atlas, sampled without mipmaps (needs
        its GL context current), so that updates are cheap and every context shows it alike."""
        respecify(int(context.texture[self.tex_id]), self._rgba)

    def upload(self, context: mujoco.MjrContext, since: int = -1) -> None:
        """Upload what changed after version ``since``; needs ``context``'s GL context current.

        A context that never saw the atlas (``since < 0``) gets a full upload.
        """
        if since < 0:
            self.prepare(context)
            return
        region = self._region(since)
        if region is not None:
            upload_rows(int(context.texture[self.tex_id]), self._rgba, *region)


def respecify(gl_name: int, rgba: UInt8Array) -> None:
    """Give GL texture ``gl_name`` (its context current) the RGBA8 image ``rgba``, sampled
    without mipmaps, so that later row uploads are cheap."""
    from OpenGL import GL

    GL.glBindTexture(GL.GL_TEXTURE_2D, gl_name)
    GL.glPixelStorei(GL.GL_UNPACK_ALIGNMENT, 1)
    h, w = rgba.shape[:2]
    # PyOpenGL 4's hints name no numpy array (it takes one, as 3.1 did): cast for mypy.
    pixels = cast(Any, rgba)
    GL.glTexImage2D(
        GL.GL_TEXTURE_2D, 0, GL.GL_RGBA8, w, h, 0, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE, pixels
    )
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MIN_FILTER, GL.GL_LINEAR)
    GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MAX_LEVEL, 0)


_GL_TEXTURE_2D: Final = 0x0DE1
_GL_RGBA: Final = 0x1908
_GL_UNSIGNED_BYTE: Final = 0x1401
_GL_UNPACK_ALIGNMENT: Final = 0x0CF5
_U, _I, _P = ctypes.c_uint, ctypes.c_int, ctypes.c_void_p


@cache
def bare_gl(name: str, *argtypes: type, restype: type | None = None) -> Callable[..., Any]:
    """The bare ctypes entry point ``name`` of the GL (or, for ``egl*``, EGL) library that
    PyOpenGL loaded for the back-end; it acts on the calling thread's current context.

    PyOpenGL's own wrappers check errors and convert arguments: some 10 us a call, more than
    the copies these calls make. Raises AttributeError where the library lacks the name.
    """
    from OpenGL import platform

    lib = getattr(platform.PLATFORM, "EGL" if name.startswith("egl") else "GL")
    return ctypes.CFUNCTYPE(restype, *argtypes)((name, lib))


def upload_rows(gl_name: int, rgba: UInt8Array, top: int, bottom: int) -> None:
    """Upload texel rows [top, bottom) of the C-contiguous RGBA atlas to texture ``gl_name``."""
    bare_gl("glBindTexture", _U, _U)(_GL_TEXTURE_2D, gl_name)
    bare_gl("glPixelStorei", _U, _I)(_GL_UNPACK_ALIGNMENT, 1)
    width = rgba.shape[1]
    address = rgba.ctypes.data + top * width * 4
    sub = bare_gl("glTexSubImage2D", _U, _I, _I, _I, _I, _I, _U, _U, _P)
    sub(_GL_TEXTURE_2D, 0, 0, top, width, bottom - top, _GL_RGBA, _GL_UNSIGNED_BYTE, address)
