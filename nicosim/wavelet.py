"""Ricker-wavelet rasteriser: 16 expression parameters -> NICO's boolean LED matrices.

Geometry (the NICO face generator of 2018, as DESIGN.md gives it): the Ricker curve
``r(t) = (1 - 2 pi^2 f^2 t^2) exp(-pi^2 f^2 t^2)`` with ``f = 0.2`` is sampled over
``t in [-1, 1)`` for the lips and ``t in [-2, 2)`` for the brows; the stroke passes through
``(xStretch t + xOffset, yStretch r(t) + yOffset)``; each matrix shows the square
``[-1.1, 1.1] x [-1.1, 1.1]`` of that plane, y up, row 0 at the top, column 0 at the viewer's
left. The right brow is the mirror image of its parameters about the face's midline, so equal
parameters give a symmetric face.

Rasterisation is exact and analytic, column by column: within one LED column the stroke covers
the y-range the curve spans over that column's x-interval (the curve's end points there, plus
its extrema at ``t = 0`` and ``t = +-sqrt(3/2) / (pi f)`` when inside), widened by half the
stroke thickness (lips 1.2 LED rows, brows 0.6). A LED is lit when its centre lies in that
band; where a thin band passes between two centres, the LED nearest the band's middle is lit,
so a stroke never has gaps. :func:`rasterize_batch` is vectorised over codes, columns and rows
(a batch costs a few dozen numpy calls); :func:`rasterize`, one code as a frame needs it, runs
the same arithmetic compiled with numba, so it does not pay numpy's per-call overhead fifty
times over. The tests check that the two agree exactly.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Final

import numba
import numpy as np
import numpy.typing as npt

from affect.expression.layout import CODE_SIZE, PARAMS, WAVELETS, validate_code, wavelet_slice
from affect.types import BoolArray

__all__ = [
    "BROW_SHAPE",
    "MOUTH_SHAPE",
    "PANELS",
    "LedFace",
    "rasterize",
    "rasterize_batch",
    "rasterize_valid",
    "ricker",
]

FREQ: Final = 0.2
VIEW: Final = 1.1
"""Half-width of the square of the wavelet plane that a matrix shows."""
BROW_SHAPE: Final = (8, 8)
MOUTH_SHAPE: Final = (8, 16)
PANELS: Final = ("left_brow", "right_brow", "mouth")
LIP_THICKNESS: Final = 1.2
BROW_THICKNESS: Final = 0.6
_T_EXTREMA: Final = float(np.sqrt(1.5) / (np.pi * FREQ))  # minima of r(t), about +-1.95


def ricker(t: npt.ArrayLike, freq: float = FREQ) -> npt.NDArray[np.float64]:
    """The Ricker ("Mexican hat") curve r(t) = (1 - 2 a) exp(-a), a = (pi f t)^2."""
    a = (np.pi * freq * np.asarray(t, dtype=np.float64)) ** 2
    return (1.0 - 2.0 * a) * np.exp(-a)


@dataclass(frozen=True, eq=False)
class LedFace:
    """The three LED matrices of NICO's face (boolean, row 0 at the top)."""

    left_brow: BoolArray
    """8 x 8, the robot's left brow (on the viewer's right)."""
    right_brow: BoolArray
    """8 x 8, the robot's right brow, drawn mirrored about the face's midline."""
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


def _layout() -> tuple[npt.NDArray[np.float64], ...]:
    """Column edges, t-range and thickness of the four wavelets, padded to 16 columns.

    All four strokes are rasterised in one vectorised pass: the brows' 8 columns are padded
    with 8 empty (zero-width) columns, so one call costs as many numpy operations as one
    wavelet would.
    """
    cols = MOUTH_SHAPE[1]
    brow = np.linspace(-VIEW, VIEW, BROW_SHAPE[1] + 1)
    brow_edges = np.concatenate([brow, np.full(cols - BROW_SHAPE[1], VIEW)])
    lip_edges = np.linspace(-VIEW, VIEW, cols + 1)
    edges = np.stack([brow_edges, brow_edges, lip_edges, lip_edges])
    t_max = np.array([2.0, 2.0, 1.0, 1.0])[:, None]
    thickness = np.array([BROW_THICKNESS, BROW_THICKNESS, LIP_THICKNESS, LIP_THICKNESS])[:, None]
    return edges, t_max, thickness


