"""A study's design: conditions x participants x seeds, the population and the models.

A study file is TOML (every key optional; the defaults are those of :class:`StudyConfig`)::

    format = 1
    conditions = ["full", "no-memory", "mimicry", "pretrained", "random"]
    participants = 12
    seeds = [0, 1]
    annotators = 10
    updates_per_dialogue = 50
    batch_size = 32
    video = false
    training_story = "my_training.toml"     # relative to the study file; default built-in
    evaluation_story = "my_evaluation.toml"

    [population]            # see nicosim.population.population
    kind = "drawn"          # or "paper": the replay's six profiles
    seed = 0
    fidelity_beta = [6.0, 1.5]
    min_fidelity = 0.3
    substitution_probability = 0.5
    strong_probability = 0.3

    [models]                # nicosim.replay.models.ModelsConfig: built once for the study
    seed = 0
    actors = 16
    expression_episodes = 1000

A bad file stops with :class:`StudyError` naming the file, the key and what was expected.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nicosim.errors import InvalidInput
from nicosim.population.population import PopulationConfig
from nicosim.replay.conditions import CONDITIONS, Condition, check_condition
from nicosim.replay.models import ModelsConfig

__all__ = ["StudyConfig", "StudyError", "load_study"]


class StudyError(InvalidInput):
    """A study file or option that cannot be used."""


@dataclass(frozen=True)
class StudyConfig:
    """What a study runs: every (condition, participant, seed) is one replay."""

    conditions: tuple[Condition, ...] = CONDITIONS
    """The conditions (``full`` first: the others are compared against it)."""
    participants: int = 12
    """Participants drawn from the population."""
    seeds: tuple[int, ...] = (0, 1)
    """Run seeds (expressivity draws, annotators, memories, exploration)."""
    population: PopulationConfig = field(default_factory=PopulationConfig)
    """Where the participants come from."""
    models: ModelsConfig = field(default_factory=ModelsConfig)
    """The models, built once for the whole study."""
    annotators: int = 10
    """Simulated annotators per run."""
    updates_per_dialogue: int = 50
    """DDPG updates after each rated training dialogue."""
    batch_size: int = 32
    """Online minibatch size."""
    video: bool = False
    """Write every run's story video (slow; off by default)."""
    training_story: str | None = None
    """Story file (None: the built-in 21-dialogue story)."""
    evaluation_story: str | None = None
    """Story file (None: the built-in 10-dialogue story)."""

    def __post_init__(self) -> None:
        if not self.conditions:
            raise ValueError("conditions: expected at least one")
        for c in self.conditions:
            check_condition(c, "conditions")
        if len(set(self.conditions)) != len(self.conditions):
            raise ValueError(f"conditions = {list(self.conditions)}: each at most once")
        if not 1 <= self.participants <= 99:
            raise ValueError(f"participants = {self.participants}: expected 1..99")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"seeds = {list(self.seeds)}: expected distinct integers")
        if self.models.dataset != "synthetic":
            raise ValueError("models.dataset: a study draws synthetic participants (synthetic)")
        if self.models.actors >= 17:
            raise ValueError(
                f"models.actors = {self.models.actors}: the participants are actors 17, 18, ..."
                " and must stay out of the perception's training: expected 16 or fewer"
            )
        if self.annotators < 1 or self.batch_size < 1 or self.updates_per_dialogue < 0:
            raise ValueError("annotators and batch_size must be >= 1, updates_per_dialogue >= 0")

    def to_json(self) -> dict[str, Any]:
        """Plain JSON types (``study.json``)."""
        return dataclasses.asdict(self)


_TOP = {f.name for f in dataclasses.fields(StudyConfig)} | {"format"}


def _table(raw: Any, cls: type, where: str) -> Any:
    if not isinstance(raw, dict):
        raise ValueError(f"[{where}]: expected a table")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(raw) - names)
    if unknown:
        raise ValueError(f"[{where}] {unknown[0]}: unknown key; expected one of {sorted(names)}")
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in raw.items()})


def load_study(path: str | os.PathLike[str], **overrides: Any) -> StudyConfig:
    """Read a study file; ``overrides`` (not None) replace its top-level keys.

    Raises:
        StudyError: missing file, bad TOML, unknown key or bad value (naming it).
    """
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StudyError(f"{p}: no such study file") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise StudyError(f"{p}: not a readable TOML study file ({exc})") from None
    try:
        if raw.get("format", 1) != 1:
            raise ValueError(f"format = {raw['format']!r}: this version reads format 1")
        unknown = sorted(set(raw) - _TOP)
        if unknown:
            raise ValueError(f"{unknown[0]}: unknown key; expected one of {sorted(_TOP)}")
        raw.pop("format", None)
        if "population" in raw:
            raw["population"] = _table(raw["population"], PopulationConfig, "population")
        if "models" in raw:
            raw["models"] = _table(raw["models"], ModelsConfig, "models")
        for key in ("training_story", "evaluation_story"):
            if isinstance(raw.get(key), str):
                raw[key] = str((p.parent / raw[key]).resolve())
        for key in ("conditions", "seeds"):
            if isinstance(raw.get(key), list):
                raw[key] = tuple(raw[key])
        raw.update({k: v for k, v in overrides.items() if v is not None})
        return StudyConfig(**raw)
    except (TypeError, ValueError) as exc:
        raise StudyError(f"{p}: {exc}") from None


def study_from_options(**options: Any) -> StudyConfig:
    """A study from options alone (None: the default)."""
    try:
        return StudyConfig(**{k: v for k, v in options.items() if v is not None})
    except (TypeError, ValueError) as exc:
        raise StudyError(str(exc)) from None
