"""The robot's intrinsic emotions toward one user: memory, then mood, per interaction; save/load.

:class:`IntrinsicEmotions` takes one interaction (the windows of a 5-6 s dialogue), updates the
user's affective memory and then the mood (see :mod:`affect.intrinsic`), and saves and resumes
the whole per-user state (format ``nicosim.intrinsic``, version 3: the config, the interaction
count, the perception network's fingerprint and each network's arrays under ``memory.`` and
``mood.``), so an interrupted session resumes where it stopped.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from typing import Final, Literal, get_args

import numpy as np
import numpy.typing as npt

from affect.gwr import GWR, GWRConfig
from affect.intrinsic.mood import (
    AffectiveMemory,
    Mood,
    default_memory_config,
    default_mood_config,
    dominant_valence,
    modulate,
    recall,
)
from affect.intrinsic.perception import (
    PerceptionMemory,
    Winners,
    check_count,
    check_emotion_gwr,
)
from affect.io import SaveFileError, load_npz, save_npz

__all__ = [
    "DOMINANCES",
    "MODULATIONS",
    "AffectState",
    "Dominance",
    "IntrinsicConfig",
    "IntrinsicEmotions",
    "Modulation",
]

Modulation = Literal["history", "literal", "none"]
"""How the affective memory modulates the mood (:attr:`IntrinsicConfig.modulation`)."""
MODULATIONS: Final[tuple[Modulation, ...]] = get_args(Modulation)
Dominance = Literal["experience", "nodes"]
"""What of the memory decides its dominant valence (:attr:`IntrinsicConfig.dominance`)."""
DOMINANCES: Final[tuple[Dominance, ...]] = get_args(Dominance)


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
    modulation: Modulation = "history"
    """How the memory modulates the mood (see :mod:`affect.intrinsic`): ``history`` (the
    default) enforces this dialogue's winners of the memory's dominant valence and the user's
    previous behaviour of it (:func:`~affect.intrinsic.mood.recall`); ``literal`` only the
    winners; ``none`` gives the mood each winner once."""
    copies: int = 3
    """Presentations of each prototype the memory enforces."""
    dominance: Dominance = "experience"
    """What of the memory says which valence dominates it: ``experience`` (the default) weighs
    each node by how often it won, so it counts how often the user showed each emotion
    (:meth:`~affect.intrinsic.mood.AffectiveMemory.experience`); ``nodes`` is the memory
    affect vector, the fraction of its nodes per emotion (the paper's sentence read
    literally), which counts how much of the perception space each emotion covers."""
    dominance_margin: float = 0.1
    """Lead one valence's share needs over the other's to dominate the memory."""

    def __post_init__(self) -> None:
        check_emotion_gwr(self.memory, "IntrinsicConfig.memory")
        check_emotion_gwr(self.mood, "IntrinsicConfig.mood")
        check_count(self.memory_epochs, "IntrinsicConfig.memory_epochs", 1)
        check_count(self.mood_epochs, "IntrinsicConfig.mood_epochs", 1)
        check_count(self.copies, "IntrinsicConfig.copies", 1)
        if self.modulation not in MODULATIONS:
            raise ValueError(
                f"IntrinsicConfig.modulation = {self.modulation!r}: expected one of "
                f"{', '.join(MODULATIONS)}"
            )
        if self.dominance not in DOMINANCES:
            raise ValueError(
                f"IntrinsicConfig.dominance = {self.dominance!r}: expected one of "
                f"{', '.join(DOMINANCES)}"
            )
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
    """The memory's dominant valence that modulated the mood (+1, -1, or 0 for none; always 0
    without modulation)."""


class IntrinsicEmotions:
    """The robot's intrinsic emotions toward one user: their affective memory and its mood.

    Args:
        perception: the trained Perception GWR (shared by all users, never changed here).
        config: memory, mood and modulation settings.
        seed: seed or generator; the memory and the mood draw their own streams from it.
    """

    FORMAT = "nicosim.intrinsic"
    VERSION = 3  # 2: the mood ages per interaction; the modulation. 3: the memory's experience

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
        self.mood = Mood(dim, cfg.mood, cfg.mood_epochs, cfg.copies, seed=rng)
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
        winners = self.perception.winners(f)
        x, labels = winners.flat()
        valence, recalled = self._modulation(winners)
        mood = self.mood.update(x, labels, valence, recalled)
        memory = self.memory.update(x, labels)
        self.interactions += 1
        return AffectState(memory, mood, valence)

    def mood_input(self, features: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, int]:
        """The mood's training set that :meth:`interact` would give it for ``features``, and
        the valence that modulated it (nothing is changed): ``(prototypes, labels, valence)``."""
        winners = self.perception.winners(features)
        x, labels = winners.flat()
        valence, recalled = self._modulation(winners)
        return (*modulate(x, labels, valence, self.mood.copies, recalled), valence)

    def _modulation(self, winners: Winners) -> tuple[int, tuple[np.ndarray, np.ndarray] | None]:
        """The dominant valence that modulates this dialogue, and the history it recalls."""
        cfg = self.config
        # The memory as it was before this dialogue (the user's previous behaviour) modulates
        # it: a dialogue unlike the user's history cannot outvote that history by itself.
        memory = self.memory
        before = memory.experience() if cfg.dominance == "experience" else memory.affect_vector()
        valence = 0 if cfg.modulation == "none" else dominant_valence(before, cfg.dominance_margin)
        if cfg.modulation != "history" or not valence:
            return valence, None
        present = len(np.unique(winners.nodes))  # the history never outweighs it
        return valence, recall(self.memory.gwr, self.perception, valence, present)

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
