"""The Perception GWR (paper, section II-A) and the checks shared by the intrinsic networks.

:class:`PerceptionMemory` is an unsupervised GWR of the 300-d MCCNN features whose nodes are
labelled by emotion; its two best-matching units per window (:class:`Winners`) are the input of
each user's affective memory and mood (:mod:`affect.intrinsic.mood`).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from affect.emotions import EMOTIONS, NUM_EMOTIONS, parse_emotion
from affect.gwr import GWR, GWRConfig
from affect.io import SaveFileError

__all__ = ["PerceptionConfig", "PerceptionMemory", "Winners", "emotion_labels"]


def emotion_labels(labels: npt.ArrayLike, what: str = "labels") -> np.ndarray:
    """Emotion indices (int64) from names (any case) or indices, checked against the five.

    Raises:
        ValueError: an unknown name or an index outside 0..4; the message names ``what`` and
            the position.
    """
    arr = np.asarray(labels)
    if arr.ndim != 1:
        raise ValueError(f"{what}: expected a 1-d sequence of emotions, got shape {arr.shape}")
    if arr.dtype.kind in "iu":
        bad = (arr < 0) | (arr >= NUM_EMOTIONS)
        if bad.any():
            k = int(bad.argmax())
            raise ValueError(
                f"{what}[{k}] = {arr[k]}: expected an emotion index 0..{NUM_EMOTIONS - 1} "
                f"({', '.join(EMOTIONS)})"
            )
        return arr.astype(np.int64)
    if arr.dtype.kind == "b" or arr.dtype.kind == "f":
        raise ValueError(f"{what}: expected emotion names or integer indices, got {arr.dtype}")
    out = np.empty(len(arr), dtype=np.int64)
    # As objects, a mixed list keeps its ints as ints (a str array would hold "4").
    for k, name in enumerate(np.asarray(labels, dtype=object).tolist()):
        try:
            out[k] = int(parse_emotion(name))
        except ValueError as exc:
            raise ValueError(f"{what}[{k}]: {exc}") from None
    return out


@dataclass(frozen=True)
class Winners:
    """Best-matching perception nodes of each window."""

    prototypes: np.ndarray
    """Weights of the winners, shape ``(windows, k, dim)``, nearest first."""
    labels: np.ndarray
    """Emotion index of each winner, shape ``(windows, k)``."""
    nodes: np.ndarray
    """Perception node index of each winner, shape ``(windows, k)``."""

    def flat(self) -> tuple[np.ndarray, np.ndarray]:
        """Prototypes ``(windows * k, dim)`` and labels ``(windows * k,)``, window by window."""
        return self.prototypes.reshape(-1, self.prototypes.shape[-1]), self.labels.reshape(-1)


@dataclass(frozen=True)
class PerceptionConfig:
    """The Perception GWR (paper, section II-A)."""

    gwr: GWRConfig = field(default_factory=lambda: GWRConfig(max_age=50))
    """Its network: maximum age 50 (the paper); inputs scaled to unit norm."""
    epochs: int = 50
    """Training epochs (the paper: 50)."""
    winners: int = 2
    """Best-matching units passed on per window (the paper: the two BMUs)."""

    def __post_init__(self) -> None:
        check_emotion_gwr(self.gwr, "PerceptionConfig.gwr")
        check_count(self.epochs, "PerceptionConfig.epochs", 1)
        check_count(self.winners, "PerceptionConfig.winners", 1)


class PerceptionMemory:
    """The Perception GWR: an unsupervised map of the 300-d features, its nodes labelled.

    Args:
        dim: feature dimension (the MCCNN's dense layer: 300).
        config: network and training settings.
        seed: seed or generator (see :class:`affect.gwr.GWR`).
    """

    def __init__(
        self,
        dim: int = 300,
        config: PerceptionConfig | None = None,
        seed: int | np.random.Generator = 0,
    ) -> None:
        self.config = config if config is not None else PerceptionConfig()
        self.gwr = GWR(dim, self.config.gwr, seed=seed)

    @property
    def dim(self) -> int:
        """Feature dimension."""
        return self.gwr.dim

    def fit(self, features: npt.ArrayLike, labels: npt.ArrayLike) -> PerceptionMemory:
        """Train from scratch on ``features`` ``(m, dim)``; ``labels`` (names or indices) only
        label the nodes, through their histograms."""
        lab = emotion_labels(labels, "perception labels")
        self.gwr.fit(features, lab, epochs=self.config.epochs)
        return self

    def winners(self, features: npt.ArrayLike) -> Winners:
        """The ``config.winners`` best-matching nodes of each window of ``features``.

        Raises:
            ValueError: bad features (see :meth:`affect.gwr.GWR.preprocess`), an untrained
                network, or a winner whose node was never labelled.
        """
        k = self.config.winners
        if self.gwr.num_nodes < k:
            raise ValueError(
                f"PerceptionMemory has {self.gwr.num_nodes} nodes; fit it before asking for "
                f"{k} winners per window"
            )
        nodes, _ = self.gwr.best_matching_units(features, k=k)
        labels = self.gwr.node_labels()[nodes]
        if (labels < 0).any():
            raise ValueError("a perception winner has no emotion label; fit with labels")
        return Winners(self.gwr.weights[nodes], labels, nodes)

    def fingerprint(self) -> str:
        """Short digest of the nodes and their labels: which perception space this is."""
        digest = hashlib.sha256(np.ascontiguousarray(self.gwr.weights).tobytes())
        digest.update(self.gwr.node_labels().tobytes())
        return digest.hexdigest()[:16]

    def save(self, path: str | os.PathLike[str]) -> None:
        """Atomically write the network (see :meth:`affect.gwr.GWR.save`)."""
        self.gwr.save(path)

    @classmethod
    def load(
        cls, path: str | os.PathLike[str], config: PerceptionConfig | None = None
    ) -> PerceptionMemory:
        """Read a network written by :meth:`save`; ``config`` only sets epochs and winners.

        Raises:
            SaveFileError: a bad file (see :meth:`affect.gwr.GWR.load`).
        """
        gwr = GWR.load(path)
        base = config if config is not None else PerceptionConfig()
        net = cls.__new__(cls)
        try:
            net.config = PerceptionConfig(gwr=gwr.config, epochs=base.epochs, winners=base.winners)
        except ValueError as exc:
            raise SaveFileError(f"{path}: not a perception network ({exc})") from exc
        net.gwr = gwr
        return net


def check_count(value: object, what: str, low: int) -> None:
    """Raise ValueError naming ``what`` unless ``value`` is an integer (not a bool) >= ``low``."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ValueError(f"{what} = {value!r}: expected an integer >= {low}")


def check_emotion_gwr(cfg: GWRConfig, what: str) -> None:
    """Raise ValueError naming ``what`` unless ``cfg`` labels its nodes with the five emotions."""
    if cfg.num_labels != NUM_EMOTIONS:
        raise ValueError(f"{what}.num_labels = {cfg.num_labels}: expected {NUM_EMOTIONS}")
