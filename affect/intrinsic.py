"""The robot's intrinsic emotions (paper, section II-B): affective memory, mood and modulation.

Data flow for one interaction (the 0.5 s windows of a 5-6 s dialogue):

1. :class:`PerceptionMemory` (the Perception GWR, trained once on 300-d MCCNN features) gives the
   two best-matching units of each window: their prototypes and their emotion labels.
2. The user's :class:`AffectiveMemory` trains on those prototypes (50 epochs, maximum age 30).
   Its *memory affect vector* is the fraction of its nodes per emotion.
3. :func:`modulate` reads the memory affect vector: if the memory is dominated by one valence,
   every winner of that valence is given ``copies`` times. The :class:`Mood` trains on the result
   (50 epochs, maximum age 20); its *mood affect vector* is the robot's intrinsic state.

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

import hashlib
import json
import os
from dataclasses import asdict, dataclass, field

import numpy as np
import numpy.typing as npt

from affect.emotions import EMOTIONS, NUM_EMOTIONS, VALENCE, parse_emotion
from affect.gwr import GWR, GWRConfig
from affect.io import SaveFileError, load_npz, save_npz

__all__ = [
    "AffectState",
    "AffectiveMemory",
    "IntrinsicConfig",
    "IntrinsicEmotions",
    "Mood",
    "PerceptionConfig",
    "PerceptionMemory",
    "Winners",
    "dominant_valence",
    "emotion_labels",
    "modulate",
]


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
        _check_emotion_gwr(self.gwr, "PerceptionConfig.gwr")
        _check_count(self.epochs, "PerceptionConfig.epochs", 1)
        _check_count(self.winners, "PerceptionConfig.winners", 1)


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
    _check_count(copies, "copies", 1)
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
        _check_emotion_gwr(cfg, "AffectiveMemory config")
        _check_count(epochs, "AffectiveMemory epochs", 1)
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
        _check_emotion_gwr(cfg, "Mood config")
        _check_count(epochs, "Mood epochs", 1)
        _check_count(copies, "Mood copies", 1)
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


def _check_count(value: object, what: str, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ValueError(f"{what} = {value!r}: expected an integer >= {low}")


def _check_emotion_gwr(cfg: GWRConfig, what: str) -> None:
    if cfg.num_labels != NUM_EMOTIONS:
        raise ValueError(f"{what}.num_labels = {cfg.num_labels}: expected {NUM_EMOTIONS}")


@dataclass(frozen=True)
class IntrinsicConfig:
    """One user's affective memory and mood, and the modulation between them."""

    memory: GWRConfig = field(default_factory=default_memory_config)
    """The affective memory's network (see :func:`default_memory_config`)."""
    mood: GWRConfig = field(default_factory=default_mood_config)
    """The mood's network (see :func:`default_mood_config`)."""
    memory_epochs: int = 50
    """Memory epochs per interaction (the paper: 50)."""
    mood_epochs: int = 50
    """Mood epochs per interaction (the paper: 50)."""
    copies: int = 3
    """Presentations of each winner of the memory's dominant valence (1 turns modulation off)."""
    dominance_margin: float = 0.1
    """Lead one valence's node fraction needs over the other's to dominate the memory."""

    def __post_init__(self) -> None:
        _check_emotion_gwr(self.memory, "IntrinsicConfig.memory")
        _check_emotion_gwr(self.mood, "IntrinsicConfig.mood")
        _check_count(self.memory_epochs, "IntrinsicConfig.memory_epochs", 1)
        _check_count(self.mood_epochs, "IntrinsicConfig.mood_epochs", 1)
        _check_count(self.copies, "IntrinsicConfig.copies", 1)
        if not 0.0 <= self.dominance_margin <= 1.0:
            raise ValueError(
                f"IntrinsicConfig.dominance_margin = {self.dominance_margin!r}: expected [0, 1]"
            )


@dataclass(frozen=True)
class AffectState:
    """The outcome of one interaction."""

    memory: np.ndarray
    """Memory affect vector: fraction of the memory's nodes per emotion."""
    mood: np.ndarray
    """Mood affect vector: the robot's intrinsic state, the input of expression learning."""
    valence: int
    """The memory's dominant valence that modulated the mood (+1, -1, or 0 for none)."""


