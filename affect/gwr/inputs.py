"""Checking GWR inputs and bringing them into the network's input space.

Input scaling: the activity ``exp(-distance)`` needs distances of order one, but raw 300-d CNN
features lie tens of units apart, where every activity is ~0 and the network would insert a node
for nearly every sample. So, with ``normalize=True`` (the default), every sample is scaled to unit
L2 norm (all-zero samples stay at the origin): distances are then at most 2 and activities lie in
``[exp(-2), 1]``. With ``normalize=False`` samples are used as given and must already lie in the
unit ball (norm <= 1, as the prototypes of a normalised network do); larger norms are an error.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["NORM_TOLERANCE", "check_labels", "preprocess"]

NORM_TOLERANCE = 1e-4  # slack for float32 rounding when checking the unit-ball rule


def preprocess(X: npt.ArrayLike, dim: int, normalize: bool, dtype: np.dtype[Any]) -> np.ndarray:
    """Check samples and bring them into the network's input space (see the module doc).

    Args:
        X: shape ``(m, dim)``, or ``(dim,)`` for one sample.
        dim: the network's input dimension.
        normalize: scale rows to unit norm (else require them in the unit ball).
        dtype: floating type of the result (the network's).

    Returns:
        Array ``(m, dim)`` of the network's dtype: unit-norm rows if ``normalize``, else ``X``.

    Raises:
        ValueError: not numeric, wrong shape, NaN or infinite values, or (``normalize=False``)
            a row outside the unit ball.
    """
    x = np.asarray(X)
    if x.dtype.kind not in "biuf":
        raise ValueError(f"GWR inputs: expected a numeric array, got dtype {x.dtype}")
    if x.ndim == 1:
        x = x[None, :]
    if x.ndim != 2 or x.shape[1] != dim:
        raise ValueError(f"GWR inputs: expected shape (m, {dim}) or ({dim},), got {np.shape(X)}")
    x = x.astype(np.float64)
    bad = ~np.isfinite(x)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise ValueError(
            f"GWR inputs: {int(bad.sum())} NaN or infinite values, the first at row {row}, "
            f"column {col}"
        )
    norms = np.sqrt(np.einsum("ij,ij->i", x, x))
    if normalize:
        x = x / np.where(norms > 0.0, norms, 1.0)[:, None]
    elif len(x) and norms.max() > 1.0 + NORM_TOLERANCE:
        row = int(norms.argmax())
        raise ValueError(
            f"GWR inputs: row {row} has L2 norm {norms[row]:.4g} > 1, but normalize=False "
            "expects samples in the unit ball (activity exp(-distance) saturates on unscaled "
            "features); scale them or use GWRConfig(normalize=True)"
        )
    return x.astype(dtype)


def check_labels(labels: npt.ArrayLike | None, m: int, num_labels: int) -> np.ndarray | None:
    """Check optional integer labels, one per sample, against ``0..num_labels - 1``.

    Returns:
        The labels as int64, or None for no labels.

    Raises:
        ValueError: wrong shape, not integers, or a label out of range.
    """
    if labels is None:
        return None
    lab = np.asarray(labels)
    if lab.shape != (m,):
        raise ValueError(f"GWR labels: expected shape ({m},), one per sample, got {lab.shape}")
    if m and lab.dtype.kind not in "iu":
        raise ValueError(f"GWR labels: expected integers, got dtype {lab.dtype}")
    L = num_labels
    out = (lab < 0) | (lab >= L)
    if out.any():
        k = int(out.argmax())
        raise ValueError(f"GWR labels: label {lab[k]} at index {k} is outside 0..{L - 1}")
    return lab.astype(np.int64)
