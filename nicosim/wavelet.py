"""Ricker-wavelet rasteriser: 16 expression parameters -> NICO's boolean LED matrices.

The drawing is NICO's own (``FaceExpression.draw_wavelet``, ``gen_mouth``, ``gen_eyebrowse``
and ``sim_show_face`` of the NICO face software), reproduced pixel for pixel, so that a face
learnt in the simulator lights the same LEDs on the robot:

- Each wavelet (yStretch yS, yOffset yO, xStretch xS, xOffset xO) is sampled once per pixel
  column of an image ``w`` pixels wide and ``h = 8`` tall: ``t_c = linspace(-xS + xO,
  (1 - 1/w) xS + xO, w)``, ``y_c = yS r(t_c) + yO`` with the Ricker curve
  ``r(t) = (1 - 2 pi^2 f^2 t^2) exp(-pi^2 f^2 t^2)``, ``f = 0.2``. The stretch and the offset
  thus choose which part of the curve the panel shows; the stroke always spans its width.
- The points ``(c, (y_c + 1) / 2 h)`` are joined by a one-pixel line exactly as PIL's
  ``ImageDraw.line`` draws it (y points down; coordinates truncated towards zero; Bresenham
  between consecutive points; pixels outside the image dropped).
- Both lips go into one 16 x 8 mouth image; each brow is drawn 8 x 8, the right one with yS and
  yO negated.
- A viewer sees the mouth and the left brow rotated 180 degrees from their drawn images and the
  right brow as drawn (NICO's ``sim_show_face``); :class:`LedFace` holds those views. For equal
  parameters the two brows are mirror images. How the views become the firmware's bitmaps is
  :mod:`nicosim.robot.routing`' business.

Between two consecutive points (one column apart) Bresenham lights a vertical run split
between the two columns: with ``d = |Y_{c+1} - Y_c|`` it lights ``(d - 1) // 2 + 1`` rows in
column ``c`` (starting at ``Y_c``) and the rest, up to the row before ``Y_{c+1}``, in column
``c + 1``. So every column's lit rows are one interval around its own point, and the whole
rasteriser is a few array operations on (codes, wavelets, columns): :func:`rasterize_batch`
does a batch at once in numpy. Both follow NICO's numpy code operation for operation, so every
truncation falls the same way. :func:`rasterize`, one code as a frame needs it, runs the same
arithmetic compiled with numba (numpy's per-call overhead would cost some 100 us), except the
exponential: numpy's vectorised ``exp`` and the C library's differ in the last bit for about one
argument in twenty, so the compiled path calls numpy's. The tests compare both paths with PIL's
own drawing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numba
import numpy as np
import numpy.typing as npt

from affect.expression.layout import CODE_SIZE, PARAMS, WAVELETS, validate_code, wavelet_slice
from affect.types import BoolArray, Float64Array

__all__ = [
    "BROW_SHAPE",
    "FREQ",
    "MOUTH_SHAPE",
    "PANELS",
    "LedFace",
    "draw_wavelets",
    "rasterize",
    "rasterize_batch",
    "rasterize_valid",
    "ricker",
]

FREQ: Final = 0.2
BROW_SHAPE: Final = (8, 8)
MOUTH_SHAPE: Final = (8, 16)
PANELS: Final = ("left_brow", "right_brow", "mouth")

# NICO's constants, computed in its order (Python floats, left to right).
_A: Final = 2.0 * (np.pi**2) * (FREQ**2)
_B: Final = -(np.pi**2) * (FREQ**2)


def ricker(t: npt.ArrayLike) -> Float64Array:
    """The Ricker ("Mexican hat") curve r(t) = (1 - 2 pi^2 f^2 t^2) exp(-pi^2 f^2 t^2), f = 0.2.

    Evaluated as NICO's face software evaluates it, operation for operation.
    """
    t2 = np.square(np.asarray(t, dtype=np.float64))
    return (1.0 - _A * t2) * np.exp(_B * t2)


@dataclass(frozen=True, eq=False)
class LedFace:
    """The three LED matrices of NICO's face as a viewer sees them (boolean, row 0 at the top)."""

    left_brow: BoolArray
    """8 x 8, the robot's left brow (on the viewer's right)."""
    right_brow: BoolArray
    """8 x 8, the robot's right brow; for equal parameters the mirror image of the left one."""
    mouth: BoolArray
    """8 x 16, both lips."""

    def panels(self) -> dict[str, BoolArray]:
        """The matrices by panel name (see :data:`PANELS`)."""
        return {"left_brow": self.left_brow, "right_brow": self.right_brow, "mouth": self.mouth}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, LedFace):
            return NotImplemented
        return all(np.array_equal(a, b) for a, b in zip(self.arrays(), other.arrays(), strict=True))

    def __hash__(self) -> int:
        return hash(b"".join(np.packbits(a).tobytes() for a in self.arrays()))

    def arrays(self) -> tuple[BoolArray, BoolArray, BoolArray]:
        """(left_brow, right_brow, mouth)."""
        return (self.left_brow, self.right_brow, self.mouth)

    def to_text(self) -> str:
        """The matrices as text, ``#`` for a lit LED and ``.`` for an unlit one."""
        blocks = []
        for name, m in self.panels().items():
            rows = ["".join("#" if v else "." for v in row) for row in m]
            blocks.append(f"{name}:\n" + "\n".join(rows))
        return "\n".join(blocks)