class IntrinsicEmotions:
    """The robot's intrinsic emotions toward one user: their affective memory and its mood.

    Args:
        perception: the trained Perception GWR (shared by all users, never changed here).
        config: memory, mood and modulation settings.
        seed: seed or generator; the memory and the mood draw their own streams from it.
    """

    FORMAT = "nicosim.intrinsic"
    VERSION = 1

    def __init__(
        self,
        perception: PerceptionMemory,
        config: IntrinsicConfig | None = None,
        seed: int | np.random.Generator = 0,
    ) -> None:
        self.perception = perception
        self.config = cfg = config if config is not None else IntrinsicConfig()
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        dim = perception.dim
        self.memory = AffectiveMemory(dim, cfg.memory, cfg.memory_epochs, seed=rng)
        self.mood = Mood(dim, cfg.mood, cfg.mood_epochs, cfg.copies, cfg.dominance_margin, seed=rng)
        self.interactions = 0

    def interact(self, features: npt.ArrayLike) -> AffectState:
        """Take one interaction: update the memory, then the mood; return both affect vectors.

        Args:
            features: the interaction's windows, ``(windows, dim)`` perception features.

        Raises:
            ValueError: no windows, or bad features (see :meth:`PerceptionMemory.winners`).
        """
        f = np.asarray(features)
        if f.ndim != 2 or len(f) == 0:
            raise ValueError(
                f"interact: expected features of shape (windows >= 1, {self.perception.dim}), "
                f"got {f.shape}"
            )
        x, labels = self.perception.winners(f).flat()
        memory = self.memory.update(x, labels)
        mood = self.mood.update(x, labels, memory)
        self.interactions += 1
        return AffectState(memory, mood, dominant_valence(memory, self.config.dominance_margin))

    def save(self, path: str | os.PathLike[str]) -> None:
        """Atomically write this user's state (memory, mood, random streams) to one ``.npz``."""
        arrays: dict[str, np.ndarray] = {
            "config": np.array(json.dumps(asdict(self.config))),
            "interactions": np.array(self.interactions, dtype=np.int64),
            "perception": np.array(self.perception.fingerprint()),
        }
        for prefix, net in (("memory.", self.memory.gwr), ("mood.", self.mood.gwr)):
            arrays.update({prefix + k: v for k, v in net.state_arrays().items()})
        save_npz(path, self.FORMAT, self.VERSION, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str], perception: PerceptionMemory) -> IntrinsicEmotions:
        """Resume a user's state written by :meth:`save`, with the perception it was made with.

        Raises:
            SaveFileError: missing, corrupt or inconsistent file, another version, or a state
                saved with another perception network.
        """
        data = load_npz(path, cls.FORMAT, cls.VERSION)
        try:
            raw = json.loads(str(data["config"]))
            cfg = IntrinsicConfig(
                **{
                    **raw,
                    "memory": GWRConfig(**raw["memory"]),
                    "mood": GWRConfig(**raw["mood"]),
                }
            )
            interactions = int(data["interactions"])
            saved_with = str(data["perception"])
        except (KeyError, TypeError, ValueError) as exc:
            raise SaveFileError(f"{path}: not a valid {cls.FORMAT} file ({exc!r})") from exc
        if saved_with != perception.fingerprint():
            raise SaveFileError(
                f"{path}: saved with another perception network ({saved_with}, this one is "
                f"{perception.fingerprint()}); a user's memory only means something in the "
                "perception space it was learnt in"
            )
        user = cls(perception, cfg)
        for prefix, holder in (("memory.", user.memory), ("mood.", user.mood)):
            part = {k[len(prefix) :]: v for k, v in data.items() if k.startswith(prefix)}
            net = GWR.from_state_arrays(part, source=f"{path} ({prefix.rstrip('.')})")
            if net.config != holder.gwr.config or net.dim != perception.dim:
                raise SaveFileError(
                    f"{path}: the {prefix.rstrip('.')} network disagrees with the config"
                )
            holder.gwr = net
        user.interactions = interactions
        return user
