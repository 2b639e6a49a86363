"""Each user's affective memory and the robot's mood toward them, and the modulation between them.

The reading of the paper's section II-B that this module implements, with the sentences it
follows and where it had to choose, is ``docs/affect.md``. In short:

* **The mood evolves over the interaction.** Its network ages once per dialogue, not per
  presentation (``edge_aging='interaction'``): during a dialogue's 50 epochs nothing ages; at
  its end a node that won in none of the last :data:`MOOD_RETENTION` dialogues goes, with its
  edges. So a new dialogue adds its nodes beside those of the last few and the mood *shifts*
  rather than being replaced; an emotion the user stopped showing fades as the following
  dialogues add their own nodes and is gone :data:`MOOD_RETENTION` dialogues after it last won.
* **The memory modulates the mood with the user's history.** The memory as it stood *before*
  the dialogue (the user's previous behaviour) decides the dominant valence: by default its
  experience (:meth:`AffectiveMemory.experience`: how often the user showed each emotion),
  or its affect vector (the fraction of its nodes per emotion, ``dominance='nodes'``).
  The ``history`` reading (the default) gives the mood, besides this dialogue's winners, each
  winner of that valence ``copies`` times (the paper's literal sentence) and the perception
  prototypes that the memory's nodes of that valence recall (:func:`recall`), ``copies``
  times each, never more of them than the dialogue has distinct winners. The ``literal``
  reading gives only the copies of this dialogue's winners; ``none`` no modulation.
* **The memory keeps the user.** It ages only the winner's edges (Marsland et al., 2002), so
  it keeps what it learnt of the user across interactions.

A GWR's node count follows the geometry of its input, not how often each input comes: copies
of a prototype the mood already holds change its fractions little. The modulation reaches
the mood through the recalled prototypes the mood does not hold (a history older than the
mood's retention, or a behaviour this dialogue lacks). The same holds of the memory: one
sad dialogue grows about as many memory nodes as five happy ones over the same faces, so the
memory's node fractions lose their dominance to a single outlier, while its experience (the
nodes' label histograms, which count their wins) still holds five happy dialogues to one.

Valence comes from :data:`affect.emotions.VALENCE` (anger, sadness -1; happiness +1; surprise,
neutral 0). "Dominated" means the share of one valence exceeds that of the opposite valence by
at least ``dominance_margin``; surprise and neutral count for neither.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from affect.emotions import NUM_EMOTIONS, VALENCE
from affect.gwr import GWR, GWRConfig
from affect.gwr.network import small_product
from affect.intrinsic.perception import (
    PerceptionMemory,
    check_count,
    check_emotion_gwr,
    emotion_labels,
)

__all__ = [
    "MOOD_RETENTION",
    "RECALL_K",
    "AffectiveMemory",
    "Mood",
    "default_memory_config",
    "default_mood_config",
    "dominant_valence",
    "modulate",
    "recall",
]

MOOD_RETENTION = 3
"""Dialogues the mood keeps a node that wins no more (its ``max_age``, in interactions)."""
RECALL_K = 2
"""Perception nodes each memory node recalls (the memory learns from two winners a window)."""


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
    valence: int,
    copies: int,
    recalled: tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The mood's training set for one interaction, enforced toward the memory's ``valence``.

    Each winner of ``valence`` (the memory's dominant one, 0 for none) is given ``copies``
    times (the paper's literal reading); ``recalled``, the user's previous behaviour of that
    valence (:func:`recall`), follows them, each ``copies`` times (the history reading).

    Args:
        prototypes: this interaction's winners' prototypes ``(n, dim)``.
        labels: their emotions ``(n,)``.
        valence: +1, -1 or 0 (see :func:`dominant_valence`).
        copies: presentations of each enforced prototype (1: winners only once).
        recalled: ``(prototypes (r, dim), labels (r,))`` to enforce as well, or None.

    Returns:
        ``(prototypes, labels)``: the winners with their copies, then the recalled ones.
    """
    x = np.asarray(prototypes)
    lab = emotion_labels(labels, "winner labels")
    if x.ndim != 2 or len(x) != len(lab):
        raise ValueError(f"modulate: prototypes {x.shape} and labels {lab.shape} do not match")
    check_count(copies, "copies", 1)
    if valence not in (-1, 0, 1):
        raise ValueError(f"modulate: valence = {valence!r}: expected -1, 0 or 1")
    repeats = np.where((VALENCE[lab] == valence) & (valence != 0), copies, 1)
    xs, labs = [np.repeat(x, repeats, axis=0)], [np.repeat(lab, repeats)]
    if recalled is not None and valence != 0:
        rx, rl = np.asarray(recalled[0]), emotion_labels(recalled[1], "recalled labels")
        if rx.ndim != 2 or rx.shape[1:] != x.shape[1:] or len(rx) != len(rl):
            raise ValueError(
                f"modulate: recalled prototypes {rx.shape} and labels {rl.shape} do not match "
                f"the winners' dimension {x.shape[1:]}"
            )
        xs.append(np.repeat(rx.astype(x.dtype, copy=False), copies, axis=0))
        labs.append(np.repeat(rl, copies))
    return np.concatenate(xs), np.concatenate(labs)


