"""Each user's affective memory and the robot's mood toward them, and the modulation between them.

Why copies work: a GWR's node count follows the geometry of its input, not how often each input
comes, so repeating inputs alone barely moves a fraction of nodes. What makes frequency count is
the mood's edge ageing (``edge_aging='all'``, as in Parisi's gwr-tb): every edge ages at every
presentation, and after each epoch the edges not refreshed in the last ``max_age`` (20)
presentations go, with the nodes they leave alone. The mood thus keeps the nodes of its recent
input in proportion to how often they came; copies raise the dominant valence's share of that
input, pulling the mood toward the user's long-term behaviour, and a single outlier window, one
presentation in many, seldom keeps its node. The memory ages only the winner's edges (Marsland
et al., 2002), so it keeps what it has learnt of the user across interactions. A consequence:
the mood lets go of the previous dialogue within the first epoch of the next; its continuity
across dialogues comes through the memory's modulation (as in the paper's conclusion, the mood
takes the long view only through "the resultant affective memory").

Valence comes from :data:`affect.emotions.VALENCE` (anger, sadness -1; happiness +1; surprise,
neutral 0). "Dominated" means the fraction of memory nodes of one valence exceeds that of the
opposite valence by at least ``dominance_margin``; surprise and neutral nodes count for neither.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from affect.emotions import NUM_EMOTIONS, VALENCE
from affect.gwr import GWR, GWRConfig
from affect.intrinsic.perception import check_count, check_emotion_gwr, emotion_labels

__all__ = [
    "AffectiveMemory",
    "Mood",
    "default_memory_config",
    "default_mood_config",
    "dominant_valence",
    "modulate",
]


def dominant_valence(memory_vector: npt.ArrayLike, margin: float) -> int:
    """+1 or -1 if the memory is dominated by positive or negative emotions, else 0.

    Dominated: the fraction of one valence exceeds the opposite one's by at least ``margin``.
    An all-zero (empty memory) vector is dominated by nothing.
    """
    m = _affect_vector(memory_vector, "memory affect vector")
    positive, negative = float(m[VALENCE > 0].sum()), float(m[VALENCE < 0].sum())
    if positive - negative >= margin and positive > 0.0:
        return 1
    if negative - positive >= margin and negative > 0.0:
        return -1
    return 0


def modulate(
    prototypes: npt.ArrayLike,
    labels: npt.ArrayLike,
    memory_vector: npt.ArrayLike,
    copies: int,
    margin: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The mood's training set: winners of the memory's dominant valence given ``copies`` times.

    Args:
        prototypes: winners' prototypes ``(n, dim)``.
        labels: their emotions ``(n,)``.
        memory_vector: the memory affect vector (5 fractions).
        copies: presentations of each winner of the dominant valence (1: no modulation).
        margin: see :func:`dominant_valence`.

    Returns:
        ``(prototypes, labels)`` with the copies following their originals.
    """
    x = np.asarray(prototypes)
    lab = emotion_labels(labels, "winner labels")
    if x.ndim != 2 or len(x) != len(lab):
        raise ValueError(f"modulate: prototypes {x.shape} and labels {lab.shape} do not match")
    check_count(copies, "copies", 1)
    valence = dominant_valence(memory_vector, margin)
    repeats = np.where((VALENCE[lab] == valence) & (valence != 0), copies, 1)
    return np.repeat(x, repeats, axis=0), np.repeat(lab, repeats)


