"""Mood affect vectors for expression learning: validation, files, noise and a generator.

A mood is the robot's intrinsic state (the Mood GWR's affect vector): five non-negative
fractions in :data:`affect.emotions.EMOTIONS` order that sum to 1. The paper pre-trains the
expression generator on 1000 mood vectors computed from video clips, mixed with 500 noise
vectors drawn from a normal distribution per emotion and passed through a softmax
(section III-A). :func:`training_moods` builds that set from a saved file of moods, or, without
one, from :func:`plausible_moods`, a documented generator of dominant emotions and mixtures.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Final

import numpy as np
import numpy.typing as npt

from affect.emotions import EMOTIONS, NUM_EMOTIONS
from affect.io import SaveFileError, load_npz, save_npz
from affect.types import FloatArray

__all__ = [
    "MOOD_FILE_FORMAT",
    "MOOD_FILE_VERSION",
    "describe_mood",
    "load_moods",
    "one_hot",
    "plausible_moods",
    "save_moods",
    "softmax_noise_moods",
    "training_moods",
    "validate_mood",
    "validate_moods",
]


MOOD_FILE_FORMAT: Final = "nicosim.moods"
MOOD_FILE_VERSION: Final = 1
_SUM_TOL: Final = 1e-3


def validate_moods(moods: npt.ArrayLike, *, what: str = "moods") -> FloatArray:
    """Return ``moods`` as a float32 (N, 5) array of affect vectors, renormalised to sum 1.

    Raises:
        ValueError: wrong shape, non-finite or negative values, or a row whose sum is not 1
            (within 1e-3); the message names the first bad row.
    """
    arr = np.asarray(moods, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != NUM_EMOTIONS:
        raise ValueError(
            f"{what} must be an (N, {NUM_EMOTIONS}) array of affect vectors "
            f"({', '.join(EMOTIONS)}), got shape {arr.shape}"
        )
    checks = (
        (~np.isfinite(arr).all(axis=1), "has non-finite values"),
        ((arr < 0).any(axis=1), "has negative values"),
        (np.abs(arr.sum(axis=1) - 1.0) > _SUM_TOL, "does not sum to 1"),
    )
    for bad, why in checks:
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"{what}: row {i} {why}: {np.array2string(arr[i], precision=3)}")
    return (arr / arr.sum(axis=1, keepdims=True)).astype(np.float32)


def validate_mood(mood: npt.ArrayLike, *, what: str = "mood") -> FloatArray:
    """Return one mood as a float32 vector of 5 fractions summing to 1.

    Raises:
        ValueError: wrong length, NaN or infinite values, negative values, or a sum other than 1.
    """
    arr = np.asarray(mood, dtype=np.float64)
    if arr.shape != (NUM_EMOTIONS,):
        raise ValueError(
            f"{what} must have {NUM_EMOTIONS} fractions ({', '.join(EMOTIONS)}), "
            f"got shape {arr.shape}"
        )
    try:
        return validate_moods(arr[None], what=what)[0]
    except ValueError as exc:  # drop the "row 0" of the batch message
        raise ValueError(str(exc).replace(": row 0", "", 1)) from None


def one_hot(emotion: int) -> FloatArray:
    """The pure mood of one emotion (by index)."""
    m = np.zeros(NUM_EMOTIONS, dtype=np.float32)
    m[emotion] = 1.0
    return m


def describe_mood(mood: npt.ArrayLike) -> str:
    """A one-line description, e.g. ``"happiness 0.70, neutral 0.20, anger 0.10"``.

    Emotions are listed from the largest fraction down; fractions below 0.005 are left out.
    """
    m = validate_mood(mood)
    order = np.argsort(-m, kind="stable")
    return ", ".join(f"{EMOTIONS[i]} {m[i]:.2f}" for i in order if m[i] >= 0.005)


def softmax_noise_moods(n: int, rng: np.random.Generator) -> FloatArray:
    """Noise moods as in the paper: a standard normal draw per emotion, through a softmax."""
    z = rng.standard_normal((n, NUM_EMOTIONS))
    z = np.exp(z - z.max(axis=1, keepdims=True))
    return (z / z.sum(axis=1, keepdims=True)).astype(np.float32)


def plausible_moods(n: int, rng: np.random.Generator) -> FloatArray:
    """Moods like those a Mood GWR produces, for training without a file of real moods.

    The mix, in equal thirds (rounded): a *dominant* emotion holding 60-100 % of the mood with
    the rest spread by a flat Dirichlet over the others (one in five of these is exactly pure);
    a *blend* of two emotions with the first's share uniform in [0.2, 0.8], plus up to 10 %
    spread over the rest; and *diffuse* moods from a Dirichlet(1) over all five. Every emotion
    is equally likely to dominate or to take part in a blend.
    """
    kinds = rng.permutation(np.arange(n) % 3)
    out = np.empty((n, NUM_EMOTIONS), dtype=np.float64)
    for i, kind in enumerate(kinds):
        if kind == 0:
            e = rng.integers(NUM_EMOTIONS)
            share = 1.0 if rng.random() < 0.2 else rng.uniform(0.6, 1.0)
            rest = rng.dirichlet(np.ones(NUM_EMOTIONS - 1)) * (1.0 - share)
            out[i] = np.insert(rest, e, share)
        elif kind == 1:
            a, b = rng.choice(NUM_EMOTIONS, size=2, replace=False)
            spread = rng.uniform(0.0, 0.1)
            m = rng.dirichlet(np.ones(NUM_EMOTIONS)) * spread
            s = rng.uniform(0.2, 0.8) * (1.0 - spread)
            m[a] += s
            m[b] += 1.0 - spread - s
            out[i] = m
        else:
            out[i] = rng.dirichlet(np.ones(NUM_EMOTIONS))
    return (out / out.sum(axis=1, keepdims=True)).astype(np.float32)


def save_moods(path: str | os.PathLike[str], moods: npt.ArrayLike) -> None:
    """Atomically save mood vectors to ``.npz`` (format ``affect.moods``, array ``moods``)."""
    save_npz(path, MOOD_FILE_FORMAT, MOOD_FILE_VERSION, {"moods": validate_moods(moods)})


def load_moods(path: str | os.PathLike[str]) -> FloatArray:
    """Load mood vectors saved by :func:`save_moods`.

    Raises:
        SaveFileError: missing, corrupt or foreign file, or moods that are not affect vectors.
    """
    data = load_npz(path, MOOD_FILE_FORMAT, MOOD_FILE_VERSION)
    if "moods" not in data:
        raise SaveFileError(f"{path}: no 'moods' array")
    try:
        moods = validate_moods(data["moods"], what=f"{Path(path)}: moods")
    except ValueError as exc:
        raise SaveFileError(str(exc)) from None
    if len(moods) == 0:
        raise SaveFileError(f"{path}: the file holds no moods")
    return moods


def training_moods(
    rng: np.random.Generator,
    *,
    n_data: int = 1000,
    n_noise: int = 500,
    path: str | os.PathLike[str] | None = None,
) -> FloatArray:
    """The pre-training set of the paper: ``n_data`` moods mixed with ``n_noise`` noise moods.

    Args:
        rng: the random generator (sampling, noise and the final shuffle).
        n_data: number of data moods; from ``path`` they are drawn without replacement when the
            file holds enough of them, with replacement otherwise.
        n_noise: number of softmax-normal noise moods (:func:`softmax_noise_moods`).
        path: a file written by :func:`save_moods`; without it :func:`plausible_moods` is used.

    Returns:
        A shuffled float32 array of shape (n_data + n_noise, 5).
    """
    if n_data < 0 or n_noise < 0 or n_data + n_noise == 0:
        raise ValueError(f"need a positive number of moods, got n_data={n_data} n_noise={n_noise}")
    if path is None:
        data = plausible_moods(n_data, rng)
    else:
        pool = load_moods(path)
        idx = rng.choice(len(pool), size=n_data, replace=len(pool) < n_data)
        data = pool[idx]
    moods = np.concatenate([data, softmax_noise_moods(n_noise, rng)])
    return moods[rng.permutation(len(moods))]