def recall(
    memory: GWR, perception: PerceptionMemory, valence: int, limit: int
) -> tuple[np.ndarray, np.ndarray]:
    """The user's previous behaviour of ``valence``, as the perception knows it.

    Every node of the user's memory labelled with an emotion of that valence recalls its
    :data:`RECALL_K` nearest Perception GWR nodes of that valence (the memory learns from the
    two winners of each window, so its nodes lie among the prototypes of the behaviour the
    user showed). The perception nodes recalled most often come first (ties: lower node
    first); at most ``limit`` are returned, so the history never outweighs the present.

    Returns:
        ``(prototypes (r, dim), labels (r,))``, ``r <= limit``; empty for valence 0 or a memory
        with no node of that valence.
    """
    check_count(limit, "recall limit", 0)
    empty = (
        np.zeros((0, perception.dim), dtype=perception.gwr.weights.dtype),
        np.zeros(0, dtype=np.int64),
    )
    own = memory.node_labels() if memory.num_nodes else np.zeros(0, dtype=np.int64)
    mine = (own >= 0) & (VALENCE[np.maximum(own, 0)] == valence)
    if valence == 0 or limit == 0 or not mine.any():
        return empty
    # Nearest in the space both live in (the winners' prototypes): no rescaling of the query.
    w = perception.gwr.weights.astype(np.float64)
    m = memory.weights[mine].astype(np.float64)
    with small_product(m.size * len(w)):  # a second BLAS thread costs more than it saves
        d2 = (w * w).sum(axis=1)[None, :] - 2.0 * (m @ w.T)
    labels_all = perception.gwr.node_labels()
    of_valence = (labels_all >= 0) & (VALENCE[np.maximum(labels_all, 0)] == valence)
    d2[:, ~of_valence] = np.inf
    k = min(RECALL_K, int(of_valence.sum()))
    if k == 0:
        return empty
    near = np.argsort(d2, axis=1, kind="stable")[:, :k].ravel()
    picked, counts = np.unique(near, return_counts=True)
    labels = labels_all[picked]
    order = np.argsort(-counts, kind="stable")[:limit]
    return perception.gwr.weights[picked[order]], labels[order].astype(np.int64)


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

    def experience(self) -> np.ndarray:
        """How often the user showed each emotion, as the memory learnt it: each emotion's
        share of its nodes' label histograms (:meth:`affect.gwr.GWR.label_mass`; all zero
        before the first interaction). Unlike :meth:`affect_vector`, five happy dialogues
        outweigh one sad one even when the sad one grew as many nodes."""
        return self.gwr.label_mass()


class Mood:
    """The robot's mood toward one user: a GWR of the winners, modulated by the memory.

    Args:
        dim: prototype dimension (the perception's).
        config: its network (default: :func:`default_mood_config`).
        epochs: epochs per interaction (the paper: 50).
        copies: presentations of each prototype the memory enforces (see :func:`modulate`).
        seed: seed or generator.
    """

    def __init__(
        self,
        dim: int,
        config: GWRConfig | None = None,
        epochs: int = 50,
        copies: int = 3,
        seed: int | np.random.Generator = 0,
    ) -> None:
        cfg = config if config is not None else default_mood_config()
        check_emotion_gwr(cfg, "Mood config")
        check_count(epochs, "Mood epochs", 1)
        check_count(copies, "Mood copies", 1)
        self.epochs, self.copies = int(epochs), int(copies)
        self.gwr = GWR(dim, cfg, seed=seed)

    def update(
        self,
        prototypes: npt.ArrayLike,
        labels: npt.ArrayLike,
        valence: int = 0,
        recalled: tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
    ) -> np.ndarray:
        """Train on one interaction's winners, enforced toward the memory's dominant
        ``valence`` (and its ``recalled`` behaviour, see :func:`modulate`); return the mood."""
        x, lab = modulate(prototypes, labels, valence, self.copies, recalled)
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


def default_mood_config(retention: int = MOOD_RETENTION) -> GWRConfig:
    """The mood's network: it ages once per interaction and lets go after ``retention``.

    ``edge_aging='interaction'``: during a dialogue's epochs nothing ages; at its end a node
    that won in none of the last ``retention`` dialogues goes with its edges (as do edges not
    refreshed in as many). So the mood keeps what the last few dialogues taught it and lets go
    of an emotion the user stopped showing ``retention`` dialogues after it last won (unless
    the memory's modulation keeps recalling it). A finer insertion threshold (0.9) than the
    memory's keeps enough nodes for graded fractions. Inputs are perception prototypes,
    already in the unit ball, so they are not rescaled.
    """
    return GWRConfig(
        max_age=retention,
        normalize=False,
        max_nodes=400,
        activity_threshold=0.9,
        edge_aging="interaction",
    )


def _affect_vector(v: npt.ArrayLike, what: str) -> np.ndarray:
    arr = np.asarray(v, dtype=np.float64)
    if arr.shape != (NUM_EMOTIONS,) or not np.isfinite(arr).all() or (arr < 0).any():
        raise ValueError(f"{what}: expected {NUM_EMOTIONS} non-negative fractions, got {v!r}")
    total = arr.sum()
    if total and abs(total - 1.0) > 1e-6:
        raise ValueError(f"{what}: fractions sum to {total:.6g}, expected 1 (or all zero)")
    return arr