_EDGES, _T_MAX, _THICKNESS = _layout()
_ROW_CENTRES = np.arange(MOUTH_SHAPE[0], dtype=np.float64)[None, :, None] + 0.5
_R_EXT = float(ricker(_T_EXTREMA))  # the curve's minimum, about -0.45


@functools.lru_cache(maxsize=8)
def _tiled(n: int) -> tuple[npt.NDArray[np.float64], ...]:
    """Column edges, t-range and half thickness for n codes (cached: one code is the hot path)."""
    return np.tile(_EDGES, (n, 1)), np.tile(_T_MAX, (n, 1)), np.tile(_THICKNESS, (n, 1)) / 2.0


def _strokes(params: npt.NDArray[np.float64]) -> BoolArray:
    """Rasterise the four wavelets of N codes: params (N, 4, 4) -> (N, 4, 8, 16) booleans."""
    n = params.shape[0]
    p = params.reshape(n * 4, 4)
    ys, yo, xs, xo = (p[:, i, None] for i in range(len(PARAMS)))
    edges, t_max, half = _tiled(n)
    # t-interval of each column's x-interval; a vertical stroke (xStretch = 0) fills the column
    # that contains its x-offset over the whole t-range.
    flat = np.abs(xs) < 1e-9
    te = (edges - xo) / np.where(flat, 1.0, xs)
    t_lo = np.clip(np.minimum(te[:, :-1], te[:, 1:]), -t_max, t_max)
    t_hi = np.clip(np.maximum(te[:, :-1], te[:, 1:]), -t_max, t_max)
    inside = (edges[:, :-1] <= xo) & (xo < edges[:, 1:])
    t_lo = np.where(flat, -t_max, t_lo)
    t_hi = np.where(flat, t_max, t_hi)
    present = np.where(flat, inside, t_hi > t_lo)
    # Range of r over [t_lo, t_hi]: end points plus the extrema that fall inside.
    r_lo, r_hi = ricker(t_lo), ricker(t_hi)
    r_min = np.minimum(r_lo, r_hi)
    r_max = np.where((t_lo <= 0.0) & (t_hi >= 0.0), 1.0, np.maximum(r_lo, r_hi))
    has_min = ((t_lo <= _T_EXTREMA) & (t_hi >= _T_EXTREMA)) | (
        (t_lo <= -_T_EXTREMA) & (t_hi >= -_T_EXTREMA)
    )
    r_min = np.where(has_min, _R_EXT, r_min)
    y_a, y_b = ys * r_min + yo, ys * r_max + yo
    # Band in row coordinates (0 at the top edge, row i's centre at i + 0.5).
    row_h = 2.0 * VIEW / MOUTH_SHAPE[0]
    v_lo = (VIEW - np.maximum(y_a, y_b)) / row_h - half
    v_hi = (VIEW - np.minimum(y_a, y_b)) / row_h + half
    lit = (v_lo[:, None, :] <= _ROW_CENTRES) & (_ROW_CENTRES <= v_hi[:, None, :])
    nearest = np.floor((v_lo + v_hi) / 2.0)[:, None, :] == _ROW_CENTRES - 0.5
    lit |= nearest & ~lit.any(axis=1, keepdims=True)
    lit &= present[:, None, :]
    return lit.reshape(n, 4, MOUTH_SHAPE[0], MOUTH_SHAPE[1])


