"""The paper's symmetry reward for expression codes, and the reward-source protocol.

Section II-C: "The eyebrow and the mouth wavelets are evaluated individually to assert
symmetry, each contributing to the overall reward. The yOffset and xOffset parameters are
reinforced to be close to zero [...], while the yStretch and xStretch parameters are evaluated
differently for different emotions based on the facial configurations resulting from previous
user studies." Here every wavelet scores its four parameters against a target configuration,
and the reward is the mean over the four wavelets, in [0, 1].

The target configurations (:data:`EXPRESSION_TABLE`) are anchored on the NICO presets of
:mod:`affect.expression.layout` (the faces users recognised), rounded to their prototypes:

============ ================ ================ ================ ================
emotion      left brow        right brow       upper lip        lower lip
============ ================ ================ ================ ================
anger        dip   (-1, 0, 1) dip   (-1, 0, 1) arch  (+1, 0, 1) U     (-1, 0, 1)
happiness    arch  (+1, 0, 1) arch  (+1, 0, 1) U     (-1, 0, 1) U     (-1, 0, 1)
sadness      arch  (+1, 0, 1) arch  (+1, 0, 1) arch  (+1, -.9, 1) arch (+1, -.9, 1)
surprise     arch  (+1, 0, 1) arch  (+1, 0, 1) arch  (+1, 0, 1) U     (-1, 0, 1)
neutral      flat  (0, 0, 1)  flat  (0, 0, 1)  flat  (0, -.5, 1) flat  (0, -.5, 1)
============ ================ ================ ================ ================

Each entry is (yStretch, yOffset, |xStretch|); the xOffset target is always 0 (symmetry about
the face's midline). Two rules are read from the geometry rather than taken literally:

* xStretch is scored by its magnitude. The Ricker curve is even, so a negative xStretch draws
  the same stroke mirrored onto itself (the happiness preset's upper lip has xStretch -1).
* The yOffset target is 0, as the paper says, except for the sadness and neutral mouths, whose
  presets sit low in the mouth matrix (yOffset -0.90 and -0.51). Taken literally, the paper's
  rule would score the recognised sadness face below the surprise face for a sad mood.

A mixed mood is scored against the mood-weighted combination of the configurations, so every
mood has its own best face (a half-happy, half-neutral mood wants a milder smile) and the
reward is exactly 1 there (:func:`optimal_code`). Summing per-emotion rewards instead would
make the best face of a mixed mood a winner-takes-all of pure faces.

A wavelet's score is Lorentzian in the distance of its four parameters from their targets,
``1 / (1 + sum_p (d_p / tolerance_p)^2)``: 1 on target, 1/2 when one parameter is off by its
tolerance, near 0 when the shape is wrong (a U for an arch), with gradients that do not vanish
far away. The reward is the mean of the four wavelet scores. Uniformly random codes score about
0.16, the NICO presets at least 0.95 for their own emotion, and a pure face at most 0.75 for
another pure mood (surprise and happiness share three wavelets); see
``tests/affect/expression/test_rewards.py``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Final, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from affect.emotions import EMOTIONS
from affect.errors import NicosimError
from affect.expression.layout import CODE_SIZE, WAVELETS, validate_code, wavelet_slice
from affect.expression.mood_vectors import validate_mood, validate_moods
from affect.types import FloatArray

__all__ = [
    "EXPRESSION_TABLE",
    "CallbackReward",
    "RatingStopped",
    "RewardConfig",
    "RewardSource",
    "RewardSourceError",
    "ScriptedReward",
    "SymmetryReward",
    "check_reward",
    "optimal_code",
    "target_table",
]

Target = tuple[float, float, float]  # (yStretch, yOffset, |xStretch|)

_ARCH, _DIP, _FLAT = (1.0, 0.0, 1.0), (-1.0, 0.0, 1.0), (0.0, 0.0, 1.0)
EXPRESSION_TABLE: Final[dict[str, dict[str, Target]]] = {
    "anger": {"left_brow": _DIP, "right_brow": _DIP, "upper_lip": _ARCH, "lower_lip": _DIP},
    "happiness": {"left_brow": _ARCH, "right_brow": _ARCH, "upper_lip": _DIP, "lower_lip": _DIP},
    "sadness": {
        "left_brow": _ARCH,
        "right_brow": _ARCH,
        "upper_lip": (1.0, -0.9, 1.0),
        "lower_lip": (1.0, -0.9, 1.0),
    },
    "surprise": {"left_brow": _ARCH, "right_brow": _ARCH, "upper_lip": _ARCH, "lower_lip": _DIP},
    "neutral": {
        "left_brow": _FLAT,
        "right_brow": _FLAT,
        "upper_lip": (0.0, -0.5, 1.0),
        "lower_lip": (0.0, -0.5, 1.0),
    },
}
"""Target (yStretch, yOffset, |xStretch|) per emotion and wavelet; xOffset targets are 0."""


@dataclass(frozen=True)
class RewardConfig:
    """Tolerances of the symmetry reward (defaults: 0.5 for every parameter).

    0.5 is about two LED rows of an 8-row matrix (which spans 2.2 units of the wavelet plane):
    the faces differ visibly at that error, and finer differences are barely resolved.
    """

    stretch_tolerance: float = 0.5
    """Error of a stretch (alone) at which its wavelet scores 1/2."""
    offset_tolerance: float = 0.5
    """Error of an offset (alone) at which its wavelet scores 1/2."""

    def __post_init__(self) -> None:
        for name in ("stretch_tolerance", "offset_tolerance"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"RewardConfig.{name} must be a positive number, got {v!r}")


def target_table() -> FloatArray:
    """The table as a (5, 16) array of codes: row e is emotion e's target configuration.

    The xStretch column holds the target magnitude (scored on ``|xStretch|``).
    """
    table = np.zeros((len(EMOTIONS), CODE_SIZE), dtype=np.float32)
    for e, emotion in enumerate(EMOTIONS):
        for w in WAVELETS:
            ys, yo, xs = EXPRESSION_TABLE[emotion][w]
            table[e, wavelet_slice(w)] = (ys, yo, xs, 0.0)
    return table


_TABLE: Final = target_table()
# Which entries of a code are scored by magnitude (xStretch) and which are stretches.
_ABS = np.zeros(CODE_SIZE, dtype=bool)
_STRETCH = np.zeros(CODE_SIZE, dtype=bool)
for _w in WAVELETS:
    _s = wavelet_slice(_w)
    _ABS[_s.start + 2] = True
    _STRETCH[[_s.start, _s.start + 2]] = True
# Code indices grouped wavelet by wavelet (the layout's slices, concatenated).
_ORDER = np.concatenate([np.arange(CODE_SIZE)[wavelet_slice(w)] for w in WAVELETS])


class SymmetryReward:
    """The scripted reward: how well a code expresses a mood, in [0, 1].

    Args:
        config: the tolerances; defaults to :class:`RewardConfig`'s.
    """

    name = "scripted"

    def __init__(self, config: RewardConfig | None = None) -> None:
        self.config = config or RewardConfig()
        self._tol = np.where(
            _STRETCH, self.config.stretch_tolerance, self.config.offset_tolerance
        ).astype(np.float32)

    def wavelet_scores(self, moods: npt.ArrayLike, codes: npt.ArrayLike) -> FloatArray:
        """Scores of the four wavelets, shape (N, 4) in :data:`WAVELETS` order (no validation)."""
        m = np.asarray(moods, dtype=np.float32)
        c = np.asarray(codes, dtype=np.float32)
        values = np.where(_ABS, np.abs(c), c)
        d = (values - m @ _TABLE) / self._tol
        d2 = (d * d)[:, _ORDER].reshape(len(c), len(WAVELETS), -1).sum(axis=2)
        return (1.0 / (1.0 + d2)).astype(np.float32)

    def batch(self, moods: npt.ArrayLike, codes: npt.ArrayLike) -> FloatArray:
        """Rewards of N codes for N moods, shape (N,), after validating both."""
        m = validate_moods(moods)
        c = np.asarray(codes, dtype=np.float32)
        if c.shape != (len(m), CODE_SIZE):
            raise ValueError(f"codes must have shape ({len(m)}, {CODE_SIZE}), got {c.shape}")
        if not np.isfinite(c).all() or (np.abs(c) > 1.0 + 1e-6).any():
            raise ValueError("codes must be finite and within [-1, 1]")
        return self.wavelet_scores(m, c).mean(axis=1)

    def per_wavelet(self, mood: npt.ArrayLike, code: npt.ArrayLike) -> dict[str, float]:
        """Each wavelet's own score (the reward is their mean)."""
        s = self.wavelet_scores(validate_mood(mood)[None], validate_code(code)[None])[0]
        return {w: float(v) for w, v in zip(WAVELETS, s, strict=True)}

    def __call__(self, mood: npt.ArrayLike, code: npt.ArrayLike) -> float:
        """The reward of one code for one mood."""
        return float(self.batch(validate_mood(mood)[None], validate_code(code)[None])[0])

    def rate(self, mood: npt.ArrayLike, code: npt.ArrayLike) -> float:
        """:class:`RewardSource` interface: the same as calling the reward."""
        return self(mood, code)