def _points(params: Float64Array, width: int, height: int) -> npt.NDArray[np.int64]:
    """Integer pixel rows of the ``width`` sample points of each wavelet: (..., 4) -> (..., w).

    ``np.linspace``'s own arithmetic (start + i * step, the last point exactly ``stop``), then
    NICO's mapping ``(y + 1) / 2 h``, then PIL's truncation towards zero.
    """
    ys, yo, xs, xo = (params[..., i, None] for i in range(len(PARAMS)))
    start = -1.0 * xs + xo
    stop = (1.0 - 1.0 / width) * xs + xo
    t = np.arange(width, dtype=np.float64) * ((stop - start) / (width - 1)) + start
    t[..., -1:] = stop
    y = ricker(t) * ys + yo
    return np.trunc((y + 1.0) / 2.0 * height).astype(np.int64)


def _lit(points: npt.NDArray[np.int64], height: int) -> BoolArray:
    """PIL's one-pixel polyline through (c, points[..., c]): (..., w) -> (..., height, w)."""
    d = np.diff(points, axis=-1)
    step, run = np.sign(d), np.abs(d)
    first = np.maximum(run - 1, 0) // 2  # rows after Y_c that column c gets of its segment
    lo, hi = points.copy(), points.copy()
    near = points[..., :-1] + step * first  # segment c's end in column c
    lo[..., :-1] = np.minimum(lo[..., :-1], near)
    hi[..., :-1] = np.maximum(hi[..., :-1], near)
    far = points[..., 1:] - step * np.maximum(run - first - 1, 0)  # its start in column c + 1
    lo[..., 1:] = np.minimum(lo[..., 1:], far)
    hi[..., 1:] = np.maximum(hi[..., 1:], far)
    rows = np.arange(height)[:, None]
    return (lo[..., None, :] <= rows) & (rows <= hi[..., None, :])


def draw_wavelets(params: npt.ArrayLike, width: int, height: int = 8) -> BoolArray:
    """NICO's ``draw_wavelet``: each wavelet drawn into its own image, y pointing down.

    Args:
        params: (..., 4) wavelets as (yStretch, yOffset, xStretch, xOffset).
        width: image width in pixels (16 for the mouth, 8 for a brow); one sample per column.
        height: image height in pixels.

    Returns:
        (..., height, width) booleans, row 0 at the top of the drawn image.
    """
    p = np.asarray(params, dtype=np.float64)
    if p.shape[-1:] != (len(PARAMS),) or width < 2 or height < 1:
        raise ValueError(f"wavelets must have shape (..., 4) and width >= 2, got {p.shape}")
    return _lit(_points(p, width, height), height)


def _faces(params: Float64Array) -> tuple[BoolArray, BoolArray, BoolArray]:
    """(N, 4, 4) wavelet parameters -> the viewer's (left, right, mouth) matrices."""
    brows = params[:, :2].copy()
    brows[:, 1, :2] *= -1.0  # NICO draws the right brow with yStretch and yOffset negated
    brow = _lit(_points(brows, BROW_SHAPE[1], BROW_SHAPE[0]), BROW_SHAPE[0])
    lips = _lit(_points(params[:, 2:], MOUTH_SHAPE[1], MOUTH_SHAPE[0]), MOUTH_SHAPE[0])
    mouth = lips[:, 0] | lips[:, 1]
    # The viewer sees the mouth and the left brow turned half round, the right brow as drawn.
    return brow[:, 0, ::-1, ::-1], brow[:, 1], mouth[:, ::-1, ::-1]


def _params(arr: npt.NDArray[np.floating]) -> Float64Array:
    return np.stack([arr[..., wavelet_slice(w)] for w in WAVELETS], axis=-2).astype(np.float64)