@numba.njit(cache=True)
def _strokes_one(
    params: npt.NDArray[np.float64],
    edges: npt.NDArray[np.float64],
    t_max: npt.NDArray[np.float64],
    half: npt.NDArray[np.float64],
    out: npt.NDArray[np.bool_],
) -> None:  # pragma: no cover - compiled; checked against _strokes in the tests
    """:func:`_strokes` for one code, compiled: the same arithmetic, column by column.

    One code per frame is the hot path of rendering and of the tasks, where the vectorised
    version pays numpy's per-call overhead some fifty times for 48 columns.
    """
    rows, cols = out.shape[1], out.shape[2]
    row_h = 2.0 * VIEW / rows
    for w in range(4):
        ys, yo, xs, xo = params[w, 0], params[w, 1], params[w, 2], params[w, 3]
        tm = t_max[w, 0]
        flat = abs(xs) < 1e-9
        for c in range(cols):
            e0, e1 = edges[w, c], edges[w, c + 1]
            if flat:
                t_lo, t_hi = -tm, tm
                present = e0 <= xo and xo < e1
            else:
                a, b = (e0 - xo) / xs, (e1 - xo) / xs
                t_lo = min(max(min(a, b), -tm), tm)
                t_hi = min(max(max(a, b), -tm), tm)
                present = t_hi > t_lo
            for r in range(rows):
                out[w, r, c] = False
            if not present:
                continue
            k_lo, k_hi = (np.pi * FREQ * t_lo) ** 2, (np.pi * FREQ * t_hi) ** 2
            r_lo, r_hi = (1.0 - 2.0 * k_lo) * np.exp(-k_lo), (1.0 - 2.0 * k_hi) * np.exp(-k_hi)
            r_min = min(r_lo, r_hi)
            r_max = 1.0 if (t_lo <= 0.0 and t_hi >= 0.0) else max(r_lo, r_hi)
            if (t_lo <= _T_EXTREMA and t_hi >= _T_EXTREMA) or (
                t_lo <= -_T_EXTREMA and t_hi >= -_T_EXTREMA
            ):
                r_min = _R_EXT
            y_a, y_b = ys * r_min + yo, ys * r_max + yo
            v_lo = (VIEW - max(y_a, y_b)) / row_h - half[w, 0]
            v_hi = (VIEW - min(y_a, y_b)) / row_h + half[w, 0]
            lit_any = False
            for r in range(rows):
                if v_lo <= r + 0.5 <= v_hi:
                    out[w, r, c] = True
                    lit_any = True
            if not lit_any:
                mid = np.floor((v_lo + v_hi) / 2.0)
                if 0.0 <= mid < rows:
                    out[w, int(mid), c] = True


def rasterize_batch(codes: npt.ArrayLike, *, clip: bool = False) -> tuple[BoolArray, ...]:
    """Rasterise N codes at once.

    Args:
        codes: (N, 16) expression codes in [-1, 1].
        clip: clip values outside [-1, 1] instead of raising.

    Returns:
        (left_brow (N, 8, 8), right_brow (N, 8, 8), mouth (N, 8, 16)) boolean arrays.

    Raises:
        ValueError: wrong shape, non-finite values or (without ``clip``) values outside [-1, 1].
    """
    arr = np.asarray(codes, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != CODE_SIZE:
        raise ValueError(f"expression codes must have shape (N, {CODE_SIZE}), got {arr.shape}")
    if not np.isfinite(arr).all():
        row = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
        validate_code(arr[row], what=f"expression code #{row}")
    if clip:
        arr = np.clip(arr, -1.0, 1.0)
    elif (np.abs(arr) > 1.0 + 1e-6).any():
        row = int(np.flatnonzero((np.abs(arr) > 1.0 + 1e-6).any(axis=1))[0])
        validate_code(arr[row], what=f"expression code #{row}")
    params = np.stack([arr[:, wavelet_slice(w)] for w in WAVELETS], axis=1)
    lit = _strokes(params)
    brows = BROW_SHAPE[1]
    # The right brow is drawn mirrored about the face's midline.
    return lit[:, 0, :, :brows], lit[:, 1, :, brows - 1 :: -1], lit[:, 2] | lit[:, 3]


def rasterize(code: npt.ArrayLike, *, clip: bool = False) -> LedFace:
    """Rasterise one 16-parameter expression code into NICO's LED matrices.

    Raises:
        ValueError: wrong length, NaN or infinite values, or (without ``clip``) values outside
            [-1, 1]; the message names the parameter.
    """
    return rasterize_valid(validate_code(code, clip=clip))


def rasterize_valid(code: npt.NDArray[np.float32]) -> LedFace:
    """:func:`rasterize` for a code that :func:`validate_code` already returned (no checks)."""
    arr = code.astype(np.float64)
    lit = np.empty((len(WAVELETS), *MOUTH_SHAPE), dtype=np.bool_)
    edges, t_max, half = _tiled(1)
    _strokes_one(arr.reshape(len(WAVELETS), len(PARAMS)), edges, t_max, half, lit)
    brows = BROW_SHAPE[1]
    return LedFace(
        left_brow=np.ascontiguousarray(lit[0, :, :brows]),
        right_brow=np.ascontiguousarray(lit[1, :, brows - 1 :: -1]),
        mouth=lit[2] | lit[3],
    )