def optimal_code(mood: npt.ArrayLike) -> FloatArray:
    """The best code for a mood under :class:`SymmetryReward` (reward exactly 1), analytically.

    It is the mood-weighted combination of the table's configurations, with a positive
    xStretch and zero xOffsets; the optimum does not depend on the tolerances.
    """
    return (validate_mood(mood) @ _TABLE).astype(np.float32)


class RewardSourceError(NicosimError, RuntimeError):
    """A reward source failed or returned something that is not a reward."""


class RatingStopped(Exception):
    """Raised by a reward source whose rater has stopped (e.g. end of input); not an error."""


@runtime_checkable
class RewardSource(Protocol):
    """Something that rates an expression for a mood.

    ``rate`` returns a reward in [0, 1], or ``None`` when the rater skips this face; it may
    raise :class:`RatingStopped` to end a rating session cleanly.
    """

    name: str

    def rate(self, mood: FloatArray, code: FloatArray) -> float | None:
        """The reward of ``code`` for ``mood``, or ``None`` to skip."""
        ...


def check_reward(value: object, source: str) -> float | None:
    """Return ``value`` as a reward in [0, 1] (or None); else raise :class:`RewardSourceError`."""
    if value is None:
        return None
    try:
        r = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise RewardSourceError(
            f"reward source {source!r} returned {value!r}; expected a number in [0, 1] or None"
        ) from None
    if not (np.isfinite(r) and 0.0 <= r <= 1.0):
        raise RewardSourceError(
            f"reward source {source!r} returned {r!r}; rewards must be in [0, 1] (None skips)"
        )
    return r


class ScriptedReward(SymmetryReward):
    """The symmetry reward as a :class:`RewardSource` (an alias kept for readable call sites)."""


class CallbackReward:
    """A reward source around any function ``fn(mood, code) -> float | None``.

    The result is checked (a number in [0, 1], or None to skip); an exception inside ``fn`` is
    re-raised as :class:`RewardSourceError` naming the source, except :class:`RatingStopped`.
    """

    def __init__(
        self,
        fn: Callable[[FloatArray, FloatArray], float | None],
        name: str = "callback",
    ) -> None:
        self.fn = fn
        self.name = name

    def rate(self, mood: FloatArray, code: FloatArray) -> float | None:
        """Call ``fn`` and check its answer."""
        try:
            value = self.fn(mood, code)
        except (RatingStopped, KeyboardInterrupt):
            raise
        except Exception as exc:
            raise RewardSourceError(
                f"reward source {self.name!r} failed: {type(exc).__name__}: {exc}"
            ) from exc
        return check_reward(value, self.name)
