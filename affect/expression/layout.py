"""The 16-parameter expression code: names, slices, per-wavelet tuples and the NICO presets.

The code is a float32 vector in [-1, 1]: left brow (4), right brow (4), upper lip (4), lower
lip (4); each wavelet is (yStretch, yOffset, xStretch, xOffset). This module owns those
indices; nothing else in the project hard-codes them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from affect.emotions import EMOTIONS, parse_emotion
from affect.errors import InvalidInput
from affect.types import FloatArray

__all__ = [
    "CODE_SIZE",
    "PARAMS",
    "PARAM_NAMES",
    "PRESETS",
    "WAVELETS",
    "Wavelet",
    "from_wavelets",
    "preset",
    "to_wavelets",
    "validate_code",
    "wavelet_slice",
]


WAVELETS: Final[tuple[str, ...]] = ("left_brow", "right_brow", "upper_lip", "lower_lip")
"""Wavelets in code order."""

PARAMS: Final[tuple[str, ...]] = ("y_stretch", "y_offset", "x_stretch", "x_offset")
"""Parameters of one wavelet, in code order."""

CODE_SIZE: Final[int] = len(WAVELETS) * len(PARAMS)

PARAM_NAMES: Final[tuple[str, ...]] = tuple(f"{w}.{p}" for w in WAVELETS for p in PARAMS)
"""Name of every entry of the code, e.g. ``"upper_lip.y_stretch"``."""


@dataclass(frozen=True)
class Wavelet:
    """One Ricker wavelet: the curve through (xStretch t + xOffset, yStretch r(t) + yOffset)."""

    y_stretch: float
    y_offset: float
    x_stretch: float
    x_offset: float

    def as_tuple(self) -> tuple[float, float, float, float]:
        """(yStretch, yOffset, xStretch, xOffset), as the NICO face software writes them."""
        return (self.y_stretch, self.y_offset, self.x_stretch, self.x_offset)


def wavelet_slice(name: str) -> slice:
    """Slice of the code that holds one wavelet (``"left_brow"``, ..., ``"lower_lip"``)."""
    if name not in WAVELETS:
        raise ValueError(f"unknown wavelet {name!r}; valid wavelets: {', '.join(WAVELETS)}")
    i = WAVELETS.index(name) * len(PARAMS)
    return slice(i, i + len(PARAMS))


def validate_code(
    code: npt.ArrayLike, *, clip: bool = False, what: str = "expression code"
) -> FloatArray:
    """Return ``code`` as a float32 vector of 16 in [-1, 1].

    Args:
        code: 16 numbers (any array-like).
        clip: clip values outside [-1, 1] instead of rejecting them.
        what: how the caller names the value, for the error message.

    Raises:
        InvalidInput: (a ValueError) wrong length, non-finite values, or (without ``clip``)
            values outside [-1, 1]; the message names the parameter.
    """
    arr = np.asarray(code, dtype=np.float64)
    if arr.shape != (CODE_SIZE,):
        raise InvalidInput(f"{what} must have {CODE_SIZE} numbers, got shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        names = ", ".join(PARAM_NAMES[i] for i in np.flatnonzero(bad))
        raise InvalidInput(f"{what} has non-finite values at {names}")
    if clip:
        arr = np.clip(arr, -1.0, 1.0)
    else:
        out = np.abs(arr) > 1.0 + 1e-6
        if out.any():
            i = int(np.flatnonzero(out)[0])
            raise InvalidInput(
                f"{what}: {PARAM_NAMES[i]} = {arr[i]:.4g} is outside [-1, 1]"
                + (f" (and {int(out.sum()) - 1} more)" if out.sum() > 1 else "")
            )
        arr = np.clip(arr, -1.0, 1.0)
    return arr.astype(np.float32)


def to_wavelets(code: npt.ArrayLike) -> dict[str, Wavelet]:
    """Split a code into its four named wavelets."""
    arr = validate_code(code)
    return {w: Wavelet(*(float(v) for v in arr[wavelet_slice(w)])) for w in WAVELETS}


def from_wavelets(wavelets: dict[str, Wavelet | tuple[float, float, float, float]]) -> FloatArray:
    """Build a code from the four named wavelets (``Wavelet`` objects or 4-tuples)."""
    missing = [w for w in WAVELETS if w not in wavelets]
    if missing:
        raise ValueError(f"missing wavelets: {', '.join(missing)}")
    parts: list[float] = []
    for w in WAVELETS:
        v = wavelets[w]
        parts.extend(v.as_tuple() if isinstance(v, Wavelet) else tuple(v))
    return validate_code(parts)


def _code(
    lb: tuple[float, ...], rb: tuple[float, ...], ul: tuple[float, ...], ll: tuple[float, ...]
) -> FloatArray:
    return np.array(lb + rb + ul + ll, dtype=np.float32)


# The expressions the paper's network learned, as shipped with the NICO face software
# (rounded to two decimals; see docs/design.md). Surprise has anger's open mouth and sadness's
# brows.
_ANGER_MOUTH = ((1.00, -0.08, 1.00, 0.01), (-1.00, -0.11, 1.00, 0.04))
_SAD_BROWS = ((1.00, -0.04, 1.00, -0.05), (1.00, -0.06, 1.00, -0.02))
PRESETS: Final[dict[str, FloatArray]] = {
    "anger": _code((-1.00, -0.01, 1.00, -0.15), (-1.00, 0.09, 1.00, -0.04), *_ANGER_MOUTH),
    "happiness": _code(
        (1.00, -0.08, 1.00, -0.05),
        (1.00, -0.04, 1.00, -0.02),
        (-0.97, -0.01, -1.00, 0.01),
        (-0.95, -0.03, 1.00, 0.01),
    ),
    "sadness": _code(*_SAD_BROWS, (1.00, -0.90, 1.00, 0.00), (1.00, -0.90, 1.00, -0.01)),
    "surprise": _code(*_SAD_BROWS, *_ANGER_MOUTH),
    "neutral": _code(
        (0.04, 0.06, 1.00, -0.05),
        (0.01, 0.05, 1.00, -0.08),
        (-0.03, -0.51, 0.99, -0.01),
        (-0.03, -0.51, 1.00, -0.07),
    ),
}
assert tuple(PRESETS) == EMOTIONS


def preset(emotion: str | int) -> FloatArray:
    """The learned NICO expression code of one emotion (a copy)."""
    return PRESETS[EMOTIONS[int(parse_emotion(emotion))]].copy()
