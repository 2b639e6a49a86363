"""The array type aliases shared by the model (``affect``) and the testbed (``nicosim``).

Annotations only: each names the dtype an array holds, so a signature says what it returns.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = [
    "AnyFloatArray",
    "BoolArray",
    "Float64Array",
    "FloatArray",
    "Int32Array",
    "Int64Array",
    "UInt8Array",
]

FloatArray = npt.NDArray[np.float32]  # the model's working precision (moods, codes, features)
Float64Array = npt.NDArray[np.float64]
AnyFloatArray = npt.NDArray[np.floating]  # float32 or float64, as the caller gave it
Int32Array = npt.NDArray[np.int32]
Int64Array = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
UInt8Array = npt.NDArray[np.uint8]  # images and video frames