class AffectiveMemory:
    """One user's affective memory: a GWR of the perception winners of their interactions.

    Args:
        dim: prototype dimension (the perception's).
        config: its network (default: maximum age 30, the paper's; inputs already normalised).
        epochs: epochs per interaction (the paper: 50).
        seed: seed or generator.
    """

    def __init__(
        self,
        dim: int,
        config: GWRConfig | None = None,
        epochs: int = 50,
        seed: int | np.random.Generator = 0,
    ) -> None:
        cfg = config if config is not None else default_memory_config()
        check_emotion_gwr(cfg, "AffectiveMemory config")
        check_count(epochs, "AffectiveMemory epochs", 1)
        self.epochs = int(epochs)
        self.gwr = GWR(dim, cfg, seed=seed)

    def update(self, prototypes: npt.ArrayLike, labels: npt.ArrayLike) -> np.ndarray:
        """Train on one interaction's winners ``(n, dim)``, labels ``(n,)``; return the vector."""
        self.gwr.partial_fit(prototypes, emotion_labels(labels, "memory labels"), self.epochs)
        return self.affect_vector()

    def affect_vector(self) -> np.ndarray:
        """Fraction of the memory's nodes per emotion (all zero before the first interaction)."""
        return self.gwr.affect_vector()


class Mood:
    """The robot's mood toward one user: a GWR of the winners, modulated by the memory.

    Args:
        dim: prototype dimension (the perception's).
        config: its network (default: maximum age 20, the paper's; inputs already normalised).
        epochs: epochs per interaction (the paper: 50).
        copies: presentations of each winner of the memory's dominant valence.
        dominance_margin: see :func:`dominant_valence`.
        seed: seed or generator.
    """

    def __init__(
        self,
        dim: int,
        config: GWRConfig | None = None,
        epochs: int = 50,
        copies: int = 3,
        dominance_margin: float = 0.1,
        seed: int | np.random.Generator = 0,
    ) -> None:
        cfg = config if config is not None else default_mood_config()
        check_emotion_gwr(cfg, "Mood config")
        check_count(epochs, "Mood epochs", 1)
        check_count(copies, "Mood copies", 1)
        if not 0.0 <= dominance_margin <= 1.0:
            raise ValueError(f"Mood dominance_margin = {dominance_margin!r}: expected [0, 1]")
        self.epochs, self.copies, self.dominance_margin = int(epochs), int(copies), dominance_margin
        self.gwr = GWR(dim, cfg, seed=seed)

    def update(
        self, prototypes: npt.ArrayLike, labels: npt.ArrayLike, memory_vector: npt.ArrayLike
    ) -> np.ndarray:
        """Train on one interaction's winners, modulated by ``memory_vector``; return the mood."""
        x, lab = modulate(prototypes, labels, memory_vector, self.copies, self.dominance_margin)
        self.gwr.partial_fit(x, lab, self.epochs)
        return self.affect_vector()

    def affect_vector(self) -> np.ndarray:
        """Fraction of the mood's nodes per emotion: the robot's intrinsic state."""
        return self.gwr.affect_vector()


def default_memory_config() -> GWRConfig:
    """The affective memory's network: maximum age 30 (the paper), the winner's edges age.

    Inputs are perception prototypes, already in the unit ball, so they are not rescaled.
    """
    return GWRConfig(max_age=30, normalize=False, max_nodes=1000)


def default_mood_config() -> GWRConfig:
    """The mood's network: maximum age 20 (the paper); every edge ages at every step.

    With ``edge_aging='all'`` only edges refreshed in the last 20 presentations of an epoch
    survive it, so the mood holds what the recent input holds, in the proportions it holds it:
    this is what lets copies tilt it. A finer insertion threshold (0.9) than the memory's keeps
    enough nodes (about 10-20) for graded fractions.
    """
    return GWRConfig(
        max_age=20, normalize=False, max_nodes=200, activity_threshold=0.9, edge_aging="all"
    )


def _affect_vector(v: npt.ArrayLike, what: str) -> np.ndarray:
    arr = np.asarray(v, dtype=np.float64)
    if arr.shape != (NUM_EMOTIONS,) or not np.isfinite(arr).all() or (arr < 0).any():
        raise ValueError(f"{what}: expected {NUM_EMOTIONS} non-negative fractions, got {v!r}")
    total = arr.sum()
    if total and abs(total - 1.0) > 1e-6:
        raise ValueError(f"{what}: fractions sum to {total:.6g}, expected 1 (or all zero)")
    return arr