def rasterize_batch(codes: npt.ArrayLike, *, clip: bool = False) -> tuple[BoolArray, ...]:
    """Rasterise N codes at once.

    Args:
        codes: (N, 16) expression codes in [-1, 1].
        clip: clip values outside [-1, 1] instead of raising.

    Returns:
        (left_brow (N, 8, 8), right_brow (N, 8, 8), mouth (N, 8, 16)) boolean arrays, as a
        viewer sees them.

    Raises:
        ValueError: wrong shape, non-finite values or (without ``clip``) values outside [-1, 1].
    """
    arr = np.asarray(codes, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != CODE_SIZE:
        raise ValueError(f"expression codes must have shape (N, {CODE_SIZE}), got {arr.shape}")
    if not np.isfinite(arr).all():
        row = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        validate_code(arr[row], what=f"expression code #{row}")
    if not clip and (np.abs(arr) > 1.0 + 1e-6).any():
        row = int(np.flatnonzero((np.abs(arr) > 1.0 + 1e-6).any(axis=1))[0])
        validate_code(arr[row], what=f"expression code #{row}")
    # Clipped (asked for, or within the tolerance) to the float32 numbers the head shows.
    left, right, mouth = _faces(_params(np.clip(arr, -1.0, 1.0).astype(np.float32)))
    return (np.ascontiguousarray(left), np.ascontiguousarray(right), np.ascontiguousarray(mouth))


def rasterize(code: npt.ArrayLike, *, clip: bool = False) -> LedFace:
    """Rasterise one 16-parameter expression code into NICO's LED matrices.

    Raises:
        ValueError: wrong length, NaN or infinite values, or (without ``clip``) values outside
            [-1, 1]; the message names the parameter.
    """
    return rasterize_valid(validate_code(code, clip=clip))


_WIDTHS: Final = np.array([BROW_SHAPE[1], BROW_SHAPE[1], MOUTH_SHAPE[1], MOUTH_SHAPE[1]])


@numba.njit(cache=True)
def _exp_args(
    code: npt.NDArray[np.float32], t: Float64Array, arg: Float64Array
) -> None:  # pragma: no cover - compiled; checked against the numpy path in the tests
    """The sample points ``t`` of the four wavelets and the exponent ``B t^2`` (compiled).

    Row w of ``t`` holds wavelet w's samples, in the columns its image has (8 or 16).
    """
    for w in range(4):
        width = _WIDTHS[w]
        xs, xo = np.float64(code[4 * w + 2]), np.float64(code[4 * w + 3])
        start = -1.0 * xs + xo
        stop = (1.0 - 1.0 / width) * xs + xo
        step = (stop - start) / (width - 1)
        for c in range(width):
            t[w, c] = c * step + start
        t[w, width - 1] = stop
        for c in range(t.shape[1]):
            arg[w, c] = _B * (t[w, c] * t[w, c]) if c < width else 0.0


@numba.njit(cache=True)
def _draw_one(
    code: npt.NDArray[np.float32],
    t: Float64Array,
    e: Float64Array,
    left: BoolArray,
    right: BoolArray,
    mouth: BoolArray,
) -> None:  # pragma: no cover - compiled; checked against the numpy path in the tests
    """Draw one code from its samples ``t`` and ``e = exp(B t^2)`` into the viewer's matrices."""
    height = MOUTH_SHAPE[0]
    left[:] = False
    right[:] = False
    mouth[:] = False
    points = np.empty(t.shape[1], dtype=np.int64)
    for w in range(4):
        width = _WIDTHS[w]
        ys, yo = np.float64(code[4 * w]), np.float64(code[4 * w + 1])
        if w == 1:  # NICO draws the right brow with yStretch and yOffset negated
            ys, yo = -ys, -yo
        for c in range(width):
            t2 = t[w, c] * t[w, c]
            y = (1.0 - _A * t2) * e[w, c] * ys + yo
            points[c] = np.int64(np.trunc((y + 1.0) / 2.0 * height))
        for c in range(width):
            lo = hi = points[c]
            if c + 1 < width:  # segment c's share of column c
                d = points[c + 1] - points[c]
                s = 1 if d > 0 else (-1 if d < 0 else 0)
                near = points[c] + s * (max(abs(d) - 1, 0) // 2)
                lo, hi = min(lo, near), max(hi, near)
            if c > 0:  # segment c - 1's share of column c
                d = points[c] - points[c - 1]
                s = 1 if d > 0 else (-1 if d < 0 else 0)
                far = points[c] - s * max(abs(d) - max(abs(d) - 1, 0) // 2 - 1, 0)
                lo, hi = min(lo, far), max(hi, far)
            for r in range(max(lo, 0), min(hi, height - 1) + 1):
                # The viewer sees the mouth and the left brow half turned, the right as drawn.
                if w == 0:
                    left[height - 1 - r, width - 1 - c] = True
                elif w == 1:
                    right[r, c] = True
                else:
                    mouth[height - 1 - r, width - 1 - c] = True


def rasterize_valid(code: npt.NDArray[np.float32]) -> LedFace:
    """:func:`rasterize` for a code that :func:`validate_code` already returned (no checks)."""
    t = np.empty((4, MOUTH_SHAPE[1]))
    arg = np.empty_like(t)
    _exp_args(code, t, arg)
    left, right = np.empty(BROW_SHAPE, np.bool_), np.empty(BROW_SHAPE, np.bool_)
    mouth = np.empty(MOUTH_SHAPE, np.bool_)
    _draw_one(code, t, np.exp(arg), left, right, mouth)
    return LedFace(left_brow=left, right_brow=right, mouth=mouth)
