"""Hyper-parameters of the Growing-When-Required network (:class:`affect.gwr.GWR`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from affect.emotions import NUM_EMOTIONS

__all__ = ["GWRConfig"]


@dataclass(frozen=True)
class GWRConfig:
    """Hyper-parameters of a :class:`GWR`; defaults suit unit-normalised inputs."""

    activity_threshold: float = 0.85
    """a_T: insert a node when the winner's activity is below this (gwr-tb's demos: 0.85)."""
    firing_threshold: float = 0.1
    """h_T: ... and the winner's firing counter is below this (Marsland et al., 2002)."""
    epsilon_b: float = 0.1
    """Learning rate of the winner, scaled by its firing counter (Marsland et al., 2002)."""
    epsilon_n: float = 0.01
    """Learning rate of the winner's neighbours, scaled by theirs (Marsland et al., 2002)."""
    tau_b: float = 0.3
    """Habituation rate of the winner's firing counter (Parisi's gwr-tb)."""
    tau_n: float = 0.1
    """Habituation rate of the neighbours' firing counters (Parisi's gwr-tb)."""
    kappa: float = 1.05
    """Habituation gain; counters decay from 1 toward 1 - 1/kappa (Marsland et al., 2002)."""
    max_age: int = 50
    """Edges older than this are removed (the paper's Perception GWR: 50)."""
    max_nodes: int = 2000
    """Upper bound on the node count; memory is about 5 N^2 + 4 N (dim + 1) bytes at N nodes."""
    num_labels: int = NUM_EMOTIONS
    """Number of label classes of the node histograms (the five emotions by default)."""
    label_increment: float = 1.0
    """Added to a visited node's histogram bin of the sample's label (gwr-tb's a_inc)."""
    label_decrement: float = 0.1
    """Taken from the node's other bins, floored at 0 (gwr-tb's a_dec)."""
    normalize: bool = True
    """Scale samples to unit L2 norm; if False, samples must already lie in the unit ball."""
    shuffle: bool = True
    """Present each epoch's samples in a fresh random (seeded) order."""
    dtype: Literal["float32", "float64"] = "float32"
    """Floating type of weights and counters: float32 is fast, float64 exact."""
    edge_aging: Literal["winner", "all", "interaction"] = "winner"
    """'winner': the winner's edges age each step, pruned at once (Marsland et al., 2002);
    'all': every edge ages each step, pruned after each epoch (Parisi's gwr-tb);
    'interaction': nothing ages during a :meth:`~affect.gwr.GWR.partial_fit` call (one
    interaction, however many epochs it trains); when it ends every edge ages by one, a node
    that won in none of the last ``max_age`` calls goes with its edges, then the edges older
    than ``max_age`` and the nodes left alone: ``max_age`` counts interactions."""

    def __post_init__(self) -> None:
        def check(ok: bool, name: str, expected: str) -> None:
            if not ok:
                raise ValueError(f"GWRConfig.{name} = {getattr(self, name)!r}: expected {expected}")

        def is_int(name: str) -> bool:
            value = getattr(self, name)
            return isinstance(value, int | np.integer) and not isinstance(value, bool)

        check(0.0 < self.activity_threshold <= 1.0, "activity_threshold", "a value in (0, 1]")
        check(0.0 < self.firing_threshold <= 1.0, "firing_threshold", "a value in (0, 1]")
        check(0.0 < self.epsilon_b <= 1.0, "epsilon_b", "a value in (0, 1]")
        check(0.0 <= self.epsilon_n <= 1.0, "epsilon_n", "a value in [0, 1]")
        check(self.kappa > 1.0, "kappa", "a value > 1")
        for name in ("tau_b", "tau_n"):
            tau = getattr(self, name)
            check(tau > 0.0 and tau * self.kappa <= 1.0, name, "a value in (0, 1 / kappa]")
        check(is_int("max_age") and 1 <= self.max_age <= 2**20, "max_age", "an int in [1, 2**20]")
        check(
            is_int("max_nodes") and 2 <= self.max_nodes <= 2**20,
            "max_nodes",
            "an int in [2, 2**20]",
        )
        check(is_int("num_labels") and self.num_labels >= 1, "num_labels", "an int >= 1")
        check(self.label_increment > 0.0, "label_increment", "a value > 0")
        check(self.label_decrement >= 0.0, "label_decrement", "a value >= 0")
        check(isinstance(self.normalize, bool), "normalize", "a bool")
        check(isinstance(self.shuffle, bool), "shuffle", "a bool")
        check(self.dtype in ("float32", "float64"), "dtype", "'float32' or 'float64'")
        check(
            self.edge_aging in ("winner", "all", "interaction"),
            "edge_aging",
            "'winner', 'all' or 'interaction'",
        )
